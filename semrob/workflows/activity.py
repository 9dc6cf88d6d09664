"""Learning activities from demonstrations and recognising them: the activity job end to end.

Demonstration folders → per-hand states (their ground truth, or perceived) labelled with an
annotator's activities → the two-step recogniser → rules (Prolog module, RDF graph) → batch or
online recognition of other demonstrations, with the accuracy against their annotations.
"""

from __future__ import annotations

import copy
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyoxigraph as ox

from semrob import vocab
from semrob.datasets.demonstration import Truth, has_truth, read_demonstration, read_truth
from semrob.errors import DatasetError, PrologError, UnknownTermError, ValidationError
from semrob.infer.online import OnlineRecogniser, Segment, explain_segments, segments
from semrob.infer.recognise import CompiledRecogniser, recognise_prolog
from semrob.learn.activity import GRANULAR, NONE, ActivityRecogniser, check_fitted
from semrob.workflows import perceive as pw

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from semrob.kb.knowledge_base import KnowledgeBase

SOMETHING = vocab.SOMETHING
GRANULAR_CLASS = vocab.SEMROB + "GranularActivity"


@dataclass
class LabelledStates:
    """States of every hand of some demonstrations, frame by frame, with their labels."""

    motion: np.ndarray
    acted_on: np.ndarray  # object class IRIs or "none"
    in_hand: np.ndarray
    labels: np.ndarray  # None on frames of a demonstration without annotations
    times: np.ndarray
    hands: np.ndarray
    sources: np.ndarray
    frames: np.ndarray  # each state's frame number in its hand's recording (from 0)
    # Each demonstration's frame period in seconds, where its manifest gives the rate.
    frame_steps: dict[str, float] = field(default_factory=dict)


def activity_name(kb: KnowledgeBase, activity: str) -> str:
    """The name rules conclude for an activity given as a name, CURIE or IRI.

    The class must be known and be a kind of semrob:Action (a knife is not an activity);
    semrob's own activities, and classes equivalent to one, are named by semrob's local name
    (``Pour``), others by their IRI.
    """
    cls = kb.require_class(activity, kind_of=vocab.ACTION)
    if not cls.startswith(vocab.SEMROB):
        # One activity, one name: knowrob:Pouring ≡ semrob:Pour is learned and concluded as Pour.
        same = sorted(c for c in kb.ancestors(cls)
                      if c.startswith(vocab.SEMROB) and kb.subsumes(c, cls))
        cls = same[0] if same else cls
    return cls[len(vocab.SEMROB):] if cls.startswith(vocab.SEMROB) else cls


def _label_at(segments_of_hand, times: np.ndarray) -> np.ndarray:
    labels = np.full(len(times), "Idle", dtype=object)
    for _, start, end, activity in segments_of_hand:
        labels[(times >= start) & (times < end)] = activity
    return labels


def annotated_segments(kb: KnowledgeBase, folder: Path, truth: Truth, annotator: str
                       ) -> list[tuple]:
    """One annotator's ``(hand, start, end, activity)`` segments, activities as rules name them."""
    if annotator not in truth.activities:
        raise DatasetError(f"no activities by {annotator}", where=str(folder))
    # semrob:Pour, or its IRI, is Pour.
    named = {}
    for name in sorted({segment[3] for segment in truth.activities[annotator]}):
        try:
            named[name] = activity_name(kb, name)
        except (UnknownTermError, ValidationError) as exc:
            raise DatasetError(f"{annotator} annotates {name!r}: {exc.message}",
                               where=str(folder / "truth")) from None
    return [(hand, start, end, named[a]) for hand, start, end, a in truth.activities[annotator]]


def annotator_agreement(kb: KnowledgeBase, folder: Path | str, recognition: Recognition, *,
                        other: str = "annotator2", hands: Iterable[str] | None = None
                        ) -> float | None:
    """The share of a recognition's frames (of ``hands``, default all) that ``other`` labels
    as the scored annotator did.

    None when the demonstration has no such annotator. What two annotators disagree on is
    ambiguous evidence; an accuracy above their agreement measures one annotator's habits.
    """
    folder = Path(folder)
    truth = read_truth(folder)
    if other not in truth.activities:
        return None
    segs = annotated_segments(kb, folder, truth, other)
    hands = list(recognition.times) if hands is None else list(hands)
    same = sum(int(np.sum(_label_at([s for s in segs if s[0] == hand],
                                    recognition.times[hand]) == recognition.labels[hand]))
               for hand in hands)
    if hands != list(recognition.times):
        return same / sum(len(recognition.times[hand]) for hand in hands)
    return same / recognition.frames


