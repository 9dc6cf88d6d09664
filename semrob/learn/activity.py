"""The activity recogniser of method §1: two C4.5 steps over per-hand symbolic states.

Step one learns the basic activity (Reach, Take, Release, PutSomethingSomewhere, Idle, or
GranularActivity) from (motion, acted-on, in-hand) with the objects generalised to one
ontology level (default ``semrob:Something``); step two learns which granular activity (Cut,
Pour, Flip...) from the objects themselves. The learner knows nothing of the store: the caller
passes the generalisation and the granular test as functions (the knowledge base's taxonomy).

A fitted recogniser is a list of :class:`Rule` — one per tree path, sibling leaves with the same
conclusion merged — which the exporters write as Prolog and RDF and the inference part runs.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import NoReturn

import numpy as np

from semrob import vocab
from semrob.errors import ValidationError
from semrob.staging import write_whole
from semrob.learn._estimator import Parameters
from semrob.learn._estimator import check_fitted as _check_fitted
from semrob.learn._estimator import is_learned as _is_learned
from semrob.learn.c45 import C45, Node

MOTIONS = ("not_move", "move", "tool_use")
NONE = "none"
GRANULAR = "GranularActivity"
ATTRIBUTES = ("motion", "acted_on", "in_hand")
MODEL_FORMAT = "semrob-activity-model"
MODEL_VERSION = 1


@dataclass(frozen=True)
class Rule:
    """If every attribute's value is one of ``conditions[attribute]``, conclude ``activity``.

    Object values are class IRIs (an object matches when its class is subsumed by one) or
    ``"none"``; ``step`` is "basic" or "granular"; ``support`` and ``errors`` are the leaf's
    training weight and misclassified weight.
    """

    step: str
    conditions: dict[str, tuple[str, ...]]
    activity: str
    support: float
    errors: float


@dataclass(frozen=True)
class LabelledSegment:
    """A stretch of a demonstration a person named (active learning), and the training rows
    it added, one per frame: ``(time, motion, acted-on class, in-hand class)``."""

    source: str
    hand: str
    start: float
    end: float
    activity: str
    rows: tuple[tuple[float, str, str, str], ...]

    def split(self, source: str, hand: str, start: float, end: float
              ) -> tuple[tuple, tuple]:
        """Its rows inside the span [start, end) of that demonstration's hand, and the rest."""
        if self.source != source or self.hand != hand:
            return (), self.rows
        inside = tuple(r for r in self.rows if start <= r[0] < end)
        return inside, tuple(r for r in self.rows if not start <= r[0] < end)


