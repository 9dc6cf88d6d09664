"""Batch recognition on the compiled path: the rules as arrays, the taxonomy's closure.

A state matches a rule when its motion is one of the rule's and each object is ``none`` where
the rule says ``none`` or has a class subsumed by one of the rule's classes; the first matching
rule in the model's order wins (the order the Prolog module's clauses have, so both paths give
one answer). No rule: ``unknown``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from semrob.learn.activity import GRANULAR, NONE, ActivityRecogniser

UNKNOWN = "unknown"


@dataclass
class Recognised:
    """Per state: the activity and the index of the rule that fired (-1: none)."""

    activity: np.ndarray
    basic_rule: np.ndarray
    granular_rule: np.ndarray


class CompiledRecogniser:
    """The model's rules against a taxonomy, vectorised over states."""

    def __init__(self, model: ActivityRecogniser, taxonomy) -> None:
        self.model = model
        self.taxonomy = taxonomy
        self.rules = model.rules_

    def _object_match(self, ids: np.ndarray, is_none: np.ndarray, values) -> np.ndarray:
        ok = np.zeros(len(ids), dtype=bool)
        for value in values:
            if value == NONE:
                ok |= is_none
            else:
                sup = self.taxonomy.ids([value])[0]
                if sup >= 0:
                    ok |= ~is_none & self.taxonomy.subsumes_batch(ids, np.full(len(ids), sup))
        return ok

    def recognise(self, motion: Sequence[str], acted_on: Sequence[str], in_hand: Sequence[str]
                  ) -> Recognised:
        """The activity of every state (object class IRIs or "none")."""
        motion = np.asarray(motion, dtype=object)
        objects = {"acted_on": np.asarray(acted_on, dtype=object),
                   "in_hand": np.asarray(in_hand, dtype=object)}
        n = len(motion)
        # Work on the distinct states only: demonstrations repeat a handful of them.
        keys = np.array([f"{m}\x00{a}\x00{h}" for m, a, h in
                         zip(motion, objects["acted_on"], objects["in_hand"])], dtype=object)
        unique, inverse = np.unique(keys, return_inverse=True)
        parts = [k.split("\x00") for k in unique]
        u_motion = np.array([p[0] for p in parts], dtype=object)
        u_objects = {"acted_on": np.array([p[1] for p in parts], dtype=object),
                     "in_hand": np.array([p[2] for p in parts], dtype=object)}
        ids = {k: self.taxonomy.ids(list(v)) for k, v in u_objects.items()}
        nones = {k: v == NONE for k, v in u_objects.items()}
        m = len(unique)
        basic = np.full(m, -1)
        granular = np.full(m, -1)
        for index, rule in enumerate(self.rules):
            target = basic if rule.step == "basic" else granular
            todo = target < 0
            if not todo.any():
                continue
            ok = todo.copy()
            for attribute, values in rule.conditions.items():
                if attribute == "motion":
                    ok &= np.isin(u_motion, list(values))
                else:
                    ok &= self._object_match(ids[attribute], nones[attribute], values)
            target[ok] = index
        activity = np.array([UNKNOWN] * m, dtype=object)
        for i in range(m):
            if basic[i] >= 0:
                conclusion = self.rules[basic[i]].activity
                if conclusion == GRANULAR and granular[i] >= 0:
                    conclusion = self.rules[granular[i]].activity
                activity[i] = conclusion
        used = np.array([b >= 0 and self.rules[b].activity == GRANULAR for b in basic])
        granular[~used] = -1
        return Recognised(activity[inverse], basic[inverse], granular[inverse])


def recognise_prolog(engine, module: str, motion: Sequence[str], acted_on: Sequence[str],
                     in_hand: Sequence[str]) -> np.ndarray:
    """The same answers through Prolog: one ``activity/4`` goal per state, in one batch call."""
    from semrob.prolog import terms
    goals = [terms.goal("activity", m, a, h, terms.Var("A"))
             for m, a, h in zip(motion, acted_on, in_hand)]
    answers = engine.ask_batch(goals, module=module)
    return np.array([a["A"] if a else UNKNOWN for a in answers], dtype=object)