def labelled_states(kb: KnowledgeBase, folders: Iterable[Path | str], *, perceived: bool = False,
                    annotator: str = "annotator1", require_labels: bool = True
                    ) -> LabelledStates:
    """Each demonstration's states (truth, or ``perceived``) with the annotator's labels.

    Without ``require_labels`` a demonstration recorded with no annotations (no ``truth/``)
    is read too, its perceived states labelled None, and so is a hand the annotations never
    name; with it, such a hand is refused.
    """
    parts = {k: [] for k in ("motion", "acted_on", "in_hand", "labels", "times", "hands",
                             "sources", "frames")}
    seen: dict[Path, Path] = {}
    frame_steps: dict[str, float] = {}
    for folder in folders:
        folder = Path(folder)
        first = seen.get(folder.resolve())
        if first is not None:
            again = "given twice" if first == folder else f"the same demonstration as {first}"
            raise ValidationError(f"{again} (each demonstration may be given once)",
                                  where=str(folder))
        seen[folder.resolve()] = folder
        demo = read_demonstration(folder)
        unannotated = perceived and not require_labels and not has_truth(folder)
        truth = None if unannotated else read_truth(folder)
        annotated = None if unannotated else annotated_segments(kb, folder, truth, annotator)
        classes = {name: pw.object_class(kb, name, cls, where=str(folder))
                   for name, cls in demo.objects.items()}
        rate = demo.rate if perceived else demo.manifest.get("truth_rate_hz")
        if rate:
            frame_steps[str(folder)] = 1.0 / float(rate)
        if perceived:
            states = pw.perceive(folder, kb).states
            per_hand = {h: (s.times, [s.names(i) for i in range(len(s))])
                        for h, s in states.items()}
        else:
            per_hand = {h: (truth.times, rows) for h, rows in truth.states.items()}
        for hand, (times, rows) in per_hand.items():
            times = np.asarray(times, dtype=np.float64)
            segs = [segment for segment in annotated or () if segment[0] == hand]
            # Annotations name every stretch, Idle too: a hand they never name is unannotated
            # (all its frames would otherwise be learned, and scored, as Idle).
            hand_unannotated = unannotated or (annotated is not None and not segs)
            if hand_unannotated and not unannotated and require_labels:
                raise DatasetError(f"the annotations ({annotator}) name nothing {hand} did: "
                                   "its frames would all be learned as Idle", where=str(folder))
            parts["motion"].append(np.array([r[0] for r in rows], dtype=object))
            parts["acted_on"].append(np.array([classes.get(r[1], NONE) for r in rows],
                                              dtype=object))
            parts["in_hand"].append(np.array([classes.get(r[2], NONE) for r in rows],
                                             dtype=object))
            parts["labels"].append(np.full(len(times), None, dtype=object) if hand_unannotated
                                   else _label_at(segs, times))
            parts["times"].append(times)
            parts["hands"].append(np.full(len(times), hand, dtype=object))
            parts["sources"].append(np.full(len(times), str(folder), dtype=object))
            parts["frames"].append(np.arange(len(times)))
    if not parts["motion"]:
        raise DatasetError("no demonstrations given", where="learn")
    joined = {k: np.concatenate(v) for k, v in parts.items()}
    # Unknown frames carry no activity evidence: they are neither learned from nor scored.
    keep = joined["motion"] != "unknown"
    return LabelledStates(**{k: v[keep] for k, v in joined.items()}, frame_steps=frame_steps)


def _taxonomy_functions(kb: KnowledgeBase, level: str):
    level = kb.require_class(level)

    def generalise(cls: str) -> str:
        return level if kb.subsumes(cls, level) else cls

    def is_granular(activity: str) -> bool:
        return kb.subsumes(vocab.expand(activity), GRANULAR_CLASS)

    return level, generalise, is_granular


