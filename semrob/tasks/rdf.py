"""A task as RDF in its own named graph, and back.

Version ``V`` of task ``NAME`` is the individual ``task:NAME/vV`` (a semrob:Task) with steps
``task:NAME/vV/stepK`` (semrob:TaskStep), in its own named graph ``graph:task/NAME/vV``. Saved
versions are never rewritten: saving the next one adds its graph and, in the graph before it,
``task:NAME/vV semrob:supersededBy task:NAME/vW``, all in one atomic write; the current
version is the one nothing supersedes. Each version has IRIs of its own, so versions never
mix when SPARQL reads the union of graphs. Roles, provenance and bookkeeping are annotation
properties, so they never make a reasoner retype what they point at. Individuals are not
declared owl:NamedIndividual: their class assertions make them individuals in OWL 2 already,
and every quad fewer is a faster get (a task is read quad by quad).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import pyoxigraph as ox

from semrob import vocab
from semrob.errors import ValidationError
from semrob.tasks.model import ROLES, Provenance, Step, Task

S = vocab.SEMROB
P = {name: ox.NamedNode(S + name) for name in (
    "hasStep", "stepBefore", "stepWith", "stepIndex", "stepActivity", "roleHand",
    "taskVersion", "savedAt", "supersededBy", "fromDemonstration", "fromTime", "toTime",
    "recognisedWith", "importedFrom")}
TYPE, LABEL = ox.NamedNode(vocab.RDF_TYPE), ox.NamedNode(vocab.RDFS_LABEL)
TASK_CLASS, STEP_CLASS = ox.NamedNode(S + "Task"), ox.NamedNode(S + "TaskStep")
ROLE_NODES = {name: ox.NamedNode(iri) for name, iri in ROLES.items()}
BY_ROLE_IRI = {iri: name for name, iri in ROLES.items()}
XSD_INT, XSD_DOUBLE = ox.NamedNode(vocab.XSD + "integer"), ox.NamedNode(vocab.XSD + "double")
XSD_DATETIME = ox.NamedNode(vocab.XSD + "dateTime")


def task_iri(name: str, version: int) -> str:
    """The IRI of one saved version of a task."""
    vocab.task_graph(name)
    return f"{vocab.TASK}{name}/v{version}"


def version_graph(name: str, version: int) -> str:
    """The named graph one saved version of a task lives in."""
    return f"{vocab.task_graph(name)}/v{version}"


def superseded(name: str, old: int, new: int) -> ox.Quad:
    """The quad, in the old version's graph, that says a newer version replaces it."""
    return ox.Quad(ox.NamedNode(task_iri(name, old)), P["supersededBy"],
                   ox.NamedNode(task_iri(name, new)), ox.NamedNode(version_graph(name, old)))


def graph_version(graph: str) -> tuple[str, int] | None:
    """(task name, version) of a version graph's IRI, or None for any other graph."""
    if not graph.startswith(vocab.GRAPH_TASK):
        return None
    name, sep, version = graph[len(vocab.GRAPH_TASK):].rpartition("/v")
    return (name, int(version)) if sep and version.isdigit() and name else None


