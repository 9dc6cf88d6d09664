"""Instantiating a task for a robot and running it on a simulated one.

:func:`instantiate` binds the open roles (method §1: something = orange, somewhere = box)
from arguments or a perceived scene, each binding checked against the role's class by
subsumption, and maps every step to a robot primitive (through the activity's superclasses, so
a KnowRob activity aligned with semrob's finds its primitive too). :class:`SimulatedExecutor`
runs the sequence as a state machine per step (initialised, running, finished or failed) on a
small world model (what each hand holds, where objects are), keeping the order and
co-manipulation constraints between the hands; a failed step takes down only the steps that
depend on it, and the whole log is kept.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from semrob import vocab
from semrob.errors import BindingError, ExecutionError, UnknownRoleError, UnknownTermError
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.tasks.model import PARAMETERS, ROLE_ALIASES, ROLES, Task
from semrob.tasks.plans import topological_order

S = vocab.SEMROB

# Activity (its class or a superclass) → primitive and the roles it takes as arguments.
PRIMITIVES: dict[str, tuple[str, tuple[str, ...]]] = {
    S + "Reach": ("move_to", ("acted_on",)),
    S + "Take": ("grasp", ("object_in_hand",)),
    S + "PutSomethingSomewhere": ("place", ("object_in_hand", "target")),
    S + "Release": ("release", ("object_in_hand",)),
    S + "Idle": ("wait", ()),
    S + "Pour": ("pour", ("object_in_hand", "acted_on")),
    S + "GranularActivity": ("use_tool", ("object_in_hand", "acted_on")),
}
DEFAULT_HAND = "right_hand"


@dataclass(frozen=True)
class Action:
    """One step of the execution sequence: a primitive with its arguments, on one hand."""

    step: int
    activity: str
    primitive: str
    arguments: tuple[tuple[str, str], ...]  # (role, object name or IRI)
    hand: str

    def text(self) -> str:
        """``grasp(object_in_hand=orange_1) on right_hand``."""
        args = ", ".join(f"{r}={_short(v)}" for r, v in self.arguments)
        return f"{self.primitive}({args}) on {self.hand}"


@dataclass(frozen=True)
class ExecutionPlan:
    """The task's steps as primitives, in a topological order, with their constraints."""

    task: str
    actions: tuple[Action, ...]  # in step order
    order: tuple[int, ...]  # a topological order of the steps
    before: tuple[tuple[int, int], ...]
    together: tuple[tuple[int, int], ...]


def _short(iri: str) -> str:
    return iri.rsplit("#", 1)[-1].rsplit("/", 1)[-1]


def _object_class(kb: KnowledgeBase, value: str, scene: Mapping[str, str]) -> tuple[str, str]:
    """(what the robot acts on, its class): a scene object, a KB individual, or a class."""
    if value in scene:
        return value, kb.require_class(scene[value])
    iri = vocab.expand(value)
    if iri in kb.taxonomy:
        return iri, iri
    types = kb.taxonomy.types_of(iri)
    if types:  # its most specific class: the one with the most superclasses
        return iri, max(types, key=lambda c: len(kb.taxonomy.ancestors(c)))
    raise UnknownTermError(f"unknown object {value!r}: not in the scene, not an individual or "
                           "class of the knowledge base", where=value)