def label(kb: KnowledgeBase, model: ActivityRecogniser, folder: Path | str, *, hand: str,
          start: float, end: float, activity: str, perceived: bool = True,
          model_file: str = "model") -> ActivityRecogniser:
    """Active learning: the states of ``hand`` in [start, end) are ``activity``; the tree of
    its step learns it (:meth:`ActivityRecogniser.add_activity`).

    A granular activity (Pour ⊑ GranularActivity) is learned from the segment's states that
    the basic rules call GranularActivity, as granular training rows are; the segment's
    reaching and taking around it stay what the basic rules say. Frames labelled again lose
    what earlier labels said of them (:meth:`ActivityRecogniser.forget`). The relearned
    model must call most of the labelled states ``activity``, or ValidationError says what it
    calls them; ``model`` itself is never changed. ``model_file`` names the model in errors.
    """
    check_model(kb, model, where=model_file)
    name = activity_name(kb, activity)
    if not start < end:
        raise ValidationError(f"the segment must end after it starts ({start:g} to {end:g} s)",
                              where="label")
    data = labelled_states(kb, [folder], perceived=perceived, require_labels=False)
    hands = sorted(set(data.hands.tolist()))
    if hand not in hands:
        raise ValidationError(f"the demonstration has no hand {hand!r}; its hands: "
                              f"{', '.join(hands)}", where="label")
    rows = (data.hands == hand) & (data.times >= start) & (data.times < end)
    if not rows.any():
        raise DatasetError(f"no states of {hand} between {start:g} and {end:g} s",
                           where=str(folder))
    level, generalise, is_granular = _taxonomy_functions(kb, model.level)
    motion, acted, held = data.motion[rows], data.acted_on[rows], data.in_hand[rows]
    times = data.times[rows]
    segment = (str(Path(folder).resolve()), hand, start, end)
    where = f"{folder}: {hand} {start:g}-{end:g} s"
    # Earlier labels of these frames are taken back first, so the basic rules that pick the
    # granular states below are those the earlier labels did not teach.
    working_model = copy.deepcopy(model)

    def named(exc: ValidationError) -> ValidationError:
        # What the model cannot do (where="model") is said of its file; the rest of the segment.
        return type(exc)(exc.message, where=model_file if exc.where == "model" else where)

    try:
        working_model.forget(*segment, generalise=generalise, is_granular=is_granular)
    except ValidationError as exc:
        raise named(exc) from None
    if is_granular(name):
        basic = CompiledRecogniser(working_model, kb.taxonomy).recognise(
            motion, acted, held).basic_rule
        working = np.array([b >= 0 and working_model.rules_[b].activity == GRANULAR
                            for b in basic], dtype=bool)
        if not working.any():
            raise DatasetError(f"no state of {hand} between {start:g} and {end:g} s is a "
                               f"granular activity by the basic rules, so none can be {name}",
                               where=str(folder))
        motion, acted, held, times = (motion[working], acted[working], held[working],
                                      times[working])
    try:
        relearned = working_model.add_activity(
            motion, acted, held, name, generalise=generalise, is_granular=is_granular,
            segment=segment, times=times)
    except ValidationError as exc:
        raise named(exc) from None
    answers = CompiledRecogniser(relearned, kb.taxonomy).recognise(motion, acted, held).activity
    if np.mean(answers == name) <= 0.5:
        called, count = Counter(a for a in answers.tolist() if a != name).most_common(1)[0]
        raise ValidationError(
            f"even relearned, the rules call {100 * count / len(answers):.0f}% of these states "
            f"{called} and {100 * np.mean(answers == name):.0f}% {name}: more training states "
            f"that look the same say {called} (the model is unchanged)", where=where)
    return relearned


