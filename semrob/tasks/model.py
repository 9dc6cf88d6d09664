"""A task as a value: named, ordered steps with roles, constraints and provenance.

A role is either open (a class IRI, such as ``semrob:Something`` or ``semrob:Fruit``: any
object of that kind will do, bound at execution time) or bound (an individual, ``orange_2``).
Which one it is, is the knowledge base's to say (:func:`semrob.tasks.execution.instantiate`);
the value itself only holds IRIs. Editing returns a new task: tasks are immutable.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from semrob import vocab
from semrob.errors import UnknownRoleError, ValidationError

# Role name → the annotation property that carries it on a semrob:TaskStep.
ROLES: dict[str, str] = {
    "object_in_hand": vocab.SEMROB + "roleObjectInHand",
    "acted_on": vocab.SEMROB + "roleObjectActedOn",
    "target": vocab.SEMROB + "roleTarget",
    "tool": vocab.SEMROB + "roleTool",
}
# Other names users type for roles.
ROLE_ALIASES = {"in_hand": "object_in_hand", "object": "object_in_hand", "oh": "object_in_hand",
                "oa": "acted_on", "place": "target"}
# Method §1's task parameters: "something" is whatever object a step handles (the one reached
# for, or the one held; the first of these roles a step has), "somewhere" where it goes.
PARAMETERS = {"something": ("acted_on", "object_in_hand"), "somewhere": ("target",)}
HANDS = ("left_hand", "right_hand")


def role_name(text: str, *, reaching: bool = False) -> str:
    """The canonical role for what a user typed (a parameter such as "something" names the
    role it fills in a step: acted_on in a reach, else the object in hand);
    UnknownRoleError otherwise."""
    if text in PARAMETERS:
        roles = PARAMETERS[text]
        return roles[0] if reaching or len(roles) == 1 else roles[1]
    name = ROLE_ALIASES.get(text, text)
    if name not in ROLES:
        raise UnknownRoleError(f"unknown role {text!r}; roles are {', '.join(ROLES)} "
                               f"(or {', '.join([*ROLE_ALIASES, *PARAMETERS])})", where=text)
    return name


@dataclass(frozen=True)
class Step:
    """One activity with its roles, done by one hand (or either, when ``hand`` is None)."""

    activity: str  # activity class IRI
    roles: tuple[tuple[str, str], ...] = ()  # (role name, class or individual IRI), sorted
    hand: str | None = None
    start: float | None = None  # where it was recognised on the demonstration's timeline
    end: float | None = None

    def __post_init__(self) -> None:
        for name, _ in self.roles:
            role_name(name)
        if self.hand is not None and self.hand not in HANDS:
            raise ValidationError(f"unknown hand {self.hand!r}; hands are {', '.join(HANDS)}",
                                  where=self.activity)

    @classmethod
    def of(cls, activity: str, hand: str | None = None, **roles: str) -> "Step":
        """A step from an activity and role=IRI keywords (prefixed names expanded)."""
        return cls(vocab.expand(activity),
                   tuple(sorted((role_name(k), vocab.expand(v)) for k, v in roles.items())),
                   hand)

    def role(self, name: str) -> str | None:
        """The IRI filling a role, or None."""
        return dict(self.roles).get(role_name(name))


@dataclass(frozen=True)
class Provenance:
    """Where a task came from: a demonstration, its time range and the recogniser model, or
    the KnowRob plan it was imported from."""

    demonstration: str | None = None
    start: float | None = None
    end: float | None = None
    model: str | None = None
    plan: str | None = None


@dataclass(frozen=True)
class Task:
    """A named, ordered sequence of steps, with partial-order and together constraints."""

    name: str
    steps: tuple[Step, ...]
    before: tuple[tuple[int, int], ...] = ()  # (i, j): step i finishes before step j starts
    together: tuple[tuple[int, int], ...] = ()  # (i, j): run at once, on both hands
    provenance: Provenance = field(default_factory=Provenance)
    version: int = 0  # 0 until saved
    saved_at: str | None = None

    def __post_init__(self) -> None:
        vocab.task_graph(self.name)  # refuses names that cannot name a graph
        n = len(self.steps)
        for i, j in (*self.before, *self.together):
            if not (0 <= i < n and 0 <= j < n) or i == j:
                raise ValidationError(f"constraint ({i}, {j}) does not name two of the "
                                      f"{n} steps", where=self.name)

    @classmethod
    def sequence(cls, name: str, steps, **kwargs) -> "Task":
        """A task whose steps run one after another, in the order given."""
        steps = tuple(steps)
        return cls(name, steps, tuple((i, i + 1) for i in range(len(steps) - 1)), **kwargs)

    # --- editing (each returns a new task) ------------------------------------------------------
    def without(self, index: int) -> "Task":
        """The task with one step deleted (constraints through it are bridged)."""
        self._check(index)
        keep = [i for i in range(len(self.steps)) if i != index]
        through = {(a, b) for a, i in self.before if i == index
                   for j, b in self.before if j == index}
        return self._renumbered(keep, set(self.before) | through)

    def moved(self, index: int, to: int) -> "Task":
        """The task with one step moved to position ``to``; a sequence stays a sequence."""
        self._check(index)
        self._check(to)
        order = [i for i in range(len(self.steps)) if i != index]
        order.insert(to, index)
        if self._is_chain():
            steps = tuple(self.steps[i] for i in order)
            return replace(self, steps=steps,
                           before=tuple((i, i + 1) for i in range(len(steps) - 1)),
                           together=tuple(sorted((order.index(a), order.index(b))
                                                 for a, b in self.together)))
        return self._renumbered(order, set(self.before))

    def relabelled(self, index: int, activity: str) -> "Task":
        """The task with one step's activity replaced."""
        self._check(index)
        steps = list(self.steps)
        steps[index] = replace(steps[index], activity=vocab.expand(activity))
        return replace(self, steps=tuple(steps))

    def renamed(self, name: str) -> "Task":
        """The same task under another name (a new, unsaved task)."""
        return replace(self, name=name, version=0, saved_at=None)

    def _check(self, index: int) -> None:
        if not 0 <= index < len(self.steps):
            held = (f"steps 0-{len(self.steps) - 1}" if len(self.steps) > 1
                    else "step 0 only" if self.steps else "no steps yet")
            raise ValidationError(f"no step {index}; the task has {held}", where=self.name)

    def _is_chain(self) -> bool:
        return set(self.before) == {(i, i + 1) for i in range(len(self.steps) - 1)}

    def _renumbered(self, order: list[int], before: set[tuple[int, int]]) -> "Task":
        new = {old: k for k, old in enumerate(order)}
        return replace(
            self, steps=tuple(self.steps[i] for i in order),
            before=tuple(sorted((new[a], new[b]) for a, b in before if a in new and b in new)),
            together=tuple(sorted((new[a], new[b]) for a, b in self.together
                                  if a in new and b in new)))
