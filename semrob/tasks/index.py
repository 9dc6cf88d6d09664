"""The task store's index: every task's current version and the classes its steps involve.

A :class:`~semrob.kb.derived.DerivedIndex` of the knowledge base: built once from the store
with one SPARQL query, cached on disk per generation, and kept in step with every write that
touches a task graph, whoever makes it. Listing and retrieval by class read it, not the store.
"""

from __future__ import annotations

import bisect
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pyoxigraph as ox

from semrob import vocab
from semrob.tasks.model import ROLES
from semrob.tasks.rdf import TASK_CLASS, graph_version, task_from_quads, version_graph

S = vocab.SEMROB
FORMAT = "semrob-task-index 1"


@dataclass(frozen=True)
class Entry:
    """A task's current version as the index keeps it."""

    version: int
    steps: int
    saved_at: str | None
    involves: frozenset[str]  # activity classes and role values of its steps


class TaskIndex:
    """Name → current version, and class or individual → names of tasks that involve it."""

    def __init__(self, entries: dict[str, Entry] | None = None) -> None:
        self.entries: dict[str, Entry] = {}
        self.by_value: dict[str, set[str]] = {}
        self._sorted: list[str] | None = None
        for name, entry in (entries or {}).items():
            self._put(name, entry)

    def names(self) -> list[str]:
        """Every current task's name, sorted (kept so through writes: the index's own list,
        which the next write changes in place; copy it to keep it)."""
        if self._sorted is None:
            self._sorted = sorted(self.entries)
        return self._sorted

    def _put(self, name: str, entry: Entry | None) -> None:
        if self._sorted is not None and (name in self.entries) != (entry is not None):
            # A name came or went: put in or taken out in place (a memmove), so that a write
            # never costs the next reader a sort of every name.
            at = bisect.bisect_left(self._sorted, name)
            if entry is None:
                del self._sorted[at]
            else:
                self._sorted.insert(at, name)
        old = self.entries.pop(name, None)
        if old is not None:
            for value in old.involves:
                names = self.by_value.get(value)
                if names is not None:
                    names.discard(name)
                    if not names:
                        del self.by_value[value]
        if entry is not None:
            self.entries[name] = entry
            for value in entry.involves:
                self.by_value.setdefault(value, set()).add(name)

    def involving(self, values: Iterable[str]) -> list[str]:
        """Names of the tasks involving any of ``values``, sorted."""
        found: set[str] = set().union(*(self.by_value.get(value, ()) for value in values))
        if len(found) * 8 < len(self.entries):
            return sorted(found)
        # Most of the tasks: a pass over the names kept sorted, which costs a set probe a
        # name, beats sorting them (at 10^5 tasks, half of them found: 10 ms against 35 ms).
        return [name for name in self.names() if name in found]

    # --- DerivedIndex ---------------------------------------------------------------------------
    @classmethod
    def build(cls, kb) -> "TaskIndex":
        """Every current task, read with a few single-pattern queries (at 10^5 tasks one query
        joining them all, with OPTIONALs and a FILTER NOT EXISTS, took ten times longer)."""
        def rows(sparql: str):
            return (tuple(t.value for t in row) for row in kb.query(sparql).rows)

        label = vocab.RDFS_LABEL
        header = {t: (name, int(version)) for t, name, version in rows(
            f"SELECT ?t ?name ?version WHERE {{ ?t a <{S}Task> ; <{label}> ?name ; "
            f"<{S}taskVersion> ?version }}")}
        for (t,) in rows(f"SELECT ?t WHERE {{ ?t <{S}supersededBy> ?newer }}"):
            header.pop(t, None)
        saved = dict(rows(f"SELECT ?t ?at WHERE {{ ?t <{S}savedAt> ?at }}"))
        steps: dict[str, list[str]] = {}
        for t, step in rows(f"SELECT ?t ?s WHERE {{ ?t <{S}hasStep> ?s }}"):
            if t in header:
                steps.setdefault(t, []).append(step)
        wanted = {step for ss in steps.values() for step in ss}
        values: dict[str, set[str]] = {}
        properties = " ".join(f"<{p}>" for p in (S + "stepActivity", *ROLES.values()))
        for step, value in rows(f"SELECT ?s ?v WHERE {{ VALUES ?p {{ {properties} }} "
                                f"?s ?p ?v }}"):
            if step in wanted:
                values.setdefault(step, set()).add(value)
        entries = {}
        for t, (name, version) in header.items():
            own = steps.get(t, [])
            entries[name] = Entry(version, len(own), saved.get(t),
                                  frozenset(v for s in own for v in values.get(s, ())))
        return cls(entries)

    @classmethod
    def load(cls, path: Path, *, tag: str) -> "TaskIndex | None":
        """The cached index, when it is of ``tag``."""
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if doc.get("format") != FORMAT or doc.get("tag") != tag:
            return None
        values = doc["values"]
        return cls({name: Entry(v, steps, saved, frozenset(values[i] for i in inv))
                    for name, (v, steps, saved, inv) in doc["entries"].items()})

    def save(self, path: Path, *, tag: str) -> None:
        """Write the index atomically (values stored once, entries refer to them by number)."""
        values = sorted(self.by_value)
        number = {v: i for i, v in enumerate(values)}
        doc = {"format": FORMAT, "tag": tag, "values": values,
               "entries": {name: [e.version, e.steps, e.saved_at,
                                  sorted(number[v] for v in e.involves)]
                           for name, e in self.entries.items()}}
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(json.dumps(doc, separators=(",", ":")), encoding="utf-8")
        tmp.replace(path)

    def changed(self, kb, removed: Sequence[ox.Quad], added: Sequence[ox.Quad]) -> None:
        """Follow a write: a newer version added whole is read from the write itself (a save);
        any other task whose graphs it touched is re-read from the store."""
        graphs: dict[tuple[str, int], list[ox.Quad]] = {}
        for q in added:
            if isinstance(q.graph_name, ox.NamedNode):
                found = graph_version(q.graph_name.value)
                if found is not None:
                    graphs.setdefault(found, []).append(q)
        touched = {found[0] for q in removed if isinstance(q.graph_name, ox.NamedNode)
                   and (found := graph_version(q.graph_name.value)) is not None}
        newest: dict[str, int] = {}
        for name, version in graphs:
            newest[name] = max(version, newest.get(name, 0))
        for name, version in newest.items():
            entry = self.entries.get(name)
            quads = graphs[name, version]
            if (name not in touched and (entry is None or version > entry.version)
                    and any(q.object == TASK_CLASS for q in quads)):
                self._put(name, _entry(task_from_quads(quads)))
            else:
                touched.add(name)
        for name in touched:
            self._put(name, read_entry(kb.store, name))


def latest_version(store, name: str) -> int:
    """The highest saved version of a task (0 when none), probing its graphs."""
    def exists(v: int) -> bool:
        graph = ox.NamedNode(version_graph(name, v))
        return next(iter(store.quads(None, None, None, graph)), None) is not None

    if not exists(1):
        return 0
    low, high = 1, 2
    while exists(high):  # versions are 1..n without gaps: double, then bisect
        low, high = high, high * 2
    while high - low > 1:
        mid = (low + high) // 2
        low, high = (mid, high) if exists(mid) else (low, mid)
    return low


def read_entry(store, name: str) -> Entry | None:
    """A task's index entry from the store, or None when it has no saved version."""
    version = latest_version(store, name)
    if version == 0:
        return None
    return _entry(task_from_quads(store.quads(None, None, None,
                                              ox.NamedNode(version_graph(name, version)))))


def _entry(task) -> Entry:
    return Entry(task.version, len(task.steps), task.saved_at,
                 frozenset(v for s in task.steps for v in (s.activity, *(v for _, v in s.roles))))