def instantiate(kb: KnowledgeBase, task: Task, bindings: Mapping[str, str] | None = None, *,
                scene: Mapping[str, str] | None = None) -> ExecutionPlan:
    """Bind the open roles and map each step to a primitive; refuse what does not fit."""
    bindings, scene = dict(bindings or {}), dict(scene or {})
    targets: dict[str, tuple[str, ...]] = {}
    for key in bindings:
        if key in PARAMETERS:
            targets[key] = PARAMETERS[key]
        elif ROLE_ALIASES.get(key, key) in ROLES:
            targets[key] = (ROLE_ALIASES.get(key, key),)
        else:
            raise UnknownRoleError(f"unknown role {key!r}; bind one of "
                                   f"{', '.join([*PARAMETERS, *ROLES])}", where=key)
    resolved = {key: _object_class(kb, value, scene) for key, value in bindings.items()}
    tax = kb.taxonomy
    actions, used = [], set()
    for index, step in enumerate(task.steps):
        primitive, arguments = _primitive(kb, step.activity)
        args = []
        # The primitive's own arguments first, in its order; any other role the step has
        # (a tool on a Take) is bound and checked too, and passed along.
        roles = [r for r in arguments if step.role(r)] + [r for r, _ in step.roles
                                                          if r not in arguments]
        for role in roles:
            value = step.role(role)
            if value not in tax:
                args.append((role, value))  # an individual: bound when recorded or edited
                continue
            chosen = next(((key, obj, cls) for key, (obj, cls) in resolved.items()
                           if role in targets[key]), None)
            if chosen is None:
                # Another role's object is not taken again, except that the tool may be
                # the object in hand (the knife held is the knife cutting).
                chosen = _from_scene(kb, scene, value, exclude={
                    o for r, o in args if not {r, role} <= {"object_in_hand", "tool"}})
            if chosen is None:
                raise BindingError(
                    f"role {role} of step {index} ({_short(step.activity)}) is open "
                    f"({_short(value)}): bind {_parameter_of(role)}=OBJECT or give a scene",
                    where=task.name)
            key, obj, cls = chosen
            if not tax.subsumes(cls, value):
                what = _short(obj) if obj == cls else f"{_short(obj)} ({_short(cls)})"
                raise BindingError(
                    f"{what} does not fit role {role} of step {index} "
                    f"({_short(step.activity)}), which needs a {_short(value)}",
                    where=f"{key}={bindings.get(key, obj)}")
            used.add(key)
            args.append((role, obj))
        actions.append(Action(index, step.activity, primitive, tuple(args),
                              step.hand or DEFAULT_HAND))
    unused = sorted(set(bindings) - used)
    if unused:
        raise BindingError(f"binding {unused[0]}={bindings[unused[0]]} fits no open role of "
                           f"task {task.name}", where=unused[0])
    names = [f"{i}:{_short(s.activity)}" for i, s in enumerate(task.steps)]
    order, _ = topological_order(len(task.steps), task.before, names)
    return ExecutionPlan(task.name, tuple(actions), tuple(order), task.before, task.together)


def _parameter_of(role: str) -> str:
    return next((p for p, roles in PARAMETERS.items() if role in roles), role)


def _from_scene(kb: KnowledgeBase, scene: Mapping[str, str], cls: str, *,
                exclude: set[str] = frozenset()):
    """The first scene object (by name) of the role's class that the step does not already
    use for another role, or None."""
    for name in sorted(set(scene) - exclude):
        obj_cls = kb.require_class(scene[name])
        if kb.taxonomy.subsumes(obj_cls, cls):
            return "scene", name, obj_cls
    return None


def _primitive(kb: KnowledgeBase, activity: str) -> tuple[str, tuple[str, ...]]:
    tax = kb.taxonomy
    if activity in PRIMITIVES:
        return PRIMITIVES[activity]
    # The nearest superclass with a primitive: the most ancestors of its own.
    known = [a for a in PRIMITIVES if activity in tax and tax.subsumes(activity, a)]
    if not known:
        raise ExecutionError(f"no robot primitive for activity {vocab.compact(activity)}",
                             where=activity)
    name, roles = PRIMITIVES[max(known, key=lambda a: len(tax.ancestors(a)))]
    if name == "use_tool":
        name = _short(activity).lower()  # cut, spread, flip...: the tool primitive by name
    return name, roles


# ================================================================================================
# The simulated robot
# ================================================================================================
@dataclass(frozen=True)
class Event:
    """One line of the execution log."""

    time: float
    step: int
    hand: str
    state: str  # initialised | running | finished | failed | skipped
    action: str
    message: str = ""

    def text(self) -> str:
        """``[  1.00 s] step 1 right_hand running  grasp(object_in_hand=orange_1)``."""
        tail = f"  ({self.message})" if self.message else ""
        return (f"[{self.time:6.2f} s] step {self.step} {self.hand:<10} {self.state:<11} "
                f"{self.action}{tail}")


