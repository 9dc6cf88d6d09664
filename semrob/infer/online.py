"""Online recognition per hand, activity segments, and explanations of every answer.

The online form answers one state at a time from the same compiled rules as the batch form
(so both give the same activity for the same state); answers are remembered per distinct
state, which a demonstration repeats thousands of times. An explanation names the rule that
fired, the subsumption chain that let each object through (Bread ⊑ Food ⊑ Something), and —
when no rule fits — the knowledge-base fallback: the object generalised up the taxonomy until a
rule fits, said so, or ``unknown``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from semrob.infer.recognise import UNKNOWN, CompiledRecogniser
from semrob.learn.activity import NONE, Rule


class OnlineRecogniser:
    """``push(state) -> activity`` for one hand."""

    def __init__(self, compiled: CompiledRecogniser) -> None:
        self.compiled = compiled
        self._seen: dict[tuple[str, str, str], str] = {}

    def push(self, motion: str, acted_on: str, in_hand: str) -> str:
        """The activity of one more state."""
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


def segments(times: Sequence[float], activities: Sequence[str], *, min_duration: float = 0.1
             ) -> list[Segment]:
    """Runs of one activity; a run shorter than ``min_duration`` joins the one before it."""
    times = np.asarray(times, dtype=np.float64)
    if len(times) == 0:
        return []
    step = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    runs: list[list] = []
    for t, a in zip(times, activities):
        if runs and runs[-1][2] == a:
            runs[-1][1] = t + step
        else:
            runs.append([t, t + step, a])
    merged: list[list] = []
    for run in runs:
        if merged and (run[1] - run[0] < min_duration or merged[-1][2] == run[2]):
            merged[-1][1] = run[1]
        else:
            merged.append(run)
    if len(merged) > 1 and merged[0][1] - merged[0][0] < min_duration:
        merged[1][0] = merged[0][0]
        merged.pop(0)
    return [Segment(float(s), float(e), str(a)) for s, e, a in merged]


@dataclass
class Explanation:
    """Why a state got its activity."""

    activity: str
    rules: list[Rule] = field(default_factory=list)  # the basic rule, then the granular one
    chains: dict[str, list[str]] = field(default_factory=dict)  # attribute → X ⊑ … ⊑ class
    generalised: dict[str, str] = field(default_factory=dict)  # attribute → class it became

    def text(self) -> str:
        """One readable paragraph."""
        if not self.rules:
            return f"{self.activity}: no rule fits, even with the objects generalised"
        parts = [f"{self.activity}: rule {rule_text(r)}" for r in self.rules]
        for attribute, chain in self.chains.items():
            parts.append(f"{attribute}: " + " ⊑ ".join(_short(c) for c in chain))
        for attribute, cls in self.generalised.items():
            parts.append(f"{attribute} generalised to {_short(cls)} (knowledge-base fallback)")
        return "; ".join(parts)


def _short(iri: str) -> str:
    return iri.rsplit("#", 1)[-1]


def rule_text(rule: Rule) -> str:
    tests = " ∧ ".join(f"{a} ∈ {{{', '.join(_short(v) for v in vs)}}}"
                       for a, vs in rule.conditions.items())
    return f"{tests or 'true'} → {rule.activity} ({rule.support:g}/{rule.errors:g})"


def explain(compiled: CompiledRecogniser, motion: str, acted_on: str, in_hand: str
            ) -> Explanation:
    """The rule that fired and the subsumption chains, or the fallback that made one fire."""
    objects = {"acted_on": acted_on, "in_hand": in_hand}
    result = compiled.recognise([motion], [acted_on], [in_hand])
    if result.activity[0] != UNKNOWN:
        return _explained(compiled, str(result.activity[0]), int(result.basic_rule[0]),
                          int(result.granular_rule[0]), objects, {})
    taxonomy = compiled.taxonomy
    # Fallback: walk each object up the taxonomy, nearest superclasses first, until a rule fits.
    for attribute in ("acted_on", "in_hand"):
        frontier = [objects[attribute]] if objects[attribute] != NONE else []
        seen: set[str] = set()
        while frontier:
            following = []
            for cls in frontier:
                for parent in taxonomy.parents(cls):
                    if parent in seen:
                        continue
                    seen.add(parent)
                    trial = dict(objects, **{attribute: parent})
                    found = compiled.recognise([motion], [trial["acted_on"]],
                                               [trial["in_hand"]])
                    if found.activity[0] != UNKNOWN:
                        return _explained(compiled, str(found.activity[0]),
                                          int(found.basic_rule[0]), int(found.granular_rule[0]),
                                          trial, {attribute: parent})
                    following.append(parent)
            frontier = following
    return Explanation(UNKNOWN)


def _explained(compiled, activity, basic, granular, objects, generalised) -> Explanation:
    rules = [compiled.rules[basic]] + ([compiled.rules[granular]] if granular >= 0 else [])
    chains = {}
    for rule in rules:
        for attribute, values in rule.conditions.items():
            if attribute == "motion" or objects.get(attribute, NONE) == NONE:
                continue
            for value in values:
                if value != NONE and compiled.taxonomy.subsumes(objects[attribute], value):
                    chains[attribute] = compiled.taxonomy.chain(objects[attribute], value)
                    break
    return Explanation(activity, rules,
                       chains, generalised)