def check_model(kb: KnowledgeBase, model: ActivityRecogniser, *, where: str = "model") -> None:
    """Raise NotFittedError for a model that has learned nothing, and UnknownTermError unless
    the ontology knows every class the model names, and every activity as a kind of Action
    (``where``: the model file, for the message)."""
    check_fitted(model)
    named = ({model.level}
             | {value for rule in model.rules_ for attribute in ("acted_on", "in_hand")
                for value in rule.conditions.get(attribute, ())}
             | {value for row in model.training_ for value in row[1:3]}
             | {value for label in model.labels_ for row in label.rows for value in row[2:4]})
    activities = ({rule.activity for rule in model.rules_} | {row[3] for row in model.training_}
                  | {label.activity for label in model.labels_})
    for cls in sorted(named - {NONE}):
        try:
            kb.require_class(cls)
        except UnknownTermError:
            raise UnknownTermError(f"the model names {vocab.compact(cls)}, which the ontology "
                                   "does not know", where=where) from None
    for name in sorted(activities):
        try:
            kb.require_class(name, kind_of=vocab.ACTION)
        except (UnknownTermError, ValidationError) as exc:
            raise type(exc)(f"the model concludes {name}: {exc.message}", where=where) from None


def check_model_graph(kb: KnowledgeBase, name: str) -> None:
    """Raise unless graph:model/NAME is empty or holds an activity model, which storing a
    model there replaces (another kind of model, such as CY101's categories, is refused)."""
    graph = ox.NamedNode(vocab.model_graph(name))
    if next(iter(kb.store.quads(None, None, None, graph)), None) is None:
        return
    model_type = ox.NamedNode(vocab.SEMROB + "ActivityModel")
    if next(iter(kb.store.quads(None, ox.NamedNode(vocab.RDF_TYPE), model_type, graph)),
            None) is None:
        raise ValidationError(f"graph model/{name} holds something other than an activity "
                              "model, which storing would replace; choose another name",
                              where=vocab.model_graph(name))


def learn(kb: KnowledgeBase, folders: Iterable[Path | str], *, level: str = SOMETHING,
          perceived: bool = False, annotator: str = "annotator1", confidence: float = 0.25,
          min_leaf: int = 2) -> ActivityRecogniser:
    """The two-step recogniser learned from demonstrations, objects generalised to ``level``."""
    folders = [Path(f) for f in folders]
    data = labelled_states(kb, folders, perceived=perceived, annotator=annotator)
    if not len(data.labels):
        raise DatasetError("no frame has a state to learn from (every state is unknown: "
                           "untracked)", where=", ".join(str(f) for f in folders))
    level, generalise, is_granular = _taxonomy_functions(kb, level)
    return ActivityRecogniser(level=level, confidence=confidence, min_leaf=min_leaf).fit(
        data.motion, data.acted_on, data.in_hand, data.labels, generalise=generalise,
        is_granular=is_granular, source=", ".join(str(f.resolve()) for f in folders))


@dataclass
class Recognition:
    """One demonstration recognised: activities per frame and hand, segments, accuracy."""

    activities: dict[str, np.ndarray]
    segments: dict[str, list[Segment]]
    accuracy: dict[str, float]  # per annotated hand (none for a recording without annotations)
    times: dict[str, np.ndarray]
    labels: dict[str, np.ndarray]  # the annotator's activity per frame (None: not annotated)
    motion: dict[str, np.ndarray]  # the states' motion per frame
    acted_on: dict[str, np.ndarray]  # the states' object classes per frame ("none")
    in_hand: dict[str, np.ndarray]
    # Each state's frame number in the recording: frames the detector could not see (motion
    # "unknown") are neither recognised nor scored, so these may skip.
    frame_numbers: dict[str, np.ndarray]

    @property
    def frames(self) -> int:
        """Frames recognised, both hands together."""
        return sum(len(a) for a in self.activities.values())

    @property
    def overall_accuracy(self) -> float | None:
        """The share of all annotated frames (both hands) recognised as annotated; None when
        the demonstration has no annotations."""
        scored = [h for h in self.activities if h in self.accuracy]
        if not scored:
            return None
        correct = sum(int(np.sum(self.activities[h] == self.labels[h])) for h in scored)
        return correct / sum(len(self.activities[h]) for h in scored)


def explain_recognition(kb: KnowledgeBase, model: ActivityRecogniser, result: Recognition) -> list:
    """Every segment of every hand explained: frames, state, rule, subsumption chain."""
    compiled = CompiledRecogniser(model, kb.taxonomy)
    return [line for hand in result.activities for line in explain_segments(
        compiled, hand, result.times[hand], result.motion[hand], result.acted_on[hand],
        result.in_hand[hand], result.activities[hand], result.segments[hand],
        frame_numbers=result.frame_numbers[hand])]