@dataclass
class ExecutionLog:
    """Every event of a run; ``failed`` and ``skipped`` list the steps that did not finish."""

    events: list[Event] = field(default_factory=list)
    failed: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when every step finished."""
        return not self.failed and not self.skipped


@dataclass
class _World:
    holding: dict[str, str | None]
    located: dict[str, str] = field(default_factory=dict)  # object → where it was placed


DURATIONS = {"move_to": 1.2, "grasp": 0.6, "place": 1.4, "release": 0.6, "wait": 0.5}


class SimulatedExecutor:
    """Runs an execution plan on a simulated two-handed robot, step by step."""

    def __init__(self, *, fail: Iterable[int] = ()) -> None:
        # Steps whose primitive reports failure when it runs (a dropped object, a missed grasp).
        self.fail = set(fail)

    def schedule(self, plan: ExecutionPlan) -> dict[int, tuple[float, float]]:
        """Start and end of every step on the simulated clock, keeping every constraint.

        A step starts once its hand is free and every step before it has finished; two steps
        together overlap: neither finishes before the other has started (a hand holding the
        bread keeps holding while the other cuts). Solved by relaxation to the fixpoint.
        """
        steps = [a.step for a in plan.actions]
        hand = {a.step: a.hand for a in plan.actions}
        duration = {a.step: DURATIONS.get(a.primitive, 2.0) for a in plan.actions}
        preds = {s: {i for i, j in plan.before if j == s} for s in steps}
        # The same hand does one thing at a time, in the plan's order.
        previous = {}
        for s in plan.order:
            on_hand = [p for p in plan.order[:plan.order.index(s)] if hand[p] == hand[s]]
            previous[s] = on_hand[-1] if on_hand else None
        partners = {s: set() for s in steps}
        for i, j in plan.together:
            partners[i].add(j)
            partners[j].add(i)
        start = {s: 0.0 for s in steps}
        end = {s: duration[s] for s in steps}
        for _ in range(4 * len(steps) + 4):
            changed = False
            for s in plan.order:
                ready = max([end[p] for p in preds[s]] +
                            ([end[previous[s]]] if previous[s] is not None else []), default=0.0)
                finish = max([ready + duration[s]] + [start[p] for p in partners[s]])
                if ready > start[s] or finish > end[s]:
                    start[s], end[s] = max(start[s], ready), max(end[s], finish)
                    changed = True
            if not changed:
                return {s: (start[s], end[s]) for s in steps}
        raise ExecutionError("the order and together constraints cannot all be kept",
                             where=plan.task)

    def run(self, plan: ExecutionPlan) -> ExecutionLog:
        """Execute every step that can run; report each step's states on one clock."""
        log = ExecutionLog()
        times = self.schedule(plan)
        actions = {a.step: a for a in plan.actions}
        successors = {a.step: {j for i, j in plan.before if i == a.step} for a in plan.actions}
        world = _World({"left_hand": None, "right_hand": None})
        broken: set[int] = set()
        for s in sorted(times, key=lambda s: (times[s][0], s)):
            a = actions[s]
            begin, finish = times[s]
            if s in broken:
                log.events.append(Event(begin, s, a.hand, "skipped", a.text(),
                                        "a step it depends on failed"))
                log.skipped.append(s)
                continue
            log.events.append(Event(begin, s, a.hand, "initialised", a.text()))
            log.events.append(Event(begin, s, a.hand, "running", a.text()))
            problem = ("the primitive reported a failure" if s in self.fail
                       else _simulate(a, world))
            log.events.append(Event(finish, s, a.hand, "failed" if problem else "finished",
                                    a.text(), problem or ""))
            if problem:
                log.failed.append(s)
                # What depends on it cannot run, nor can its hand go on (what it holds is no
                # longer known); the other hand's independent steps carry on.
                frontier = set(successors[s]) | {t for t in times if t != s and
                                                 actions[t].hand == a.hand and
                                                 times[t][0] >= finish}
                while frontier:
                    t = frontier.pop()
                    if t not in broken:
                        broken.add(t)
                        frontier |= successors[t]
        log.events.sort(key=lambda e: (e.time, _STATE_ORDER[e.state], e.step))
        return log


_STATE_ORDER = {"finished": 0, "failed": 0, "skipped": 1, "initialised": 2, "running": 3}


def _simulate(action: Action, world: _World) -> str | None:
    """Apply a primitive to the world; the reason it cannot be done, or None."""
    args = dict(action.arguments)
    held = world.holding[action.hand]
    obj = args.get("object_in_hand")
    if action.primitive == "grasp":
        if held is not None and held == obj:
            return None  # already holding it: keeps the grasp
        if held is not None:
            return f"{action.hand} already holds {_short(held)}"
        other = [h for h, o in world.holding.items() if o == obj and h != action.hand]
        if obj is not None and other:
            return f"{_short(obj)} is held by {other[0]}"
        world.holding[action.hand] = obj
    elif action.primitive in ("place", "release"):
        if held is None or (obj is not None and held != obj):
            return (f"{action.hand} does not hold {_short(obj) if obj else 'anything'}"
                    + (f" (it holds {_short(held)})" if held else ""))
        if action.primitive == "place" and "target" in args:
            world.located[held] = args["target"]
        if action.primitive == "release":
            world.holding[action.hand] = None
    return None
