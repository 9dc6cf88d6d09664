"""The task store's index: every task's current version and the classes its steps involve.

A :class:`~semrob.kb.derived.DerivedIndex` of the knowledge base: built once from the store
with one SPARQL query, cached on disk per generation, and kept in step with every write that
touches a task graph, whoever makes it. Listing and retrieval by class read it, not the store.
"""

from __future__ import annotations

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
        for name, entry in (entries or {}).items():
            self._put(name, entry)

    def _put(self, name: str, entry: Entry | None) -> None:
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

    def involving(self, values: Iterable[str]) -> set[str]:
        """Names of the tasks involving any of ``values``."""
        found: set[str] = set()
        for value in values:
            found |= self.by_value.get(value, set())
        return found

    # --- DerivedIndex ---------------------------------------------------------------------------
    @classmethod
    def build(cls, kb) -> "TaskIndex":
        """Every current task, read with one query."""
        values = " ".join(f"<{p}>" for p in (S + "stepActivity", *ROLES.values()))
        rows = kb.query(f"""
            SELECT ?name ?version ?saved ?step ?value WHERE {{
              ?task a <{S}Task> ; <{vocab.RDFS_LABEL}> ?name ; <{S}taskVersion> ?version .
              FILTER NOT EXISTS {{ ?task <{S}supersededBy> ?newer }}
              OPTIONAL {{ ?task <{S}savedAt> ?saved }}
              OPTIONAL {{ ?task <{S}hasStep> ?step .
                          OPTIONAL {{ VALUES ?p {{ {values} }} ?step ?p ?value }} }}
            }}""").bindings()
        found: dict[str, list] = {}
        for row in rows:
            name = row["name"].value
            item = found.setdefault(name, [int(row["version"].value), set(), None, set()])
            if row.get("saved") is not None:
                item[2] = row["saved"].value
            if row.get("step") is not None:
                item[1].add(row["step"].value)
            if row.get("value") is not None:
                item[3].add(row["value"].value)
        return cls({name: Entry(v, len(steps), saved, frozenset(inv))
                    for name, (v, steps, saved, inv) in found.items()})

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
