"""Where semrob's shipped files live: the ontology and the Prolog rules library.

In a source checkout (and an editable install) they are the repository's ``ontology/`` and
``rules/``; a wheel carries copies under ``semrob/_data/``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _find(name: str) -> Path:
    for candidate in (_PACKAGE / "_data" / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"semrob's {name}/ folder is missing from this installation")


def ontology_dir() -> Path:
    """The folder holding semrob.ttl, the KnowRob alignment and catalog-v001.xml."""
    return _find("ontology")


def rules_dir() -> Path:
    """The folder holding the hand-written Prolog library (semrob.pl)."""
    return _find("rules")


def ontology_files() -> list[Path]:
    """semrob's ontology and its KnowRob alignment, in load order."""
    d = ontology_dir()
    return [d / "semrob.ttl", d / "semrob-knowrob.ttl"]


def catalog_file() -> Path:
    """The XML catalog mapping semrob's ontology IRIs to the shipped files."""
    return ontology_dir() / "catalog-v001.xml"