@dataclass(eq=False)  # two models are the same model only when they are one object
class ActivityRecogniser(Parameters):
    """Two-step C4.5 activity recogniser (scikit-learn style: ``fit`` returns self).

    The fields are the settings. What it learns exists only once :meth:`fit` or :meth:`load`
    has run (as in scikit-learn, a learned attribute ends in ``_``; :func:`check_fitted`):

    - ``rules_``: the rules, basic step first;
    - ``source_``: what it was learned from;
    - ``training_``: the distinct training rows (motion, acted-on class, in-hand class, label)
      and their counts, kept so that labelling something new retrains on everything seen;
    - ``labels_``: the segments people labelled, so that naming a stretch again replaces what
      it said;
    - ``trees_``: step → (C4.5 tree, attribute values), after fitting (a loaded model has its
      rules, not its trees).
    """

    level: str = "http://semrob.org/ontology/semrob.owl#Something"
    confidence: float = 0.25
    min_leaf: int = 2

    def fit(self, motion: Sequence[str], acted_on: Sequence[str], in_hand: Sequence[str],
            labels: Sequence[str], *, generalise: Callable[[str], str],
            is_granular: Callable[[str], bool], source: str = "") -> "ActivityRecogniser":
        """Learn both steps from states (object class IRIs or "none") and activity labels."""
        motion, acted_on, in_hand, labels = (np.asarray(a, dtype=object) for a in
                                             (motion, acted_on, in_hand, labels))
        if not (len(motion) == len(acted_on) == len(in_hand) == len(labels)) or not len(labels):
            raise ValidationError("states and labels must be non-empty and of one length",
                                  where="ActivityRecogniser.fit")
        bad = sorted({m for m in motion if m not in MOTIONS})
        if bad:
            raise ValidationError(f"unknown motion {bad[0]!r}; known: {', '.join(MOTIONS)}",
                                  where="motion")
        cache: dict[str, str] = {}

        def gen(value: str) -> str:
            if value == NONE:
                return NONE
            if value not in cache:
                cache[value] = generalise(value)
            return cache[value]

        keys, counts = np.unique(np.array([f"{m}\x00{a}\x00{h}\x00{y}" for m, a, h, y in
                                           zip(motion, acted_on, in_hand, labels)]),
                                 return_counts=True)
        saved = self._learned_state()
        try:  # a failed fit leaves what the model had learned before, or nothing
            self.training_ = [(*k.split("\x00"), int(c)) for k, c in zip(keys, counts)]
            granular = np.array([is_granular(str(label)) for label in labels])
            self.trees_: dict[str, tuple] = {}  # refit anew
            basic_labels = np.where(granular, GRANULAR, labels)
            basic = {"motion": motion,
                     "acted_on": np.array([gen(v) for v in acted_on], dtype=object),
                     "in_hand": np.array([gen(v) for v in in_hand], dtype=object)}
            rules = self._learn("basic", basic, basic_labels)
            if granular.any():
                context = {"acted_on": acted_on[granular], "in_hand": in_hand[granular]}
                rules += self._learn("granular", context, labels[granular])
            self.rules_ = rules
            self.source_ = source
            self.labels_ = []  # a model learned afresh holds no one's labels
            self.to_json()  # a model its own file could not hold is refused now, not at save
        except BaseException:
            self._restore(saved)
            raise
        return self

    def add_activity(self, motion: Sequence[str], acted_on: Sequence[str],
                     in_hand: Sequence[str], activity: str, *, generalise: Callable[[str], str],
                     is_granular: Callable[[str], bool],
                     segment: tuple[str, str, float, float] | None = None,
                     times: Sequence[float] | None = None) -> "ActivityRecogniser":
        """Active learning: states a person labelled ``activity`` join the training rows, and
        the tree of the step the activity belongs to is learned again from all of them.

        A kind of GranularActivity (``is_granular``, as in :meth:`fit`) relearns the granular
        tree, which tells it from the old ones by object context: the states given should be
        those the basic rules call GranularActivity. Any other activity relearns the basic
        tree. The other step's rules stay as they are, so the old activities keep their
        answers wherever the new branch does not reach (method §1: a branch is added,
        without losing accuracy on the old activities). The model is unchanged on error.

        ``segment`` (source, hand, start, end) says where the states came from, ``times``
        when: earlier labels of frames in that span are forgotten first (:meth:`forget`), so
        a stretch labelled again, or relabelled to correct a mistake, counts once, with its
        latest name. The same segment labelled again with the same name and states changes
        nothing.
        """
        check_fitted(self)
        motion, acted_on, in_hand = (np.asarray(a, dtype=object) for a in
                                     (motion, acted_on, in_hand))
        if not len(motion):
            raise ValidationError("no labelled states", where="add_activity")
        if not len(motion) == len(acted_on) == len(in_hand):
            raise ValidationError(f"{len(motion)} motions, {len(acted_on)} acted-on and "
                                  f"{len(in_hand)} in-hand objects: one each per state",
                                  where="add_activity")
        if activity == GRANULAR:
            raise ValidationError(f"{GRANULAR} is what the basic rules conclude, not an activity "
                                  "to learn; name the granular activity", where="add_activity")
        bad = sorted({m for m in motion if m not in MOTIONS})
        if bad:
            raise ValidationError(f"unknown motion {bad[0]!r}", where="motion")
        if segment is not None and (times is None or len(times) != len(motion)):
            raise ValidationError("a labelled segment needs the time of every state",
                                  where="add_activity")
        if segment is not None and not all(segment[2] <= t < segment[3] for t in times):
            raise ValidationError(f"the states' times must lie in the segment [{segment[2]:g}, "
                                  f"{segment[3]:g}) s", where="add_activity")
        if segment is not None:
            source, hand, start, end = segment
            labelled = LabelledSegment(
                source, hand, float(start), float(end), activity,
                tuple((float(t), str(m), str(a), str(h))
                      for t, m, a, h in zip(times, motion, acted_on, in_hand)))
            if labelled in self.labels_:
                return self
        saved = self._learned_state()
        try:
            # What earlier labels said of these frames is taken back, and the steps they and
            # this one train are learned once, with this label already held (so its rows,
            # if granular, train the granular tree only).
            counts, steps, kept = (self._taken_back(*segment, is_granular) if segment
                                   else (self._counts(), set(), self.labels_))
            for m, a, h in zip(motion, acted_on, in_hand):
                key = (str(m), str(a), str(h), activity)
                counts[key] = counts.get(key, 0) + 1
            step = "granular" if is_granular(activity) else "basic"
            self.labels_ = kept + [labelled] if segment is not None else kept
            learned = self._relearn(steps | {step}, counts, generalise, is_granular)
            if not any(r.activity == activity for r in learned if r.step == step):
                raise ValidationError(f"the relearned {step} tree has no rule for {activity}: "
                                      "too few labelled states, or states the tree gives to "
                                      "another activity", where="add_activity")
            self.to_json()  # as in fit: nothing its own file could not hold
        except BaseException:
            self._restore(saved)
            raise
        return self

    def forget(self, source: str, hand: str, start: float, end: float, *,
               generalise: Callable[[str], str], is_granular: Callable[[str], bool]
               ) -> "ActivityRecogniser":
        """Take back what earlier labels said of one hand's frames in [start, end) of a
        demonstration: their rows leave the training rows, and the steps they trained are
        learned again (a label's frames outside the span keep their label).

        The step each lost label trained is learned again: the basic step for a basic
        activity, the granular step for a granular one. A granular label's rows train the
        granular tree only (see :meth:`_relearn`), so taking back or correcting one never
        moves the basic rules, and what the model answers depends on its training rows and
        the labels it holds, not on the order they came in.
        """
        check_fitted(self)
        counts, steps, kept = self._taken_back(source, hand, start, end, is_granular)
        saved = self._learned_state()
        self.labels_ = kept
        if steps:
            try:
                self._relearn(steps, counts, generalise, is_granular)
            except BaseException:
                self._restore(saved)
                raise
        return self

    def _taken_back(self, source: str, hand: str, start: float, end: float,
                    is_granular: Callable[[str], bool]
                    ) -> tuple[dict[tuple[str, str, str, str], int], set[str],
                               list[LabelledSegment]]:
        """The training counts without the labelled rows of those frames, the steps those
        rows trained, and the labels that keep their other frames (nothing is changed)."""
        counts = self._counts()
        steps, kept = set(), []
        for label in self.labels_:
            inside, rest = label.split(source, hand, start, end)
            for _, m, a, h in inside:
                key = (m, a, h, label.activity)
                counts[key] = counts.get(key, 0) - 1
                if counts[key] <= 0:
                    del counts[key]
            if inside:
                steps.add("granular" if is_granular(label.activity) else "basic")
            if rest:
                kept.append(label if not inside else replace(label, rows=rest))
        return counts, steps, kept

    def _counts(self) -> dict[tuple[str, str, str, str], int]:
        return {tuple(r[:4]): r[4] for r in self.training_}

    def _learned_state(self) -> dict[str, object]:
        """Shallow copies of every learned attribute (none before fitting)."""
        return {name: copy.copy(value) for name, value in vars(self).items()
                if _is_learned(name)}

    def _restore(self, saved: dict[str, object]) -> None:
        for name in [n for n in vars(self) if _is_learned(n)]:
            delattr(self, name)
        for name, value in saved.items():
            setattr(self, name, value)

    def _relearn(self, steps: set[str], counts: dict[tuple[str, str, str, str], int],
                 generalise: Callable[[str], str], is_granular: Callable[[str], bool]
                 ) -> list[Rule]:
        """Make ``counts`` the training rows and learn the given steps' trees again from them
        (the other step's rules stay); the rules the steps learned.

        The basic tree learns from every row but those of granular labels (the labels the
        model holds): a person names a granular activity on states the basic rules already
        call GranularActivity, so those rows teach the granular step alone, and adding or
        taking one back never needs the basic step learned again.
        """
        if self.rules_ and not self.training_:
            raise ValidationError("the model has rules but no training rows to learn them again "
                                  "from (a hand-written model?); label a model semrob learned",
                                  where="model")
        training = sorted((k, v) for k, v in counts.items() if v > 0)
        if not training:
            raise ValidationError("no training rows would be left to learn from (every one "
                                  "came from the labels taken back)", where="model")
        rows = np.array([k for k, _ in training], dtype=object).reshape(-1, 4)
        weight = np.array([v for _, v in training], dtype=np.int64)
        basic_weight = weight.copy()
        position = {k: i for i, (k, _) in enumerate(training)}
        for label in self.labels_:
            if is_granular(label.activity):
                for row in label.rows:  # (time, motion, acted-on, in-hand)
                    i = position.get((*row[1:], label.activity))
                    if i is not None:
                        basic_weight[i] -= 1
        # Repeated by count: the tree sees every state as often as it was seen.
        m, a, h, y = (np.repeat(rows[:, i], weight) for i in range(4))
        # Which rows are granular goes by the taxonomy, as in fit: a granular activity the
        # tree pruned away is still granular, never a basic class.
        granular_labels = sorted(label for label in set(y.tolist()) if is_granular(label))
        self.trees_ = dict(getattr(self, "trees_", {}))  # a loaded model has rules, not trees
        rules = {step: [r for r in self.rules_ if r.step == step] for step in ("basic", "granular")}
        learned: list[Rule] = []
        if "basic" in steps:
            bm, ba, bh, by = (np.repeat(rows[:, i], np.maximum(basic_weight, 0))
                              for i in range(4))
            labels = np.where(np.isin(by, granular_labels), GRANULAR, by)
            columns = {"motion": bm,
                       "acted_on": np.array([NONE if v == NONE else generalise(v) for v in ba],
                                            dtype=object),
                       "in_hand": np.array([NONE if v == NONE else generalise(v) for v in bh],
                                           dtype=object)}
            rules["basic"] = self._learn("basic", columns, labels)
            learned += rules["basic"]
        if "granular" in steps:
            keep = np.isin(y, granular_labels)
            rules["granular"] = (self._learn("granular", {"acted_on": a[keep],
                                                          "in_hand": h[keep]}, y[keep])
                                 if keep.any() else [])
            if not keep.any():
                self.trees_.pop("granular", None)
            learned += rules["granular"]
        self.rules_ = rules["basic"] + rules["granular"]
        self.training_ = [(*k, v) for k, v in training]
        return learned

    def _learn(self, step: str, columns: dict[str, np.ndarray], labels: np.ndarray
               ) -> list[Rule]:
        names = list(columns)
        values = [tuple(sorted({str(v) for v in columns[n]})) for n in names]
        classes = tuple(sorted({str(v) for v in labels}))
        X = np.column_stack([np.searchsorted(vals, columns[n].astype(str)).astype(float)
                             for n, vals in zip(names, values)])
        y = np.searchsorted(classes, labels.astype(str)).astype(float)
        tree = C45(confidence=self.confidence, min_leaf=self.min_leaf).fit(
            X, y, kinds=["nominal"] * len(names), n_values=[len(v) for v in values],
            classes=classes, names=names)
        self.trees_[step] = (tree, values)
        rules: list[Rule] = []
        _paths(tree.root_, {}, names, values, classes, step, rules)
        if step == "granular":
            rules = [_within_training_context(rule, columns) for rule in rules]
        return rules

    # --- the versioned model file (no pickle) -------------------------------------------------
    def to_json(self) -> str:
        """The model file's text: format, version, settings, rules, training rows."""
        check_fitted(self)
        doc = {"format": MODEL_FORMAT, "version": MODEL_VERSION, "level": self.level,
               "confidence": self.confidence, "min_leaf": self.min_leaf, "source": self.source_,
               "rules": [asdict(r) for r in self.rules_],
               "training": [list(row) for row in self.training_],
               "labels": [{**asdict(label), "rows": [list(r) for r in label.rows]}
                          for label in self.labels_]}
        try:
            # Python would write Infinity or NaN, which no JSON reader but Python's accepts.
            text = json.dumps(doc, indent=1, allow_nan=False) + "\n"
        except ValueError:
            raise ValidationError("the model holds a number that is not finite (inf or nan), "
                                  "which a model file cannot", where="model") from None
        try:  # never a file that load would refuse
            _ModelFile("model").read(json.loads(text), type(self))
        except ValidationError as exc:
            raise ValidationError(f"the model holds what its file cannot: {exc.message}",
                                  where="model") from None
        return text

    def save(self, path: Path | str) -> Path:
        """Write the model file all or nothing (staged beside it, then renamed into place)."""
        path = Path(path)
        try:
            text = self.to_json()
        except ValidationError as exc:  # the same error, named by the file
            raise type(exc)(exc.message, where=str(path)) from None
        write_whole(path, text.encode("utf-8"))
        return path

    @classmethod
    def load(cls, path: Path | str) -> "ActivityRecogniser":
        """Read a model file written by :meth:`save`; anything no model could hold is refused,
        naming the field (other formats and versions too)."""
        path = Path(path)
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ValidationError("no such model file", where=str(path)) from None
        except IsADirectoryError:
            raise ValidationError("is a folder, not a model file", where=str(path)) from None
        except RecursionError:
            raise ValidationError("not a model file (nested too deeply)", where=str(path)) from None
        except (OSError, UnicodeDecodeError, ValueError) as exc:  # ValueError: JSON's, and ints
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
            raise ValidationError(f"not a model file ({reason})", where=str(path)) from None
        if not isinstance(doc, dict) or doc.get("format") != MODEL_FORMAT:
            raise ValidationError(f"not a {MODEL_FORMAT} file", where=str(path))
        version = doc.get("version")
        if type(version) is not int or version != MODEL_VERSION:
            raise ValidationError(f"model format version {version!r}; this semrob reads "
                                  f"version {MODEL_VERSION}", where=str(path))
        return _ModelFile(str(path)).read(doc, cls)


