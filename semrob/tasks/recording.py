"""Recording a task: start it by name, feed it what was recognised on both hands, stop.

Method §1, "Task generator": the activities inferred between the start and the end mark
become the task's steps, in order; idle stretches are not steps (there is nothing to execute);
the steps of the two hands are ordered by the dependency table (same hand: one after another;
across hands: the nearest predecessor, or together when they overlap). The draft can then be
edited (:meth:`Task.without`, :meth:`Task.moved`, :meth:`Task.relabelled`) before it is saved.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from semrob import vocab
from semrob.errors import TaskError
from semrob.infer.comanipulation import dependency_table
from semrob.infer.online import Segment
from semrob.infer.recognise import UNKNOWN
from semrob.tasks.model import Provenance, Step, Task, role_name

IDLE = vocab.SEMROB + "Idle"


@dataclass
class _Fed:
    hand: str
    segment: Segment
    roles: dict[str, str]


@dataclass
class TaskRecorder:
    """A task being recorded; :meth:`stop` gives the draft :class:`Task`."""

    name: str
    demonstration: str | None = None
    model: str | None = None
    _fed: list[_Fed] = field(default_factory=list)
    _manual: list[Step] = field(default_factory=list)
    stopped: bool = False

    def __post_init__(self) -> None:
        vocab.task_graph(self.name)  # a name that can name a graph, or InvalidNameError

    def feed(self, hand: str, segment: Segment, **roles: str) -> None:
        """One recognised activity interval of one hand, with the objects it involved."""
        self._check_open()
        self._fed.append(_Fed(hand, segment, {role_name(k): vocab.expand(v)
                                              for k, v in roles.items() if v}))

    def add(self, step: Step) -> None:
        """A step given by hand (``semrob task add``), after everything fed so far."""
        self._check_open()
        self._manual.append(step)

    def _check_open(self) -> None:
        if self.stopped:
            raise TaskError(f"recording of {self.name!r} has stopped", where=self.name)

    def stop(self) -> Task:
        """End the recording: the draft task, steps in the order they happened."""
        self._check_open()
        self.stopped = True
        # Idle is no step, and neither is a stretch no rule recognised.
        fed = [f for f in self._fed
               if vocab.expand(f.segment.activity) != IDLE and f.segment.activity != UNKNOWN]
        table = dependency_table({h: [f.segment for f in fed if f.hand == h]
                                  for h in sorted({f.hand for f in fed})}, skip=())
        by_key = {(f.hand, f.segment.start): f for f in fed}
        steps, before, together = [], set(), set()
        last_on_hand: dict[str, int] = {}
        for row in table.steps:
            f = by_key[(row.hand, row.start)]
            steps.append(Step(vocab.expand(f.segment.activity), tuple(sorted(f.roles.items())),
                              row.hand, row.start, row.end))
            if row.hand in last_on_hand:
                before.add((last_on_hand[row.hand], row.index))
            last_on_hand[row.hand] = row.index
        for c in table.constraints:
            (together if c.kind == "together" else before).add((c.a, c.b))
        for step in self._manual:
            if steps:
                before.add((len(steps) - 1, len(steps)))
            steps.append(step)
        if not steps:
            raise TaskError(f"nothing was recorded for {self.name!r}", where=self.name)
        times = [t for s in steps for t in (s.start, s.end) if t is not None]
        return Task(self.name, tuple(steps), tuple(sorted(before)), tuple(sorted(together)),
                    Provenance(self.demonstration, min(times) if times else None,
                               max(times) if times else None, self.model))
