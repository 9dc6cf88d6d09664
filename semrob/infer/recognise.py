"""Batch recognition on the compiled path: the rules as arrays, the taxonomy's closure.

A state matches a rule when its motion is one of the rule's and each object is ``none`` where
the rule says ``none`` or passes one of the rule's classes C: its class is a kind of C and of
no class strictly below C that the step's rules test for that object elsewhere. The tree split
on the classes as they were, so a branch of the more specific class takes the object (with a
Bottle rule and a WineBottle rule, a wine bottle goes by the WineBottle rule, whichever comes
first). The first matching rule in the model's order wins (the order the Prolog module's
clauses have, so both paths give one answer).

When no rule of a step matches, the knowledge-base fallback generalises the objects: an object
of class X passes a rule's class C at the cost of the most specific class P above both (X ⊑ P,
C ⊑ P, P strictly below the model's level, cost = the number of named classes P covers, P
included and equivalent names counted once), and the rule of least total cost wins, the first
in order on ties. A pitcher in hand (Pitcher ⊑ PouringVessel, Bottle ⊑ PouringVessel) thus
pours as the bottle does; at the model's level itself everything is alike, so nothing is
generalised that far. No rule: ``unknown``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import repeat
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from semrob.errors import PrologError, ValidationError
from semrob.learn.activity import GRANULAR, NONE, ActivityRecogniser, check_fitted

if TYPE_CHECKING:
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.kb.taxonomy import Taxonomy
    from semrob.prolog.engine import PrologEngine

UNKNOWN = "unknown"


@dataclass
class Recognised:
    """Per state: the activity and the index of the rule that fired (-1: none)."""

    activity: np.ndarray
    basic_rule: np.ndarray
    granular_rule: np.ndarray
    # True where a rule fired only through the knowledge-base fallback (objects generalised).
    generalised: np.ndarray | None = None


class EncodedStates(NamedTuple):
    """States as the compiled path takes them, and the taxonomy stamp they were encoded at."""

    motion: np.ndarray
    acted_on: np.ndarray
    in_hand: np.ndarray
    stamp: tuple


MOTION_CODES = {"not_move": 0, "move": 1, "tool_use": 2}
# The detector's motion for a frame it could not see (a tracking dropout): no rule fits it,
# nothing is generalised for it, and it is ``unknown`` on every path (the Prolog rules fit no
# clause to it either). Any other name is refused.
UNTRACKED = "unknown"
UNTRACKED_CODE = 3  # a fourth row of the basic step's table, where no rule fits
NONE_ID = -2  # "none" among taxonomy ids; -1 is a class the taxonomy does not know


_ENCODED_MOTIONS = {**MOTION_CODES, UNTRACKED: UNTRACKED_CODE}


class _TestedClasses:
    """The classes one step's rules test for one object, against one taxonomy revision.

    ``under[c, j]``: class ``c`` is a kind of tested class ``j``; ``strictly_below[i, j]``:
    tested class ``i`` is a kind of ``j`` and not the other way round.
    """

    def __init__(self, taxonomy: Taxonomy, classes: Sequence[str]) -> None:
        self.classes = [c for c in sorted(set(classes)) if c in taxonomy.index_]
        self.position = {c: j for j, c in enumerate(self.classes)}
        k = len(taxonomy.classes_)
        ids = taxonomy.ids(self.classes)
        all_ids = np.arange(k)
        self.under = (np.stack([taxonomy.subsumes_batch(all_ids, np.full(k, i)) for i in ids],
                               axis=1) if len(ids) else np.zeros((k, 0), dtype=bool))
        among = self.under[ids] if len(ids) else np.zeros((0, 0), dtype=bool)
        self.strictly_below = among & ~among.T

    def passing(self, group: Sequence[str]) -> np.ndarray:
        """Per taxonomy class, whether it passes a test of ``group``'s classes."""
        inside = np.zeros(len(self.classes), dtype=bool)
        inside[[self.position[c] for c in group if c in self.position]] = True
        if not inside.any():
            return np.zeros(len(self.under), dtype=bool)
        # Blocked from g: also a kind of a class outside the group strictly below g.
        blocked = (self.under[:, ~inside].astype(np.int32)
                   @ self.strictly_below[np.ix_(~inside, inside)].astype(np.int32)) > 0
        return (self.under[:, inside] & ~blocked).any(axis=1)

    def passed(self, class_id: int, group: Sequence[str]) -> str | None:
        """The first of ``group``'s classes one class passes (None: it passes none)."""
        row = self.under[class_id]
        outside = [j for c, j in self.position.items() if c not in group]
        for c in group:
            j = self.position.get(c)
            if j is not None and row[j] and not any(row[u] and self.strictly_below[u, j]
                                                    for u in outside):
                return c
        return None