def load_rules(kb: KnowledgeBase, path: Path | str) -> str:
    """Load an exported rules module into the knowledge base's Prolog; return its name.

    The file is untrusted (see :meth:`PrologEngine.load_untrusted`): it is loaded sandboxed,
    and its ``activity_batch/2`` must reach nothing but computation and the knowledge base's
    lookups. Anything else raises PrologError naming the file.
    """
    return kb.prolog.load_untrusted(path, "activity_batch/2", what="rules file",
                                    hint=" (write one with `semrob activity learn --rules`)")


def recognise(kb: KnowledgeBase, model: ActivityRecogniser | None, folder: Path | str, *,
              perceived: bool = True, online: bool = False, annotator: str = "annotator1",
              min_duration: float = 0.1, rules: Path | str | None = None,
              model_file: str = "model") -> Recognition:
    """Recognise a demonstration (perceived states by default) and score it against labels.

    With ``rules`` (an exported Prolog module) the states go through the Prolog path instead
    of the model's compiled arrays; ``online`` needs the model. ``model_file`` names the
    model in errors.
    """
    if (model is None) == (rules is None):
        raise ValidationError("recognise with a model or with a rules file, not both or neither",
                              where="recognise")
    if online and model is None:
        raise ValidationError("online recognition needs the model, not a rules file",
                              where="recognise")
    if model is not None:
        check_model(kb, model, where=model_file)
    data = labelled_states(kb, [folder], perceived=perceived, annotator=annotator,
                           require_labels=False)
    module = load_rules(kb, rules) if rules is not None else None
    compiled = CompiledRecogniser(model, kb.taxonomy) if model is not None else None
    activities, segs, accuracy, times, labels, numbers = {}, {}, {}, {}, {}, {}
    motion, acted, held = {}, {}, {}
    for hand in sorted(set(data.hands)):
        rows = data.hands == hand
        if online:
            recogniser = OnlineRecogniser(compiled)
            answer = np.array([recogniser.push(m, a, h) for m, a, h in
                               zip(data.motion[rows], data.acted_on[rows],
                                   data.in_hand[rows])], dtype=object)
        elif module is not None:
            try:
                answer = recognise_prolog(kb.prolog, module, data.motion[rows],
                                          data.acted_on[rows], data.in_hand[rows],
                                          untrusted=True)
            except PrologError as exc:  # the module's name alone does not say which file
                where = f"{rules}: {exc.where}" if exc.where else str(rules)
                raise type(exc)(exc.message, where=where) from None
        else:
            answer = compiled.recognise(data.motion[rows], data.acted_on[rows],
                                        data.in_hand[rows]).activity
        activities[hand] = answer
        segs[hand] = segments(data.times[rows], answer, min_duration=min_duration,
                              step=data.frame_steps.get(str(Path(folder))))
        if len(answer) and data.labels[rows][0] is not None:
            accuracy[hand] = float(np.mean(answer == data.labels[rows]))
        times[hand], labels[hand] = data.times[rows], data.labels[rows]
        numbers[hand] = data.frames[rows]
        motion[hand], acted[hand], held[hand] = (data.motion[rows], data.acted_on[rows],
                                                 data.in_hand[rows])
    return Recognition(activities, segs, accuracy, times, labels, motion, acted, held, numbers)


# ================================================================================================
# The published protocols (method §1) on the stand-in demonstrations
# ================================================================================================
@dataclass
class EvaluationRow:
    """One line of the evaluation table."""

    protocol: str
    accuracy: float
    published: float | None
    frames: int
    # The best any per-frame recogniser could score on these frames: each distinct state
    # given its most frequent annotated label (an oracle that reads the test labels).
    ceiling: float | None = None
    # The share of these frames the second annotator labels as the first (scored) one did.
    agreement: float | None = None


@dataclass
class Evaluation:
    """The evaluation table, with what its figures need."""

    rows: list[EvaluationRow]
    truth: np.ndarray  # every online frame's annotated activity, all protocols
    recognised: np.ndarray
    timeline: Recognition  # one held-out demonstration, for the timeline figure
    timeline_name: str