def check_fitted(model: ActivityRecogniser) -> None:
    """Raise :class:`NotFittedError` unless ``model`` has been fitted or loaded (scikit-learn's
    test: a learned attribute, one whose name ends in ``_``, exists)."""
    _check_fitted(model, how="fit it, or load a model file")


# --- reading a model file -------------------------------------------------------------------
FILE_FIELDS = ("format", "version", "level", "confidence", "min_leaf", "source", "rules",
               "training", "labels")
# Version-1 files written before semrob kept training rows, or labels, have none: they read
# as empty (recognising works; labelling a model whose rules no rows back is refused).
OPTIONAL_FIELDS = {"training", "labels"}
RULE_FIELDS = ("step", "conditions", "activity", "support", "errors")
LABEL_FIELDS = ("source", "hand", "start", "end", "activity", "rows")
STEP_ATTRIBUTES = {"basic": ATTRIBUTES, "granular": ("acted_on", "in_hand")}
# Relearning (a label) repeats each training row by its count, so the counts bound memory.
MAX_TRAINING_FRAMES = 10 ** 8


class _ModelFile:
    """Reads a model file's document, refusing what no model could hold with one line that
    names the field (``field rules[3].support: ...``). A model may hold no rules and no
    training rows (written by hand, it answers ``unknown``), but nothing malformed.

    Unchecked, a bad value surfaces later and elsewhere: a label relearns from it and fails
    (or rewrites the file without what it could not read), blamed on the demonstration.
    """

    def __init__(self, where: str) -> None:
        self.where = where

    def read(self, doc: dict, cls: type[ActivityRecogniser]) -> ActivityRecogniser:
        """The model the document describes."""
        self._fields(doc, "", FILE_FIELDS, optional=OPTIONAL_FIELDS)
        model = cls(level=self._class(doc["level"], "level", none=False),
                    confidence=self._number(doc["confidence"], "confidence"),
                    min_leaf=self._count(doc["min_leaf"], "min_leaf", most=2 ** 31 - 1))
        if not 0 < model.confidence <= 0.5:
            self._fail("confidence", f"must lie in (0, 0.5], not {model.confidence!r}")
        model.source_ = self._text(doc["source"], "source")
        model.rules_ = [self._rule(r, f"rules[{n}]")
                        for n, r in enumerate(self._list(doc["rules"], "rules"))]
        model.training_ = [self._training_row(r, f"training[{n}]") for n, r in
                           enumerate(self._list(doc.get("training", []), "training"))]
        total = sum(row[4] for row in model.training_)
        if total > MAX_TRAINING_FRAMES:
            self._fail("training", f"its counts add up to {total} frames, more than the "
                       f"{MAX_TRAINING_FRAMES} semrob relearns from")
        model.labels_ = [self._label(d, f"labels[{n}]")
                         for n, d in enumerate(self._list(doc.get("labels", []), "labels"))]
        self._labels_are_counted(model)
        return model

    def _rule(self, doc: object, at: str) -> Rule:
        self._fields(doc, at, RULE_FIELDS)
        step = doc["step"]
        if not isinstance(step, str) or step not in STEP_ATTRIBUTES:
            self._fail(f"{at}.step", f"must be basic or granular, not {_short(step)}")
        conditions = doc["conditions"]
        if not isinstance(conditions, dict):
            self._fail(f"{at}.conditions", "must be an object of attribute: [values]")
        tested = {}
        for attribute, values in conditions.items():
            where = f"{at}.conditions.{attribute}"
            if attribute not in STEP_ATTRIBUTES[step]:
                self._fail(where, f"a {step} rule tests {', '.join(STEP_ATTRIBUTES[step])} only")
            values = self._list(values, where, filled=True)
            if len(set(map(str, values))) != len(values):
                self._fail(where, "names a value twice")
            tested[attribute] = tuple(
                self._motion(v, f"{where}[{i}]") if attribute == "motion"
                else self._class(v, f"{where}[{i}]") for i, v in enumerate(values))
        support = self._number(doc["support"], f"{at}.support")
        errors = self._number(doc["errors"], f"{at}.errors")
        if support < 0 or not 0 <= errors <= support + 1e-6:
            self._fail(at, f"support and errors must be weights with errors at most the "
                       f"support, not {support!r} and {errors!r}")
        return Rule(step, tested, self._activity(doc["activity"], f"{at}.activity"),
                    support, errors)

    def _training_row(self, row: object, at: str) -> tuple[str, str, str, str, int]:
        row = self._list(row, at)
        if len(row) != 5:
            self._fail(at, "must be [motion, acted_on, in_hand, activity, count]")
        return (self._motion(row[0], f"{at}[0]"), self._class(row[1], f"{at}[1]"),
                self._class(row[2], f"{at}[2]"), self._activity(row[3], f"{at}[3]"),
                self._count(row[4], f"{at}[4]"))

    def _label(self, doc: object, at: str) -> LabelledSegment:
        self._fields(doc, at, LABEL_FIELDS)
        start, end = self._number(doc["start"], f"{at}.start"), self._number(doc["end"], f"{at}.end")
        if not start < end:
            self._fail(at, f"must end after it starts, not at {end!r} after {start!r}")
        rows = []
        for n, row in enumerate(self._list(doc["rows"], f"{at}.rows", filled=True)):
            where = f"{at}.rows[{n}]"
            row = self._list(row, where)
            if len(row) != 4:
                self._fail(where, "must be [time, motion, acted_on, in_hand]")
            time = self._number(row[0], f"{where}[0]")
            if not start <= time < end:
                self._fail(f"{where}[0]", f"{time!r} lies outside the label's [{start!r}, "
                           f"{end!r}) s")
            rows.append((time, self._motion(row[1], f"{where}[1]"),
                         self._class(row[2], f"{where}[2]"), self._class(row[3], f"{where}[3]")))
        hand = self._text(doc["hand"], f"{at}.hand")
        if not hand:
            self._fail(f"{at}.hand", "must name the hand")
        return LabelledSegment(self._text(doc["source"], f"{at}.source"), hand, start, end,
                               self._activity(doc["activity"], f"{at}.activity"), tuple(rows))

    def _labels_are_counted(self, model: ActivityRecogniser) -> None:
        # A label's frames are training rows too; forgetting it takes them away again.
        left = {tuple(row[:4]): row[4] for row in model.training_}
        for n, label in enumerate(model.labels_):
            for _, motion, acted_on, in_hand in label.rows:
                key = (motion, acted_on, in_hand, label.activity)
                if left.get(key, 0) < 1:
                    self._fail(f"labels[{n}]", "holds frames the training rows do not count "
                               "(a label's frames are training rows as well)")
                left[key] -= 1

    # --- one value each ---------------------------------------------------------------------
    def _fail(self, at: str, problem: str) -> NoReturn:
        raise ValidationError(f"field {at}: {problem}" if at else problem, where=self.where)

    def _fields(self, doc: object, at: str, names: tuple[str, ...],
                optional: set[str] = frozenset()) -> None:
        if not isinstance(doc, dict):
            self._fail(at, f"must be an object with the fields {', '.join(names)}")
        missing = next((n for n in names if n not in doc and n not in optional), None)
        if missing is not None:
            self._fail(at, f"lacks the field {missing!r}")
        unknown = next((n for n in doc if n not in names), None)
        if unknown is not None:
            self._fail(at, f"has a field this version does not define: {_short(unknown)}")

    def _list(self, value: object, at: str, *, filled: bool = False) -> list:
        if not isinstance(value, list):
            self._fail(at, f"must be a list, not {_short(value)}")
        if filled and not value:
            self._fail(at, "must not be empty")
        return value

    def _text(self, value: object, at: str) -> str:
        if not isinstance(value, str):
            self._fail(at, f"must be a string, not {_short(value)}")
        return value

    def _number(self, value: object, at: str) -> float:
        # An int past a double's range (a 400-digit one) is no more finite than inf.
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or (isinstance(value, int) and abs(value) >= 2 ** 1024)
                or not math.isfinite(value)):
            self._fail(at, f"must be a finite number, not {_short(value)}")
        return float(value)

    def _count(self, value: object, at: str, *, most: int = MAX_TRAINING_FRAMES) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= most:
            self._fail(at, f"must be a whole number from 1 to {most}, not {_short(value)}")
        return value

    def _motion(self, value: object, at: str) -> str:
        if value not in MOTIONS:
            self._fail(at, f"{_short(value)} is no motion; known: {', '.join(MOTIONS)}")
        return value

    def _class(self, value: object, at: str, *, none: bool = True) -> str:
        if none and value == NONE:
            return NONE
        if not isinstance(value, str) or not _class_iri(value):
            self._fail(at, f"{_short(value)} is not a class IRI"
                       + (f" nor {NONE!r}" if none else ""))
        return value

    def _activity(self, value: object, at: str) -> str:
        text = self._text(value, at)
        try:
            vocab.expand(text)
        except ValidationError as exc:
            self._fail(at, exc.message)
        if text != text.strip():
            self._fail(at, f"{text!r} has spaces around it")
        return text