class CompiledRecogniser:
    """The model's rules against a taxonomy, as lookup tables over class ids.

    For every rule and object attribute, one boolean per taxonomy class says whether an object
    of that class passes the rule's test (the closure answers it once, at compile time); the
    classes that pass the same tests share a signature, and each step's first fitting rule is
    tabled per motion and pair of signatures, so a state costs three table lookups, with no
    per-state call into anything.
    """

    def __init__(self, model: ActivityRecogniser, taxonomy: Taxonomy | KnowledgeBase
                 ) -> None:
        """``taxonomy``: a Taxonomy, or a knowledge base (then always its current one)."""
        check_fitted(model)
        self.model = model
        self._source = taxonomy
        self.rules = model.rules_
        self._compile()

    @property
    def taxonomy(self) -> Taxonomy:
        """The taxonomy answers come from: the knowledge base's current one, if given one."""
        source = self._source
        return source.taxonomy if hasattr(source, "taxonomy") else source

    def _stale(self) -> bool:
        taxonomy = self.taxonomy
        if taxonomy.retired_:
            raise ValidationError("the knowledge base rebuilt its taxonomy after this "
                                  "recogniser was compiled; compile it again (or give it the "
                                  "knowledge base)", where="CompiledRecogniser")
        return taxonomy is not self._compiled_for or taxonomy.revision_ != self._revision

    @property
    def stamp(self) -> tuple[int, int, bool]:
        """Which taxonomy, at which revision, answers now: it moves whenever answers may."""
        taxonomy = self.taxonomy
        return id(taxonomy), taxonomy.revision_, taxonomy.retired_

    def _compile(self) -> None:
        # The tables and caches answer for one revision of the taxonomy (it grows in place as
        # the knowledge base does); recognise_ids compiles again when it has moved.
        taxonomy = self.taxonomy
        self._compiled_for = taxonomy
        self._revision = taxonomy.revision_
        k = len(taxonomy.classes_)
        tested: dict[tuple[str, str], set[str]] = {}
        for rule in self.rules:
            for attribute, values in rule.conditions.items():
                if attribute != "motion":
                    tested.setdefault((rule.step, attribute), set()).update(
                        v for v in values if v != NONE)
        self._tested = {key: _TestedClasses(taxonomy, classes)
                        for key, classes in tested.items()}
        self._tables = []
        for rule in self.rules:
            motion = np.ones(3, dtype=bool)
            objects = {}
            for attribute, values in rule.conditions.items():
                if attribute == "motion":
                    motion = np.isin(np.arange(3), [MOTION_CODES[v] for v in values])
                    continue
                # Indexed by id + 2: 0 is "none" (NONE_ID), 1 a class the taxonomy does not
                # know (-1), then the taxonomy's classes.
                table = np.zeros(k + 2, dtype=bool)
                table[0] = NONE in values
                table[2:] = self._tested[(rule.step, attribute)].passing(values)
                objects[attribute] = table
            self._tables.append((motion, objects))
        self._k = k
        self._ids = {**taxonomy.index_, NONE: NONE_ID}  # names as encode() gives them
        self._tabulate_first_rules(k)
        self._fallbacks: dict[tuple, tuple[int, dict[str, str]] | None] = {}
        # A step can fall back only if one of its rules tests a class strictly below the
        # level. Rules learned from generalised objects test the level itself or classes
        # outside it (the basic step always), so the common case costs nothing.
        level = self.model.level
        self._may_fall_back = {
            step: any(v != NONE and v in taxonomy.index_ and taxonomy.subsumes(v, level)
                      and not taxonomy.subsumes(level, v)
                      for rule in self.rules if rule.step == step
                      for attribute, values in rule.conditions.items() if attribute != "motion"
                      for v in values)
            for step in ("basic", "granular")}

    def _tabulate_first_rules(self, k: int) -> None:
        # Classes that pass the same tests are alike to every rule: each attribute's classes
        # fall into a few signatures (which rules they pass), and each step's first matching
        # rule is tabled over (motion, acted-on signature, in-hand signature). A state then
        # costs two signature lookups and one table lookup per step, however many rules.
        n_rules = len(self.rules)
        self._signature_of: dict[str, np.ndarray] = {}
        passes = {}
        for attribute in ("acted_on", "in_hand"):
            matrix = np.ones((k + 2, n_rules), dtype=bool)  # untested: every object passes
            for r, (_, objects) in enumerate(self._tables):
                if attribute in objects:
                    matrix[:, r] = objects[attribute]
            signatures, of_class = np.unique(matrix, axis=0, return_inverse=True)
            self._signature_of[attribute] = of_class.reshape(-1).astype(np.int64)
            passes[attribute] = signatures
        motion_ok = np.array([m for m, _ in self._tables], dtype=bool).reshape(n_rules, 3).T
        acted, held = passes["acted_on"], passes["in_hand"]
        self._n_held = len(held)
        fits = acted[None, :, None, :] & held[None, None, :, :]  # (1, acted, held, rule)
        self._first_rule = {}
        for step in ("basic", "granular"):
            of_step = np.array([rule.step == step for rule in self.rules], dtype=bool)
            ok = fits & of_step
            if step == "basic":  # the granular step does not test the motion
                ok = ok & motion_ok[:, None, None, :]
            first = (np.where(ok.any(axis=-1), ok.argmax(axis=-1), -1) if n_rules
                     else np.full(ok.shape[:-1], -1))  # no rules: nothing fits
            if step == "basic":  # the untracked motion's row: no rule fits it
                first = np.concatenate([first, np.full((1, *first.shape[1:]), -1)])
            self._first_rule[step] = first.reshape(-1).astype(np.int64)

    def encode(self, motion: Sequence[str], acted_on: Sequence[str], in_hand: Sequence[str]
               ) -> "EncodedStates":
        """States as arrays: motion codes and taxonomy ids (NONE_ID for "none", -1 unknown),
        stamped with the taxonomy they were encoded against (``recognise_ids(*encoded)``)."""
        if self._stale():
            self._compile()  # the knowledge base's classes changed since
        # map() with a default calls dict.get in C: a third of the time of a generator.
        motion = motion if isinstance(motion, (list, tuple, np.ndarray)) else list(motion)
        codes = np.fromiter(map(_ENCODED_MOTIONS.get, motion, repeat(-1)), dtype=np.int64,
                            count=len(motion))
        if (codes < 0).any():
            bad = motion[int(np.flatnonzero(codes < 0)[0])]
            raise ValidationError(f"unknown motion {bad!r}", where="states")
        get = self._ids.get

        def ids(values):
            values = values if isinstance(values, (list, tuple, np.ndarray)) else list(values)
            return np.fromiter(map(get, values, repeat(-1)), dtype=np.int64, count=len(values))
        return EncodedStates(codes, ids(acted_on), ids(in_hand), self.stamp)

    def recognise_ids(self, motion: np.ndarray, acted_on: np.ndarray, in_hand: np.ndarray,
                      stamp: tuple | None = None) -> Recognised:
        """The compiled path proper: arrays in (see :meth:`encode`), activity per state out.

        ``stamp`` (encode's): the ids must have been encoded against the taxonomy as it is
        now; a class the taxonomy learned since would be unknown in them.
        """
        if self._stale() or (stamp is not None and stamp != self.stamp):
            raise ValidationError("the taxonomy changed after these states were encoded; "
                                  "encode them again", where="CompiledRecogniser")
        n = len(motion)
        objects = (self._signature_of["acted_on"][np.asarray(acted_on) + 2]
                   * self._n_held + self._signature_of["in_hand"][np.asarray(in_hand) + 2])
        granular = self._first_rule["granular"][objects]
        basic_table = self._first_rule["basic"]
        basic = basic_table[np.asarray(motion) * (len(basic_table) // 4) + objects]
        generalised = np.zeros(n, dtype=bool)
        self._fall_back("basic", basic, generalised, basic < 0, motion, acted_on, in_hand)
        conclusions = [r.activity for r in self.rules] + [UNKNOWN]  # index -1: UNKNOWN
        # Which states the basic step calls granular, by rule number: comparing the activity
        # names themselves, a Python string comparison per state, took most of the time.
        to_refine = np.array([c == GRANULAR for c in conclusions])[basic]
        self._fall_back("granular", granular, generalised, to_refine & (granular < 0),
                        motion, acted_on, in_hand)
        refine = to_refine & (granular >= 0)
        activity = np.array(conclusions, dtype=object)[np.where(refine, granular, basic)]
        granular[~refine] = -1
        return Recognised(activity, basic, granular, generalised)

    # --- the knowledge-base fallback ------------------------------------------------------------
    def _fall_back(self, step, chosen, generalised, open_, motion, acted_on, in_hand) -> None:
        """Fill ``chosen`` where ``open_`` (no rule of ``step`` matched) from the fallback."""
        if not self._may_fall_back[step]:
            return
        rows = np.flatnonzero(open_)
        if step == "basic":  # an untracked frame is nothing to generalise
            rows = rows[np.asarray(motion)[rows] != UNTRACKED_CODE]
        if not len(rows):
            return
        # One integer per state (ids shifted by 2: NONE_ID and unknown become 0 and 1), so
        # the distinct states are a 1-d unique, each looked up once.
        width = self._k + 2
        m = np.asarray(motion)[rows] if step == "basic" else np.zeros(len(rows), np.int64)
        keys = (m * width + (np.asarray(acted_on)[rows] + 2)) * width + (
            np.asarray(in_hand)[rows] + 2)
        unique, inverse = np.unique(keys, return_inverse=True)
        found = np.full(len(unique), -1)
        for j, key in enumerate(unique.tolist()):
            rest, h = divmod(key, width)
            code, a = divmod(rest, width)
            fallback = self.fallback(step, code, self._name(a - 2), self._name(h - 2))
            if fallback is not None:
                found[j] = fallback[0]
        picked = found[inverse.reshape(-1)]
        chosen[rows] = np.where(picked >= 0, picked, chosen[rows])
        generalised[rows] |= picked >= 0

    def _name(self, class_id: int) -> str:
        """A state's object as the fallback takes it: an IRI, NONE, or "" (not in taxonomy)."""
        if class_id == NONE_ID:
            return NONE
        return "" if class_id < 0 else self.taxonomy.classes_[class_id]

    def fallback(self, step: str, motion: int, acted_on: str, in_hand: str
                 ) -> tuple[int, dict[str, str]] | None:
        """The rule of ``step`` that fits the state once its objects are generalised, with the
        class each generalised object became; None when none fits (see the module's text).

        ``motion`` is a motion code (ignored by the granular step); objects are class IRIs or
        "none".
        """
        key = (step, motion, acted_on, in_hand)
        if key not in self._fallbacks:
            self._fallbacks[key] = self._least_generalised(step, motion, acted_on, in_hand)
        return self._fallbacks[key]

    def _least_generalised(self, step, motion, acted_on, in_hand):
        objects = {"acted_on": acted_on, "in_hand": in_hand}
        best = None
        for index, (rule, (motion_ok, _)) in enumerate(zip(self.rules, self._tables)):
            if rule.step != step or (step == "basic" and not motion_ok[motion]):
                continue
            cost, became = 0, {}
            for attribute, values in rule.conditions.items():
                if attribute == "motion":
                    continue
                passed = self._generalise(step, attribute, objects[attribute], values)
                if passed is None:
                    break
                cost += passed[0]
                if passed[1] is not None:
                    became[attribute] = passed[1]
            else:
                if best is None or cost < best[0]:
                    best = (cost, index, became)
        return None if best is None else (best[1], best[2])

    def passed_class(self, step: str, attribute: str, value: str, values: Sequence[str]
                     ) -> str | None:
        """The first of a rule's ``values`` that an object of class ``value`` passes as it is
        (see the module's text), or None."""
        tested = self._tested.get((step, attribute))
        index = self.taxonomy.index_.get(value)
        return None if tested is None or index is None else tested.passed(index, values)

    def _generalise(self, step: str, attribute: str, value: str, values: tuple[str, ...]
                    ) -> tuple[int, str | None] | None:
        """(cost, class the value became, None if it passed as it is), or None: cannot pass."""
        if value == NONE:
            return (0, None) if NONE in values else None
        tax = self.taxonomy
        if value not in tax.index_:
            return None
        classes = [v for v in values if v != NONE]
        if self.passed_class(step, attribute, value, values) is not None:
            return 0, None
        level = self.model.level
        if not tax.subsumes(value, level):  # every class it could become is above the level
            return None
        best = None
        for above in tax.ancestors(value, strict=False):
            if (not tax.subsumes(above, level) or tax.subsumes(level, above)
                    or not any(tax.subsumes(c, above) for c in classes)):
                continue
            cover = tax.cover(above)
            if best is None or (cover, above) < best:
                best = (cover, above)
        return best

    def recognise(self, motion: Sequence[str], acted_on: Sequence[str], in_hand: Sequence[str]
                  ) -> Recognised:
        """The activity of every state given by names (object class IRIs or "none")."""
        return self.recognise_ids(*self.encode(motion, acted_on, in_hand))


# Rules from elsewhere answer within this per state (exported rules take about 2 µs, and
# 30-50 µs where the fallback searches the taxonomy), and within UNTRUSTED_FLOOR_S for a batch
# of any size: past it they are taken to be looping.
UNTRUSTED_S_PER_STATE = 5e-4
UNTRUSTED_FLOOR_S = 10.0


def recognise_prolog(engine: PrologEngine, module: str, motion: Sequence[str],
                     acted_on: Sequence[str], in_hand: Sequence[str], *,
                     untrusted: bool = False) -> np.ndarray:
    """The same answers through Prolog: ``activity_batch/2`` over all states in one call.

    Each distinct state is asked once (a demonstration repeats a few hundred states thousands
    of times, and the knowledge-base fallback's search costs tens of µs in Prolog).
    ``untrusted``: the module came from ``PrologEngine.load_untrusted``; the call is bounded
    in time and the Prolog flags it may set are put back.
    """
    states = list(map(" ".join, zip(motion, acted_on, in_hand)))
    if not states:
        return np.array([], dtype=object)  # nothing to ask ("" is one malformed state to it)
    # Distinct states by hashing, in order of first sight: sorting them (np.unique) took
    # half the time of the whole call on 200,000 states.
    number: dict[str, int] = {}
    inverse = np.fromiter((number.setdefault(state, len(number)) for state in states),
                          dtype=np.intp, count=len(states))
    lines = list(number)
    # activity_batch/2 splits its input at spaces and line breaks, which no class IRI holds:
    # such a value names no class, and "" stands for it (both paths answer it as an object
    # the taxonomy does not know; as a motion it fits no rule).
    malformed = {j for j, line in enumerate(lines) if line.count(" ") != 2 or "\n" in line}
    if malformed:
        first: dict[int, int] = {}  # each malformed line's first state, found in one pass
        for i in np.flatnonzero(np.isin(inverse, list(malformed))).tolist():
            first.setdefault(int(inverse[i]), i)
        for j, i in first.items():
            lines[j] = " ".join("" if " " in v or "\n" in v else v
                                for v in map(str, (motion[i], acted_on[i], in_hand[i])))
    limit = (max(UNTRUSTED_FLOOR_S, UNTRUSTED_S_PER_STATE * len(lines)) if untrusted
             else None)
    text = engine.call_text(module, "activity_batch", "\n".join(lines),
                            untrusted_time_limit=limit)
    answers = np.array(text.split("\n") if text else [], dtype=object)
    if len(answers) != len(lines):
        raise PrologError(f"gave {len(answers)} answers for {len(lines)} states",
                          where=f"{module}:activity_batch/2")
    return answers[inverse]