def per_frame_ceiling(motion: np.ndarray, acted_on: np.ndarray, in_hand: np.ndarray,
                      labels: np.ndarray) -> float:
    """The highest accuracy a function of the state alone can reach on these labelled frames.

    Frames with one state but different labels (the slow end of a reach, annotated Reach, and
    the take after it) cap every per-frame recogniser, however it is learned.
    """
    if len(labels) == 0:
        raise DatasetError("no frames to score", where="ceiling")
    counts: dict[tuple, dict[str, int]] = {}
    for state in zip(motion, acted_on, in_hand, labels):
        per_label = counts.setdefault(state[:3], {})
        per_label[state[3]] = per_label.get(state[3], 0) + 1
    return sum(max(c.values()) for c in counts.values()) / len(labels)


def evaluate(kb: KnowledgeBase, root: Path | str, *, seed: int = 1) -> Evaluation:
    """Offline, online per style, pancake, and the packing transfer, as in the papers."""
    from semrob.datasets import standin
    root = Path(root)
    scenarios = ("sandwich", "pancake", "packing")
    for sc in scenarios:  # every folder checked before the first is written
        for name, _ in standin.variations(sc):
            standin.check_target(root / sc / name, sc)
    sets = {sc: {f.name: f for f in standin.generate_set(sc, root / sc, seed=seed)}
            for sc in scenarios}
    rows: list[EvaluationRow] = []
    # Offline: the first 60% of one subject's ground-truth frames train, the rest test.
    subject = [sets["sandwich"][n] for n in ("s1-normal", "s1-fast", "s1-rolling")]
    data = labelled_states(kb, subject)
    cut = int(0.6 * len(data.labels))
    level, generalise, is_granular = _taxonomy_functions(kb, SOMETHING)
    model = ActivityRecogniser(level=level).fit(
        data.motion[:cut], data.acted_on[:cut], data.in_hand[:cut], data.labels[:cut],
        generalise=generalise, is_granular=is_granular)
    answer = CompiledRecogniser(model, kb.taxonomy).recognise(
        data.motion[cut:], data.acted_on[cut:], data.in_hand[cut:]).activity
    second = labelled_states(kb, subject, annotator="annotator2").labels
    rows.append(EvaluationRow("offline, ground-truth states, 60/40", float(np.mean(
        answer == data.labels[cut:])), 0.9257, len(answer), per_frame_ceiling(
        data.motion[cut:], data.acted_on[cut:], data.in_hand[cut:], data.labels[cut:]),
        float(np.mean(second[cut:] == data.labels[cut:]))))
    # Online: learned from two subjects' common style and one pancake, perceived states.
    model = learn(kb, [sets["sandwich"]["s1-normal"], sets["sandwich"]["s2-normal"],
                       sets["pancake"]["s1-normal"]])
    # (row, demonstration, the published figure of the same protocol, the average it joins).
    # The papers' online average is of five figures: three sandwich styles (common, rolling,
    # left-handed), pour and flip. A stand-in pancake recording holds both, one hand pouring
    # and the other flipping, so its own row has no published figure; the pour and flip rows
    # after them score the pouring hands and the flipping hands of both, and stand in the
    # average where the paper's two do. The fast style has no published counterpart and joins
    # no average. The four packing figures are of demonstrations these are not, so only
    # their average compares.
    runs: list[tuple[str, Path, float | None, str | None]] = []
    published = {"s3-normal": 0.9064, "s1-rolling": 0.9432, "s2-left": 0.7541,
                 "s1-fast": None}
    runs += [(f"online sandwich, {n}", sets["sandwich"][n], p, "online" if p else None)
             for n, p in published.items()]
    pancakes = ("s2-normal", "s3-normal")
    runs += [(f"online pancake (pour and flip), {n}", sets["pancake"][n], None, None)
             for n in pancakes]
    runs += [(f"packing oranges (transfer), {n}", sets["packing"][n], None, "packing")
             for n in ("s1-normal", "s2-normal", "s3-normal")]
    truth, recognised, timeline = [], [], None
    averaged: dict[str, list[EvaluationRow]] = {"online": [], "packing": []}
    recognitions: dict[Path, Recognition] = {}
    for label, folder, paper, average in runs:
        result = recognitions[folder] = recognise(kb, model, folder, perceived=True,
                                                  online=True)
        hands = sorted(result.activities)
        ceiling = per_frame_ceiling(*(np.concatenate([getattr(result, a)[h] for h in hands])
                                      for a in ("motion", "acted_on", "in_hand", "labels")))
        rows.append(EvaluationRow(label, result.overall_accuracy, paper, result.frames,
                                  ceiling, annotator_agreement(kb, folder, result)))
        if average is not None:
            averaged[average].append(rows[-1])
        for hand in result.activities:
            truth.append(result.labels[hand])
            recognised.append(result.activities[hand])
        if timeline is None:
            timeline, timeline_name = result, label
    after_pancakes = 1 + max(i for i, r in enumerate(rows) if "pancake" in r.protocol)
    for offset, (activity, paper) in enumerate((("Pour", 0.8442), ("Flip", 0.7918))):
        row = _hands_doing(kb, activity, paper, [
            (sets["pancake"][n], recognitions[sets["pancake"][n]]) for n in pancakes])
        rows.insert(after_pancakes + offset, row)
        averaged["online"].append(row)
    # The papers average their figures per demonstration; so do these rows.
    for name, average, paper in (
            ("online average (3 sandwich, pour, flip)", "online", 0.848),
            ("packing oranges average (transfer)", "packing", 0.8315)):
        part = averaged[average]
        rows.append(EvaluationRow(
            name, float(np.mean([r.accuracy for r in part])), paper,
            sum(r.frames for r in part), float(np.mean([r.ceiling for r in part])),
            float(np.mean([r.agreement for r in part]))))
    return Evaluation(rows, np.concatenate(truth), np.concatenate(recognised), timeline,
                      timeline_name)