def task_quads(task: Task) -> Iterator[ox.Quad]:
    """The task (its ``version`` already set) as quads in its version's graph."""
    if task.version < 1:
        raise ValidationError("a task gets its RDF form when saved (version ≥ 1)",
                              where=task.name)
    g = ox.NamedNode(version_graph(task.name, task.version))
    me = ox.NamedNode(task_iri(task.name, task.version))

    def q(s, p, o):
        return ox.Quad(s, p, o, g)

    yield q(me, TYPE, TASK_CLASS)
    yield q(me, LABEL, ox.Literal(task.name))
    yield q(me, P["taskVersion"], ox.Literal(str(task.version), datatype=XSD_INT))
    if task.saved_at:
        yield q(me, P["savedAt"], ox.Literal(task.saved_at, datatype=XSD_DATETIME))
    yield from _provenance(q, me, task.provenance.demonstration, task.provenance.start,
                           task.provenance.end)
    if task.provenance.model:
        yield q(me, P["recognisedWith"], ox.Literal(task.provenance.model))
    if task.provenance.plan:
        yield q(me, P["importedFrom"], ox.NamedNode(task.provenance.plan))
    steps = [ox.NamedNode(f"{me.value}/step{k}") for k in range(len(task.steps))]
    for k, (node, step) in enumerate(zip(steps, task.steps)):
        yield q(me, P["hasStep"], node)
        yield q(node, TYPE, STEP_CLASS)
        yield q(node, P["stepIndex"], ox.Literal(str(k), datatype=XSD_INT))
        yield q(node, P["stepActivity"], ox.NamedNode(step.activity))
        for role, value in step.roles:
            yield q(node, ROLE_NODES[role], ox.NamedNode(value))
        if step.hand:
            yield q(node, P["roleHand"], ox.NamedNode(HAND_CLASS[step.hand]))
        yield from _provenance(q, node, None, step.start, step.end)
    for i, j in task.before:
        yield q(steps[i], P["stepBefore"], steps[j])
    for i, j in task.together:
        yield q(steps[i], P["stepWith"], steps[j])


def _provenance(q, node, demonstration, start, end):
    if demonstration:
        yield q(node, P["fromDemonstration"], ox.Literal(demonstration))
    if start is not None:
        yield q(node, P["fromTime"], ox.Literal(repr(float(start)), datatype=XSD_DOUBLE))
    if end is not None:
        yield q(node, P["toTime"], ox.Literal(repr(float(end)), datatype=XSD_DOUBLE))


HAND_PROPERTY = S + "roleHand"
HAND_CLASS = {"left_hand": S + "LeftHand", "right_hand": S + "RightHand"}
HAND_OF = {iri: hand for hand, iri in HAND_CLASS.items()}


def task_from_quads(quads: Iterable[ox.Quad]) -> Task:
    """The task held by one version graph's quads (its supersededBy mark is not part of it)."""
    by_subject: dict[str, dict[str, list]] = {}
    for quad in quads:
        if quad.predicate == P["supersededBy"]:
            continue
        by_subject.setdefault(quad.subject.value, {}).setdefault(
            quad.predicate.value, []).append(quad.object)
    me = next((s for s, p in by_subject.items()
               if TASK_CLASS in p.get(vocab.RDF_TYPE, ())), None)
    if me is None:
        raise ValidationError("the graph holds no semrob:Task", where="task graph")
    props = by_subject[me]

    def one(p, of=props, cast=str):
        values = of.get(S + p) or ()
        return cast(values[0].value) if values else None

    step_iris = sorted((n.value for n in props.get(S + "hasStep", ())),
                       key=lambda s: int(by_subject[s][S + "stepIndex"][0].value))
    index = {s: k for k, s in enumerate(step_iris)}
    steps = []
    for s in step_iris:
        sp = by_subject[s]
        roles = tuple(sorted((BY_ROLE_IRI[p], v[0].value) for p, v in sp.items()
                             if p in BY_ROLE_IRI))
        hand = one("roleHand", sp)
        steps.append(Step(sp[S + "stepActivity"][0].value, roles, HAND_OF.get(hand),
                          one("fromTime", sp, float), one("toTime", sp, float)))
    before = sorted((index[s], index[o.value]) for s in step_iris
                    for o in by_subject[s].get(S + "stepBefore", ()))
    together = sorted((index[s], index[o.value]) for s in step_iris
                      for o in by_subject[s].get(S + "stepWith", ()))
    return Task(props[vocab.RDFS_LABEL][0].value, tuple(steps), tuple(before), tuple(together),
                Provenance(one("fromDemonstration"), one("fromTime", cast=float),
                           one("toTime", cast=float), one("recognisedWith"),
                           one("importedFrom")),
                version=one("taskVersion", cast=int), saved_at=one("savedAt"))
