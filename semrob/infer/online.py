"""Online recognition per hand, activity segments, and explanations of every answer.

The online form answers one state at a time from the same compiled rules as the batch form
(so both give the same activity for the same state); answers are remembered per distinct
state, which a demonstration repeats thousands of times. An explanation names the rule that
fired, the subsumption chain that let each object through (Bread ⊑ Food ⊑ Something), and —
when no rule fitted as it was — the knowledge-base fallback: the class the object was
generalised to (:mod:`semrob.infer.recognise`), said so; ``unknown`` when nothing fits.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from semrob.errors import ValidationError
from semrob.infer.recognise import MOTION_CODES, UNKNOWN, CompiledRecogniser
from semrob.learn.activity import GRANULAR, NONE, Rule


class OnlineRecogniser:
    """``push(state) -> activity`` for one hand."""

    def __init__(self, compiled: CompiledRecogniser) -> None:
        self.compiled = compiled
        self._seen: dict[tuple[str, str, str], str] = {}
        self._stamp = compiled.stamp

    def push(self, motion: str, acted_on: str, in_hand: str) -> str:
        """The activity of one more state."""
        stamp = self.compiled.stamp
        if stamp != self._stamp:  # the knowledge base's classes changed: answer anew
            self._seen.clear()
            self._stamp = stamp
        key = (motion, acted_on, in_hand)
        answer = self._seen.get(key)
        if answer is None:
            answer = str(self.compiled.recognise([motion], [acted_on], [in_hand]).activity[0])
            self._seen[key] = answer
        return answer


@dataclass(frozen=True)
class Segment:
    """An activity interval of one hand."""

    start: float
    end: float
    activity: str


def segments(times: Sequence[float], activities: Sequence[str], *, min_duration: float = 0.1,
             step: float | None = None) -> list[Segment]:
    """Runs of one activity; a run shorter than ``min_duration`` joins the one before it (short
    runs at the start join the first long one, and a recording of short runs only is one
    segment, of the activity that lasted longest).

    A run ends where the next frame begins, so the segments tile the frames' time however
    unevenly they come; across a gap of more than 1.5 frame steps (frames nobody tracked), and
    after the last frame, it ends one step after its own last frame, so no segment claims time
    that no frame saw. A gap longer than ``min_duration`` too parts the recording: the frames
    on either side are segmented apart, even where one activity goes on across it.

    ``step`` is the frames' period when it is known (1 / the recording's rate); without it,
    the median step between frames, which a recording of one frame does not have (its segment
    then lasts no time) and one of three frames around a gap does not tell. Durations are compared with a nanosecond of slack: ten frames at 100 Hz
    last ``min_duration=0.1`` wherever they fall.
    """
    if step is not None and (not isinstance(step, numbers.Real) or isinstance(step, bool)
                             or not 0 < step < float("inf")):
        raise ValidationError(f"the frame step must be a positive number of seconds, not "
                              f"{step!r}", where="segments")
    times = np.asarray(times, dtype=np.float64)
    if len(times) == 0:
        return []
    if len(times) != len(activities):
        raise ValidationError(f"{len(times)} times for {len(activities)} activities",
                              where="segments")
    if not np.isfinite(times).all():
        raise ValidationError("a frame's time is not finite", where="segments")
    steps = np.diff(times)
    if (steps <= 0).any():
        i = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise ValidationError(f"time goes backwards (or repeats) at frame {i}: "
                              f"{times[i]:g} after {times[i - 1]:g}", where="segments")
    if step is None:
        step = float(np.median(steps)) if len(steps) else 0.0
    gap = steps > 1.5 * step
    ends = np.append(np.where(gap, times[:-1] + step, times[1:]), times[-1] + step)
    # A stretch nobody tracked parts the recording, each side segmented on its own, once it
    # lasts as long as an activity may (shorter, it is a hole a run bridges, and jittered
    # clocks make steps of over 1.5 periods without a frame missing).
    cuts = (np.flatnonzero(steps > max(1.5 * step, min_duration)) + 1).tolist()
    activities = list(activities)
    found: list[Segment] = []
    for lo, hi in zip([0] + cuts, cuts + [len(times)]):
        found += _stretch_segments(times[lo:hi].tolist(), ends[lo:hi].tolist(),
                                   activities[lo:hi], min_duration)
    return found


def _stretch_segments(times: list[float], ends: list[float], activities: list[str],
                      min_duration: float) -> list[Segment]:
    """The segments of frames with no gap between them (each frame ends at ``ends``)."""
    runs: list[list] = []
    for t, end, a in zip(times, ends, activities):
        if runs and runs[-1][2] == a:
            runs[-1][1] = end
        else:
            runs.append([t, end, a])

    def short(run: list) -> bool:
        return run[1] - run[0] < min_duration - 1e-9

    merged: list[list] = []
    leading: list[list] = []  # short runs before the first long one, which they join
    for run in runs:
        if merged and (short(run) or merged[-1][2] == run[2]):
            merged[-1][1] = run[1]
        elif not merged and short(run):
            leading.append(run)
        else:
            merged.append(run)
    if leading and merged:
        merged[0][0] = leading[0][0]
    elif leading:  # every run is short: one segment, of the activity that lasted longest
        lasted: dict[str, float] = {}
        for start, end, activity in leading:
            lasted[activity] = lasted.get(activity, 0.0) + end - start
        merged = [[leading[0][0], leading[-1][1], max(lasted, key=lasted.get)]]
    return [Segment(float(s), float(e), str(a)) for s, e, a in merged]


@dataclass
class Explanation:
    """Why a state got its activity."""

    activity: str
    rules: list[Rule] = field(default_factory=list)  # the basic rule, then the granular one
    chains: dict[str, list[str]] = field(default_factory=dict)  # attribute → X ⊑ … ⊑ class
    generalised: dict[str, str] = field(default_factory=dict)  # attribute → class it became
    # attribute → the fallback's path: the object up to the class it became, then the rule's
    # class below that (Spoon ⊑ Tool ⊒ Knife)
    fallback_paths: dict[str, list[str]] = field(default_factory=dict)

    def text(self) -> str:
        """One readable paragraph."""
        if not self.rules:
            return f"{self.activity}: no rule fits, even with the objects generalised"
        parts = [f"{self.activity}: rule {rule_text(r)}" for r in self.rules]
        for attribute, chain in self.chains.items():
            parts.append(f"{attribute}: " + " ⊑ ".join(_short(c) for c in chain))
        if self.activity == GRANULAR:
            parts.append("no granular rule fits, even with the objects generalised: an "
                         "activity the model does not know yet (name it with `semrob label`)")
        for attribute, cls in self.generalised.items():
            path = self.fallback_paths.get(attribute, [])
            shown = (" ⊑ ".join(_short(c) for c in path[:-1]) + f" ⊒ {_short(path[-1])}"
                     if len(path) > 1 else _short(cls))
            parts.append(f"{attribute} generalised to {_short(cls)} (knowledge-base fallback: "
                         f"no rule for it as it is): {shown}")
        return "; ".join(parts)


def _short(iri: str) -> str:
    return iri.rsplit("#", 1)[-1]


def rule_text(rule: Rule) -> str:
    """A rule in one line: its tests joined by ∧ (each attribute ∈ the classes or values it
    allows, by local name), → its activity, then (support/errors), the leaf's training weight
    and the weight of it misclassified: ``motion ∈ {move} ∧ acted_on ∈ {Food} → Reach (12/0)``.
    A rule without tests reads ``true → ...``.
    """
    tests = " ∧ ".join(f"{a} ∈ {{{', '.join(_short(v) for v in vs)}}}"
                       for a, vs in rule.conditions.items())
    return f"{tests or 'true'} → {rule.activity} ({rule.support:g}/{rule.errors:g})"


def explain(compiled: CompiledRecogniser, motion: str, acted_on: str, in_hand: str
            ) -> Explanation:
    """The rule that fired and the subsumption chains, or the fallback that made one fire."""
    objects = {"acted_on": acted_on, "in_hand": in_hand}
    result = compiled.recognise([motion], [acted_on], [in_hand])
    activity = str(result.activity[0])
    if activity == UNKNOWN:
        return Explanation(UNKNOWN)
    basic, granular = int(result.basic_rule[0]), int(result.granular_rule[0])
    taxonomy = compiled.taxonomy
    rules = [compiled.rules[basic]] + ([compiled.rules[granular]] if granular >= 0 else [])
    generalised: dict[str, str] = {}
    paths: dict[str, list[str]] = {}
    through: set[tuple[int, str]] = set()  # (rule, attribute) passed only by the fallback
    if result.generalised[0]:
        for step, index in (("basic", basic), ("granular", granular)):
            found = compiled.fallback(step, MOTION_CODES[motion], acted_on, in_hand)
            if index < 0 or found is None or found[0] != index:
                continue
            rule = compiled.rules[index]
            for attribute, cls in found[1].items():
                key = attribute if attribute not in generalised else f"{attribute} ({step})"
                generalised[key] = cls
                below = next((v for v in rule.conditions[attribute]
                              if v != NONE and taxonomy.subsumes(v, cls)), None)
                paths[key] = (taxonomy.chain(objects[attribute], cls)
                              + ([below] if below else []))
                through.add((index, attribute))
    chains: dict[str, list[str]] = {}
    for index, rule in ((basic, rules[0]), (granular, rules[-1])):
        for attribute, values in rule.conditions.items():
            if (attribute == "motion" or objects.get(attribute, NONE) == NONE
                    or (index, attribute) in through):
                continue
            value = compiled.passed_class(rule.step, attribute, objects[attribute], values)
            if value is not None:
                # The first rule's chain is the longer one (the basic rule tests the model's
                # level, Something; the granular rule a kind of tool).
                chains.setdefault(attribute, taxonomy.chain(objects[attribute], value))
    return Explanation(activity, rules, chains, generalised, paths)


@dataclass
class SegmentExplanation:
    """Why a segment is its activity: its frames, and its commonest state explained."""

    hand: str
    segment: Segment
    frames: tuple[int, int]  # first and last frame index of the segment (inclusive)
    state: tuple[str, str, str]  # the commonest state among the frames given the activity
    support: int  # how many of the segment's frames have that state and that activity
    explanation: Explanation

    def text(self) -> str:
        """One line: hand, interval, frames, state, then the explanation."""
        first, last = self.frames
        state = ", ".join(f"{name}={_short(v)}"
                          for name, v in zip(("motion", "acted_on", "in_hand"), self.state))
        return (f"{self.hand} {self.segment.start:.2f}-{self.segment.end:.2f} "
                f"frames {first}-{last} ({self.support} in state {state}): "
                f"{self.explanation.text()}")


def explain_segments(compiled: CompiledRecogniser, hand: str, times: Sequence[float],
                     motion: Sequence[str], acted_on: Sequence[str], in_hand: Sequence[str],
                     activities: Sequence[str], found: Sequence[Segment], *,
                     frame_numbers: Sequence[int] | None = None
                     ) -> list[SegmentExplanation]:
    """Each segment of one hand explained by the frames in it that carry its activity.

    ``frame_numbers``: each state's frame in the recording (default: its position here), as
    the explanation names the segment's first and last frame.
    """
    times = np.asarray(times, dtype=np.float64)
    numbers = np.arange(len(times)) if frame_numbers is None else np.asarray(frame_numbers)
    activities = np.asarray(activities, dtype=object)
    out = []
    for seg in found:
        inside = np.flatnonzero((times >= seg.start - 1e-9) & (times < seg.end - 1e-9))
        if not len(inside):
            continue
        carrying = inside[activities[inside] == seg.activity]
        pool = carrying if len(carrying) else inside
        counts: dict[tuple[str, str, str], int] = {}
        for i in pool:
            key = (str(motion[i]), str(acted_on[i]), str(in_hand[i]))
            counts[key] = counts.get(key, 0) + 1
        state, support = max(counts.items(), key=lambda kv: kv[1])
        out.append(SegmentExplanation(hand, seg, (int(numbers[inside[0]]),
                                                  int(numbers[inside[-1]])), state,
                                      support, explain(compiled, *state)))
    return out