def _short(value: object) -> str:
    """A JSON value as the file spells it, cut short for a one-line message."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** 40:
        return f"a number of {len(str(abs(value)))} digits"
    text = json.dumps(value) if not isinstance(value, float) or math.isfinite(value) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _class_iri(text: str) -> bool:
    """True for an absolute IRI as the model file stores classes (not a prefixed name)."""
    try:
        return vocab.is_full_iri(text) and vocab.expand(text) == text
    except ValidationError:
        return False


def _within_training_context(rule: Rule, columns: dict[str, np.ndarray]) -> Rule:
    """A granular rule tests every object it was learned from, and only those.

    The granular step tells activities apart by their object context; where the tree needs no
    split (a knife on bread was all it saw, so "true → Cut"), the rule would otherwise cut
    with a bottle too. With the context its training rows had (in_hand ∈ {Knife}), a tool
    never seen fits only through the knowledge-base fallback (a kind of what was seen), and
    anything else stays GranularActivity: a granular activity the model does not know yet,
    for a person to label. A value the rule tests but no training row of it has goes too: a
    leaf J48 grew for a value no row reached (a knife, where only bottles poured) is merged
    into its sibling's rule, and would make that rule pour with a knife.
    """
    reach = np.ones(len(next(iter(columns.values()))), dtype=bool)
    for attribute, accepted in rule.conditions.items():
        reach &= np.isin(columns[attribute].astype(str), list(accepted))
    if not reach.any():  # a leaf no training row reaches has no context to add
        return rule
    seen = {attribute: {str(v) for v in column[reach]} for attribute, column in columns.items()}
    context = {attribute: (tuple(v for v in rule.conditions[attribute] if v in seen[attribute])
                           if attribute in rule.conditions else tuple(sorted(seen[attribute])))
               for attribute in [*rule.conditions, *(a for a in columns if a not in rule.conditions)]}
    return Rule(rule.step, context, rule.activity, rule.support, rule.errors)


def _paths(node: Node, conditions: dict, names, values, classes, step: str,
           out: list[Rule]) -> None:
    """One rule per path; sibling leaves with the same conclusion become one rule.

    A leaf no training row reached (J48 prints it with weight 0) concludes what its parent's
    rows were most, as the tree classifies it, so it is a path like any other.
    """
    if node.is_leaf:
        d = node.dist
        out.append(Rule(step, {k: tuple(v) for k, v in conditions.items()},
                        classes[d.max_class()], round(d.total, 6), round(d.num_incorrect(), 6)))
        return
    att = node.split.att
    name = names[att]
    merged: dict[str, list[int]] = {}
    order: list[str] = []
    for i, child in enumerate(node.children):
        if child.is_leaf:
            label = classes[node.split.dist.max_class(i)]
            if label not in merged:
                order.append(label)
            merged.setdefault(label, []).append(i)
    done: set[int] = set()
    for i, child in enumerate(node.children):
        if i in done:
            continue
        if child.is_leaf:
            label = classes[node.split.dist.max_class(i)]
            group = merged[label]
            done.update(group)
            support = sum(node.split.dist.per_bag[j] for j in group)
            errors = sum(node.split.dist.num_incorrect(j) for j in group)
            out.append(Rule(step, {**{k: tuple(v) for k, v in conditions.items()},
                                   name: tuple(values[att][j] for j in group)},
                            label, round(float(support), 6), round(float(errors), 6)))
        elif not child.is_leaf:
            _paths(child, {**conditions, name: (values[att][i],)}, names, values, classes, step,
                   out)
