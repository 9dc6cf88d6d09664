"""The task store: tasks saved in the knowledge base, one named graph per task.

Saving is one transaction: the current version moves to ``graph:task/NAME/vN`` (marked
``semrob:supersededBy`` the new one) and the new version fills ``graph:task/NAME``. So a crash
leaves either the old state or the new one, and no save ever loses an earlier version.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from datetime import datetime, timezone

import pyoxigraph as ox

from semrob import vocab
from semrob.errors import DuplicateTaskError, UnknownTaskError
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.tasks.model import ROLES, Task
from semrob.tasks.rdf import P, archive_graph, task_from_quads, task_iri, task_quads

S = vocab.SEMROB


@dataclass(frozen=True)
class TaskSummary:
    """One line of ``list``: name, current version, number of steps, when saved."""

    name: str
    version: int
    steps: int
    saved_at: str | None


class TaskStore:
    """Record-edit-save-list-get-delete over one knowledge base's task graphs."""

    def __init__(self, kb: KnowledgeBase) -> None:
        self.kb = kb

    # --- reading -------------------------------------------------------------------------------
    def _graph_quads(self, graph: str) -> list[ox.Quad]:
        return list(self.kb.store.quads(None, None, None, ox.NamedNode(graph)))

    def exists(self, name: str) -> bool:
        """Whether a task of that name is saved."""
        graph = ox.NamedNode(vocab.task_graph(name))
        return next(iter(self.kb.store.quads(None, None, None, graph)), None) is not None

    def get(self, name: str, *, version: int | None = None) -> Task:
        """The task's current version, or an earlier one."""
        current = self._graph_quads(vocab.task_graph(name))
        if not current:
            raise UnknownTaskError(f"no task named {name!r}", where=name)
        task = task_from_quads(current)
        if version is None or version == task.version:
            return task
        kept = self._graph_quads(archive_graph(name, version))
        if not kept:
            raise UnknownTaskError(f"task {name!r} has no version {version} (versions: "
                                   f"{', '.join(map(str, self.versions(name)))})", where=name)
        return task_from_quads(q for q in kept if q.predicate.value != P["supersededBy"].value)

    def versions(self, name: str) -> list[int]:
        """Every saved version of a task, oldest first."""
        return list(range(1, self.get(name).version + 1))

    def list(self) -> list[TaskSummary]:
        """Every task's current version, by name."""
        rows = self.kb.query(f"""
            SELECT ?name ?version (COUNT(?step) AS ?steps) (SAMPLE(?saved) AS ?at) WHERE {{
              ?task a <{S}Task> ; <{vocab.RDFS_LABEL}> ?name ; <{S}taskVersion> ?version .
              FILTER NOT EXISTS {{ ?task <{S}supersededBy> ?newer }}
              OPTIONAL {{ ?task <{S}hasStep> ?step }}
              OPTIONAL {{ ?task <{S}savedAt> ?saved }}
            }} GROUP BY ?name ?version ORDER BY ?name""").bindings()
        return [TaskSummary(r["name"].value, int(r["version"].value), int(r["steps"].value),
                            r["at"].value if r.get("at") is not None else None) for r in rows]

    def recent(self, n: int = 10) -> list[TaskSummary]:
        """The ``n`` tasks saved most recently, newest first."""
        return sorted(self.list(), key=lambda t: t.saved_at or "", reverse=True)[:n]

    def involving(self, name: str) -> list[str]:
        """Names of tasks with a step whose activity or role is of that class (by subsumption).

        ``tasks involving semrob:Fruit`` finds a task that takes an Orange, one whose role is
        the open class Fruit, and one bound to orange_2 (an individual typed Orange).
        """
        cls = self.kb.require_class(name)
        tax = self.kb.taxonomy
        values = set(tax.descendants(cls, strict=False)) | set(tax.instances(cls))
        if not values:
            return []
        properties = " ".join(f"<{p}>" for p in (S + "stepActivity", *ROLES.values()))
        found = self.kb.query(f"""
            SELECT DISTINCT ?name WHERE {{
              VALUES ?value {{ {" ".join(f"<{v}>" for v in sorted(values) if "://" in v)} }}
              VALUES ?property {{ {properties} }}
              ?step ?property ?value .
              ?task <{S}hasStep> ?step ; <{vocab.RDFS_LABEL}> ?name .
              FILTER NOT EXISTS {{ ?task <{S}supersededBy> ?newer }}
            }} ORDER BY ?name""").bindings()
        return [r["name"].value for r in found]

    # --- writing -------------------------------------------------------------------------------
    def save(self, task: Task) -> Task:
        """Save a task as the next version of its name; earlier versions are kept."""
        current = self._graph_quads(vocab.task_graph(task.name))
        version = task_from_quads(current).version + 1 if current else 1
        saved = replace(task, version=version,
                        saved_at=datetime.now(timezone.utc).isoformat(timespec="microseconds"))
        fresh = list(task_quads(saved))
        archived = []
        if current:
            graph = ox.NamedNode(archive_graph(task.name, version - 1))
            archived = [ox.Quad(q.subject, q.predicate, q.object, graph) for q in current]
            archived.append(ox.Quad(ox.NamedNode(task_iri(task.name, version - 1)),
                                    P["supersededBy"],
                                    ox.NamedNode(task_iri(task.name, version)), graph))
        self.kb.apply(current, archived + fresh)
        return saved

    def delete(self, name: str) -> None:
        """Remove a task and every earlier version of it."""
        graphs = self._all_graphs(name)
        self.kb.apply([q for g in graphs for q in self._graph_quads(g)], [])

    def rename(self, old: str, new: str) -> Task:
        """Give a task (every version of it) another name."""
        if self.exists(new):
            raise DuplicateTaskError(f"a task named {new!r} exists already", where=new)
        graphs = self._all_graphs(old)
        remove = [q for g in graphs for q in self._graph_quads(g)]
        add = []
        current = self.get(old)
        for version in range(1, current.version + 1):
            task = replace(self.get(old, version=version).renamed(new), version=version,
                           saved_at=self.get(old, version=version).saved_at)
            graph = vocab.task_graph(new) if version == current.version else \
                archive_graph(new, version)
            add += task_quads(task, graph)
            if version < current.version:
                add.append(ox.Quad(ox.NamedNode(task_iri(new, version)), P["supersededBy"],
                                   ox.NamedNode(task_iri(new, version + 1)),
                                   ox.NamedNode(graph)))
        self.kb.apply(remove, add)
        return self.get(new)

    def _all_graphs(self, name: str) -> list[str]:
        current = self.get(name)  # raises UnknownTaskError
        return [vocab.task_graph(name)] + [archive_graph(name, v)
                                           for v in range(1, current.version)]