def _hands_doing(kb: KnowledgeBase, activity: str, paper: float,
                 runs: list[tuple[Path, Recognition]]) -> EvaluationRow:
    """One row for the hands that ``activity`` is annotated on, pooled over ``runs``."""
    correct = frames = 0.0
    same: float | None = 0.0
    parts = {a: [] for a in ("motion", "acted_on", "in_hand", "labels")}
    names = []
    for folder, result in runs:
        # The hands the scored labels give the activity to: already in the recognition.
        hands = sorted(h for h, labels in result.labels.items() if (labels == activity).any())
        for hand in hands:
            correct += float(np.sum(result.activities[hand] == result.labels[hand]))
            frames += len(result.activities[hand])
            for a in parts:
                parts[a].append(getattr(result, a)[hand])
        share = annotator_agreement(kb, folder, result, hands=hands)
        # No second annotator on one recording: no agreement for the row.
        same = None if share is None or same is None else (
            same + share * sum(len(result.activities[h]) for h in hands))
        names.append(folder.name)
    doing = {"Pour": "pouring", "Flip": "flipping"}.get(activity, activity.lower())
    return EvaluationRow(f"online {activity.lower()}, {doing} hand (pancake "
                         f"{', '.join(n.split('-')[0] for n in names)})", correct / frames,
                         paper, int(frames),
                         per_frame_ceiling(*(np.concatenate(parts[a]) for a in parts)),
                         None if same is None else same / frames)


# The files of :func:`figures`, for a caller to check before minutes of evaluation.
FIGURE_FILES = ("confusion.png", "timeline.png")


def figures(evaluation: Evaluation) -> dict[str, Figure]:
    """File name → matplotlib figure: the confusion matrix of every online frame, and one
    timeline; drawn, not written, so that a caller can write them all or none."""
    from semrob.infer.displays import RecognitionTimelineDisplay, confusion_figure
    confusion = confusion_figure(
        evaluation.truth, evaluation.recognised,
        title="Online recognition, all protocols (rows: annotated, normalised)")
    r = evaluation.timeline
    timeline = RecognitionTimelineDisplay.from_recognition(
        r.times, r.labels, r.activities, title=f"{evaluation.timeline_name}: annotated "
        "against recognised").figure_
    return dict(zip(FIGURE_FILES, (confusion, timeline)))
