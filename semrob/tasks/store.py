"""The task store: tasks saved in the knowledge base, one named graph per saved version.

Saving only ever adds: the new version's graph and, in the graph of the version before it, the
quad saying it is superseded, in one atomic write. So a crash leaves either the old state or the
new one, and no save ever touches an earlier version. Listing and retrieval by class read the
store's :class:`~semrob.tasks.index.TaskIndex`; getting one task reads only its graph.
"""

from __future__ import annotations

from dataclasses import replace
from datetime import datetime, timezone
from typing import NamedTuple

import pyoxigraph as ox

from semrob.errors import DuplicateTaskError, UnknownTaskError
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.tasks.index import TaskIndex, latest_version
from semrob.tasks.model import Task
from semrob.tasks.rdf import superseded, task_from_quads, task_quads, version_graph

INDEX = "tasks"


class TaskSummary(NamedTuple):
    """One line of ``list``: name, current version, number of steps, when saved."""

    name: str
    version: int
    steps: int
    saved_at: str | None


def _now() -> str:
    """The time as xsd:dateTime in the canonical form the store keeps (UTC, 'Z', no trailing
    zeros), so what ``save`` returns equals what ``get`` reads back."""
    now = datetime.now(timezone.utc)
    fraction = f"{now.microsecond:06d}".rstrip("0")
    return now.strftime("%Y-%m-%dT%H:%M:%S") + (f".{fraction}" if fraction else "") + "Z"


class TaskStore:
    """Record-edit-save-list-get-delete over one knowledge base's task graphs."""

    def __init__(self, kb: KnowledgeBase) -> None:
        self.kb = kb

    @property
    def index(self) -> TaskIndex:
        """The index of current tasks (built on first use, then cached with the KB)."""
        return self.kb.derived(INDEX, TaskIndex)

    def _graph_quads(self, graph: str) -> list[ox.Quad]:
        return list(self.kb.store.quads(None, None, None, ox.NamedNode(graph)))

    def _latest(self, name: str) -> int:
        return latest_version(self.kb.store, name)

    # --- reading -------------------------------------------------------------------------------
    def exists(self, name: str) -> bool:
        """Whether a task of that name is saved."""
        return self._latest(name) > 0

    def get(self, name: str, *, version: int | None = None) -> Task:
        """The task's current version, or an earlier one."""
        latest = self._latest(name)
        if latest == 0:
            raise UnknownTaskError(f"no task named {name!r}", where=name)
        if version is not None and not 1 <= version <= latest:
            raise UnknownTaskError(f"task {name!r} has no version {version} (versions: 1-"
                                   f"{latest})", where=name)
        return task_from_quads(self._graph_quads(version_graph(name, version or latest)))

    def versions(self, name: str) -> list[int]:
        """Every saved version of a task, oldest first."""
        latest = self._latest(name)
        if latest == 0:
            raise UnknownTaskError(f"no task named {name!r}", where=name)
        return list(range(1, latest + 1))

    def list(self) -> list[TaskSummary]:
        """Every task's current version, by name."""
        index = self.index
        entries = index.entries
        return [TaskSummary(name, e.version, e.steps, e.saved_at)
                for name, e in zip(index.names(), map(entries.__getitem__, index.names()))]

    def recent(self, n: int = 10) -> list[TaskSummary]:
        """The ``n`` tasks saved most recently, newest first."""
        def when(t: TaskSummary) -> datetime:
            if t.saved_at is None:
                return datetime.min.replace(tzinfo=timezone.utc)
            return datetime.fromisoformat(t.saved_at.replace("Z", "+00:00"))
        return sorted(self.list(), key=when, reverse=True)[:n]

    def involving(self, name: str) -> list[str]:
        """Names of tasks with a step whose activity or role is of that class (by subsumption).

        ``involving("semrob:Fruit")`` finds a task that takes an Orange, one whose role is the
        open class Fruit, and one bound to orange_2 (an individual typed Orange).
        """
        cls = self.kb.require_class(name)
        tax = self.kb.taxonomy
        values = set(tax.descendants(cls, strict=False)) | set(tax.instances(cls))
        return self.index.involving(values)

    # --- writing -------------------------------------------------------------------------------
    def save(self, task: Task) -> Task:
        """Save a task as the next version of its name; earlier versions are kept as they are."""
        latest = self._latest(task.name)
        saved = replace(task, version=latest + 1, saved_at=_now())
        quads = list(task_quads(saved))
        if latest:
            quads.append(superseded(task.name, latest, latest + 1))
        self.kb.add(quads)
        return saved

    def delete(self, name: str) -> None:
        """Remove a task and every earlier version of it."""
        self.kb.apply([q for v in self.versions(name)
                       for q in self._graph_quads(version_graph(name, v))], [])

    def rename(self, old: str, new: str) -> Task:
        """Give a task (every version of it) another name."""
        if self.exists(new):
            raise DuplicateTaskError(f"a task named {new!r} exists already", where=new)
        versions = self.versions(old)
        remove = [q for v in versions for q in self._graph_quads(version_graph(old, v))]
        add = []
        for v in versions:
            before = self.get(old, version=v)
            add += task_quads(replace(before.renamed(new), version=v, saved_at=before.saved_at))
            if v < versions[-1]:
                add.append(superseded(new, v, v + 1))
        self.kb.apply(remove, add)
        return self.get(new)
