"""Tasks from demonstrations and from KnowRob plans: the task-store jobs end to end.

A demonstration folder → perceived states → online recognition (both hands) → segments with
the objects they involved → a recorded task; a KnowRob plan class → a task; a task → a
KnowRob-style plan in RDF/XML. Each job reads the stages before it through their seams only.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pyoxigraph as ox

from semrob import vocab
from semrob.datasets.demonstration import read_demonstration
from semrob.errors import DatasetError, TaskError, ValidationError
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.learn.activity import NONE, ActivityRecogniser
from semrob.tasks.model import ROLES, Provenance, Step, Task
from semrob.tasks.plans import plan_rdfxml, read_plan
from semrob.tasks.rdf import BY_ROLE_IRI, HAND_CLASS, HAND_OF, HAND_PROPERTY
from semrob.tasks.recording import TaskRecorder
from semrob.workflows import activity as wa



def scene_of(kb: KnowledgeBase, folder: Path | str) -> dict[str, str]:
    """The objects a demonstration's scene holds: name → class IRI."""
    demo = read_demonstration(Path(folder))
    return {name: kb.require_class(cls) for name, cls in demo.objects.items()}


def record_demonstration(kb: KnowledgeBase, model: ActivityRecogniser, folder: Path | str,
                         name: str, *, start: float | None = None, end: float | None = None,
                         level: str | None = None, generalise: bool = True,
                         model_name: str | None = None) -> Task:
    """Perceive, recognise online and record the activities between ``start`` and ``end``.

    Objects are generalised to ``level`` (default: the model's own, Something), so the task
    reads as method §1's Pick_Fruit = [Reach(something)]; ``generalise=False`` keeps the
    perceived classes. ``model_name`` (default: what the model was learned from) is recorded
    as the recogniser in the task's provenance.
    """
    folder = Path(folder)
    if start is not None and end is not None and not start < end:
        raise ValidationError(f"the start mark ({start:g} s) must come before the end mark "
                              f"({end:g} s)", where="--start")
    result = wa.recognise(kb, model, folder, perceived=True, online=True)
    level_iri = kb.require_class(level) if level else model.level
    recorder = TaskRecorder(name, demonstration=str(folder),
                            model=model_name or model.source_ or None)
    lo = -np.inf if start is None else start
    hi = np.inf if end is None else end
    for hand in sorted(result.segments):
        times, acted, held = result.times[hand], result.acted_on[hand], result.in_hand[hand]
        last_held: str | None = None
        for seg in result.segments[hand]:
            if not lo <= (seg.start + seg.end) / 2 < hi:
                continue  # marks fall within activities: a step counts where most of it is
            frames = (times >= seg.start) & (times < seg.end)
            roles = _roles(seg.activity, acted[frames], held[frames], last_held)
            if roles.get("object_in_hand"):
                last_held = roles["object_in_hand"]
            if generalise:
                roles = {r: (level_iri if kb.subsumes(c, level_iri) else c)
                         for r, c in roles.items()}
            recorder.feed(hand, seg, **roles)
    try:
        return recorder.stop()
    except TaskError as exc:  # nothing was recorded between the marks
        span = ("in the demonstration" if start is None and end is None else
                f"after {start:g} s" if end is None else f"before {end:g} s" if start is None
                else f"between {start:g} and {end:g} s")
        raise DatasetError(f"no activity recognised {span}", where=str(folder)) from exc


def _majority(values: np.ndarray) -> str | None:
    objects = [v for v in values if v != NONE]
    return Counter(objects).most_common(1)[0][0] if objects else None


def _roles(activity: str, acted: np.ndarray, held: np.ndarray, last_held: str | None
           ) -> dict[str, str]:
    """The objects a recognised segment involved, as roles (method §1's parameters)."""
    acted_on, in_hand = _majority(acted), _majority(held)
    if activity == "Reach":
        return {"acted_on": acted_on} if acted_on else {}
    if activity in ("Take", "Release"):
        obj = in_hand or last_held
        return {"object_in_hand": obj} if obj else {}
    if activity == "PutSomethingSomewhere":
        return {k: v for k, v in (("object_in_hand", in_hand), ("target", acted_on)) if v}
    if activity == "Idle":
        return {}
    return {k: v for k, v in (("object_in_hand", in_hand), ("acted_on", acted_on)) if v}


def import_plan(files: Iterable[Path | str], plan: str, *, catalog: Path | str | None = None,
                name: str | None = None) -> tuple[Task, bool]:
    """A KnowRob plan class as a task (steps in a topological order) and whether the order is
    total. The files are read into a scratch knowledge base, never into the user's."""
    with KnowledgeBase.in_memory() as scratch:
        scratch.load(list(files), catalog=catalog)
        imported = read_plan(scratch, plan)
        steps = tuple(_imported_step(scratch, s) for s in imported.steps)
    local = vocab.expand(plan).rsplit("#", 1)[-1].rsplit("/", 1)[-1]
    task = Task(name or local, steps, imported.before, provenance=Provenance(plan=imported.plan))
    return task, imported.total


def _imported_step(scratch: KnowledgeBase, step_class: str) -> Step:
    """A plan's step class as a task step. A step class semrob minted in `export_plan` (under
    the task namespace) stands for its activity, and carries its roles and hand; any other
    (a KnowRob plan's own) is the activity itself."""
    if not step_class.startswith(vocab.TASK):
        return Step(step_class)
    parents = scratch.taxonomy.parents(step_class)
    activity = next((c for c in parents if c != vocab.OWL_THING), step_class)
    node = ox.NamedNode(step_class)
    roles = tuple(sorted((BY_ROLE_IRI[q.predicate.value], q.object.value)
                         for q in scratch.store.quads(node, None, None, None)
                         if q.predicate.value in BY_ROLE_IRI))
    hands = [HAND_OF.get(q.object.value) for q in
             scratch.store.quads(node, ox.NamedNode(HAND_PROPERTY), None, None)]
    return Step(activity, roles, hands[0] if hands else None)


def export_plan(task: Task) -> bytes:
    """The task as a KnowRob-style plan class: one step class per step (a subclass of its
    activity, so a task may do one activity twice), ordering scoped to the plan."""
    plan = f"{vocab.TASK}{task.name}/plan"
    steps = [f"{plan}#step{k}_{s.activity.rsplit('#', 1)[-1]}" for k, s in enumerate(task.steps)]
    # Roles and hand as annotations of the step class: import_plan reads them back.
    annotations = {iri: [(ROLES[role], value) for role, value in step.roles]
                   + ([(HAND_PROPERTY, HAND_CLASS[step.hand])] if step.hand else [])
                   for iri, step in zip(steps, task.steps)}
    return plan_rdfxml(plan, steps, task.before, label=task.name,
                       step_superclasses=dict(zip(steps, (s.activity for s in task.steps))),
                       step_annotations=annotations)
