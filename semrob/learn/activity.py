"""The activity recogniser of METHODS.md §1: two C4.5 steps over per-hand symbolic states.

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

import numpy as np

from semrob import vocab
from semrob.errors import NotFittedError, ValidationError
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
class ActivityRecogniser:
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
        except BaseException:
            self._restore(saved)
            raise
        self.rules_ = rules
        self.source_ = source
        self.labels_ = []  # a model learned afresh holds no one's labels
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
        answers wherever the new branch does not reach (METHODS.md §1: a branch is added,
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
            if segment is not None:
                self.forget(*segment, generalise=generalise, is_granular=is_granular)
            counts = self._counts()
            for m, a, h in zip(motion, acted_on, in_hand):
                key = (str(m), str(a), str(h), activity)
                counts[key] = counts.get(key, 0) + 1
            step = "granular" if is_granular(activity) else "basic"
            learned = self._relearn({step}, counts, generalise, is_granular)
            if not any(r.activity == activity for r in learned if r.step == step):
                raise ValidationError(f"the relearned {step} tree has no rule for {activity}: "
                                      "too few labelled states, or states the tree gives to "
                                      "another activity", where="add_activity")
        except BaseException:
            self._restore(saved)
            raise
        if segment is not None:
            self.labels_ = self.labels_ + [labelled]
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
        saved = self._learned_state()
        self.labels_ = kept
        if steps:
            try:
                self._relearn(steps, counts, generalise, is_granular)
            except BaseException:
                self._restore(saved)
                raise
        return self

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
        training = sorted((k, v) for k, v in counts.items() if v > 0)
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
            return json.dumps(doc, indent=1, allow_nan=False) + "\n"
        except ValueError:
            raise ValidationError("the model holds a number that is not finite (inf or nan), "
                                  "which a model file cannot", where="model") from None

    def save(self, path: Path | str) -> Path:
        """Write the model file atomically (a ``.part`` renamed into place)."""
        path = Path(path)
        try:
            text = self.to_json()
        except ValidationError as exc:  # the same error, named by the file
            raise type(exc)(exc.message, where=str(path)) from None
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: Path | str) -> "ActivityRecogniser":
        """Read a model file written by :meth:`save` (other formats and versions refused)."""
        path = Path(path)
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ValidationError("no such model file", where=str(path)) from None
        except IsADirectoryError:
            raise ValidationError("is a folder, not a model file", where=str(path)) from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
            raise ValidationError(f"not a model file ({reason})", where=str(path)) from None
        if not isinstance(doc, dict) or doc.get("format") != MODEL_FORMAT:
            raise ValidationError(f"not a {MODEL_FORMAT} file", where=str(path))
        if doc.get("version") != MODEL_VERSION:
            raise ValidationError(f"model format version {doc.get('version')!r}; this semrob "
                                  f"reads version {MODEL_VERSION}", where=str(path))
        try:
            model = cls(level=str(doc["level"]), confidence=float(doc["confidence"]),
                        min_leaf=int(doc["min_leaf"]))
            model.source_ = str(doc.get("source", ""))
            model.training_ = [(str(m), str(a), str(h), str(y), int(c))
                               for m, a, h, y, c in doc.get("training", [])]
            model.labels_ = [_labelled_segment(d, path) for d in doc.get("labels", [])]
            model.rules_ = [Rule(step=str(r["step"]),
                                 conditions={str(k): tuple(map(str, v))
                                             for k, v in r["conditions"].items()},
                                 activity=str(r["activity"]), support=float(r["support"]),
                                 errors=float(r["errors"]))
                            for r in doc["rules"]]
        except KeyError as exc:
            raise ValidationError(f"the model file lacks the field {exc.args[0]!r}",
                                  where=str(path)) from None
        except (TypeError, ValueError, AttributeError) as exc:
            raise ValidationError(f"the model file is malformed ({exc})", where=str(path)) from None
        for number, rule in enumerate(model.rules_):
            problem = (f"step {rule.step!r}" if rule.step not in ("basic", "granular") else
                       next((f"attribute {a!r}" for a in rule.conditions if a not in ATTRIBUTES),
                            None) or
                       next((f"motion {m!r}" for m in rule.conditions.get("motion", ())
                             if m not in MOTIONS), None))
            if problem:
                raise ValidationError(f"rule {number} has an unknown {problem}", where=str(path))
        _check_fields(doc, model, path)
        return model


def _is_learned(name: str) -> bool:
    return name.endswith("_") and not name.startswith("_")


def check_fitted(model: ActivityRecogniser) -> None:
    """Raise :class:`NotFittedError` unless ``model`` has been fitted or loaded (scikit-learn's
    test: a learned attribute, one whose name ends in ``_``, exists)."""
    if not any(_is_learned(name) for name in vars(model)):
        raise NotFittedError(f"this {type(model).__name__} has learned nothing yet: fit it, or "
                             "load a model file")


def _check_fields(doc: dict, model: ActivityRecogniser, path: Path) -> None:
    """Raise (naming the file and the field) on settings or classes no model could hold.

    Unchecked, a bad setting surfaces only when a label relearns, blamed on the
    demonstration, and a malformed class only when the ontology is asked about it, unnamed.
    """
    confidence, min_leaf = doc["confidence"], doc["min_leaf"]
    if not _finite_number(confidence) or not 0 < confidence <= 0.5:
        raise ValidationError(f"field 'confidence' must be a number in (0, 0.5], not "
                              f"{confidence!r}", where=str(path))
    if isinstance(min_leaf, bool) or not isinstance(min_leaf, int) or min_leaf < 1:
        raise ValidationError(f"field 'min_leaf' must be a whole number of at least 1, not "
                              f"{min_leaf!r}", where=str(path))
    if not _class_iri(model.level):
        raise ValidationError(f"field 'level' must be a class IRI, not {model.level!r}",
                              where=str(path))
    for number, rule in enumerate(model.rules_):
        if not all(math.isfinite(v) and v >= 0 for v in (rule.support, rule.errors)):
            raise ValidationError(f"rule {number}: support and errors must be finite weights, "
                                  f"not {rule.support!r} and {rule.errors!r}", where=str(path))
        for attribute in ("acted_on", "in_hand"):
            bad = next((v for v in rule.conditions.get(attribute, ())
                        if v != NONE and not _class_iri(v)), None)
            if bad is not None:
                raise ValidationError(f"rule {number}: {attribute} value {bad!r} is neither a "
                                      f"class IRI nor {NONE!r}", where=str(path))
    for number, label in enumerate(model.labels_):
        times = [label.start, label.end] + [row[0] for row in label.rows]
        if not all(math.isfinite(t) for t in times) or not label.start < label.end:
            raise ValidationError(f"field 'labels', entry {number}: its times must be finite, "
                                  "and it must end after it starts", where=str(path))
    rows = [("training", n, row[1:3]) for n, row in enumerate(model.training_)] + [
        ("labels", n, row[2:4]) for n, label in enumerate(model.labels_) for row in label.rows]
    for field_name, number, classes in rows:
        bad = next((v for v in classes if v != NONE and not _class_iri(v)), None)
        if bad is not None:
            raise ValidationError(f"field {field_name!r}, entry {number}: {bad!r} is neither a "
                                  f"class IRI nor {NONE!r}", where=str(path))


def _finite_number(value: object) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def _class_iri(text: str) -> bool:
    """True for an absolute IRI as the model file stores classes (not a prefixed name)."""
    try:
        return vocab.is_full_iri(text) and vocab.expand(text) == text
    except ValidationError:
        return False


def _labelled_segment(doc: dict, path: Path) -> LabelledSegment:
    """One entry of a model file's "labels": its frames as [time, motion, acted_on, in_hand]."""
    try:
        rows = tuple((float(t), str(m), str(a), str(h)) for t, m, a, h in doc["rows"])
    except (TypeError, ValueError):
        raise ValidationError("a labelled segment's rows must be [time, motion, acted_on, "
                              "in_hand]", where=str(path)) from None
    return LabelledSegment(str(doc["source"]), str(doc["hand"]), float(doc["start"]),
                           float(doc["end"]), str(doc["activity"]), rows)


def _within_training_context(rule: Rule, columns: dict[str, np.ndarray]) -> Rule:
    """A granular rule tests every object it was learned from, not only those the tree split on.

    The granular step tells activities apart by their object context; where the tree needs no
    split (a knife on bread was all it saw, so "true → Cut"), the rule would otherwise cut
    with a bottle too. With the context its training rows had (in_hand ∈ {Knife}), a tool
    never seen fits only through the knowledge-base fallback (a kind of what was seen), and
    anything else stays GranularActivity: a granular activity the model does not know yet,
    for a person to label.
    """
    reach = np.ones(len(next(iter(columns.values()))), dtype=bool)
    for attribute, accepted in rule.conditions.items():
        reach &= np.isin(columns[attribute].astype(str), list(accepted))
    if not reach.any():  # a leaf no training row reaches has no context to add
        return rule
    added = {attribute: tuple(sorted({str(v) for v in column[reach]}))
             for attribute, column in columns.items() if attribute not in rule.conditions}
    return Rule(rule.step, {**rule.conditions, **added}, rule.activity, rule.support,
                rule.errors)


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
