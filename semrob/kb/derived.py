"""Indexes derived from a knowledge base's quads, kept up to date beside it.

The taxonomy is one such index; a part that needs another (the task store's index of tasks by
name and by the classes they involve) implements :class:`DerivedIndex` and asks
:meth:`KnowledgeBase.derived` for it. The knowledge base then loads it from its on-disk cache
when that is of the current generation, or builds it; tells it of every write it can follow
incrementally (added and removed quads) and drops it after writes it cannot (a SPARQL update);
and saves it at close. So a part keeps its own index without the knowledge base knowing what
the index means.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Protocol, runtime_checkable

import pyoxigraph as ox


@runtime_checkable
class DerivedIndex(Protocol):
    """What an index derived from the quads offers the knowledge base."""

    @classmethod
    def build(cls, kb) -> "DerivedIndex":
        """The index computed from the whole store."""

    @classmethod
    def load(cls, path: Path, *, tag: str) -> "DerivedIndex | None":
        """The cached index if ``path`` holds one made at ``tag``, else None."""

    def save(self, path: Path, *, tag: str) -> None:
        """Write the index to ``path`` (atomically), marked with ``tag``."""

    def changed(self, kb, removed: Sequence[ox.Quad], added: Sequence[ox.Quad]) -> None:
        """Follow one committed write (the store already holds its result)."""
