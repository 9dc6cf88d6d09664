"""From a demonstration folder to per-hand states: read, align, ask the ontology, detect.

The only knowledge the detector needs from the knowledge base is which objects are tools; it is
asked of the taxonomy (``subsumes(class, semrob:Tool)``), never of a hard-coded list, and an
object whose class the ontology does not know is refused by name.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from semrob import vocab
from semrob.datasets.demonstration import (Demonstration, Truth, check_folder,
                                           read_demonstration)
from semrob.errors import DatasetError, UnknownTermError, ValidationError
from semrob.perception.detector import (MOTION_NAMES, AtomicPropertyDetector, DetectorConfig,
                                        Frames, OnlineDetector, States, rate_of)
from semrob.perception.tracks import DEFAULT_MAX_GAP, align

# What a hand can act on another object with: tool_use in the detector (method §1).
INSTRUMENT_CLASSES = ("semrob:Tool", "semrob:PouringVessel")


@dataclass
class Perceived:
    """Per-hand states of one demonstration."""

    demonstration: Demonstration
    states: dict[str, States]


def object_class(kb, name: str, cls: str, *, where: str) -> str:
    """The IRI of a demonstration object's class: one the ontology knows, and a thing, not
    an activity (an object typed semrob:Cut would be reached for, taken, and cut with)."""
    try:
        iri = kb.require_class(cls)
    except UnknownTermError:
        raise UnknownTermError(f"object {name} has class {cls}, which the ontology does "
                               "not know", where=where) from None
    if kb.subsumes(iri, vocab.ACTION):
        raise ValidationError(f"object {name} has class {cls}, a kind of "
                              f"{vocab.compact(vocab.ACTION)}: an object's class names a thing",
                              where=where)
    return iri


def tool_flags(kb, objects: dict[str, str]) -> dict[str, bool]:
    """Object name → whether its class is a kind of Tool or PouringVessel in the knowledge base."""
    flags = {}
    for name, cls in objects.items():
        iri = object_class(kb, name, cls, where=name)
        flags[name] = any(kb.subsumes(iri, kb.require_class(c)) for c in INSTRUMENT_CLASSES)
    return flags


def frames_of(demo: Demonstration, tools: dict[str, bool], *,
              max_gap: float = DEFAULT_MAX_GAP) -> dict[str, Frames]:
    """Each hand's detector input on the demonstration's common timeline."""
    timeline = align(demo.streams, demo.rate, max_gap=max_gap, where=str(demo.root))
    names = list(demo.objects)
    n = len(timeline)
    if n < 2:
        # Speeds are differences between frames: one frame has none.
        raise DatasetError(f"the sensors share {n} frame{'s' * (n != 1)} on the common "
                           "timeline; states need at least two", where=str(demo.root))
    stacked = np.full((n, len(names), 3), np.nan)
    for j, name in enumerate(names):
        if name in timeline.channels:
            stacked[:, j] = timeline.channels[name]
    flags = np.array([tools[name] for name in names], dtype=bool)
    frames = {}
    for hand in demo.hands:
        skin = timeline.channels.get(f"{hand}.skin")
        frames[hand] = Frames(timeline.times, timeline.channels[hand], stacked, names, flags,
                              skin=None if skin is None else skin.reshape(-1))
    return frames


def perceive(path: Path | str, kb, *, config: DetectorConfig | None = None,
             online: bool = False, max_gap: float = DEFAULT_MAX_GAP) -> Perceived:
    """States per hand: zero-phase offline, or frame by frame through the online detector."""
    demo = read_demonstration(path)
    frames = frames_of(demo, tool_flags(kb, demo.objects), max_gap=max_gap)
    states = {}
    for hand, f in frames.items():
        if online:
            states[hand] = run_online(f, config)
        else:
            states[hand] = AtomicPropertyDetector(config, zero_phase=True).detect(f)
    return Perceived(demo, states)


VIDEO_SUFFIXES = (".avi", ".mp4", ".mov", ".mkv")


def perceive_any(path: Path | str, kb, *, config: DetectorConfig | None = None,
                 online: bool = False) -> Perceived:
    """A demonstration folder, or a video file with its colour configuration beside it."""
    path = Path(path)
    check_input(path)
    if path.suffix.lower() in VIDEO_SUFFIXES:
        return perceive_video(path, kb, config=config, online=online)
    return perceive(path, kb, config=config, online=online)


def check_input(path: Path | str) -> None:
    """Raise DatasetError unless ``path`` is a video file or a demonstration folder (what
    :func:`perceive_any` reads), before anything is opened."""
    path = Path(path)
    if path.suffix.lower() in VIDEO_SUFFIXES:
        if not path.is_file():
            raise DatasetError("no such video file", where=str(path))
        return
    check_folder(path)


def video_config_path(video: Path) -> Path:
    """Where a video's colour configuration lives: the same name with ``.json``."""
    return video.with_suffix(".json")


def video_frames(video: Path, kb, *, progress=None) -> dict[str, Frames]:
    """Track a video's hands and objects and turn them into detector frames (metres, z = 0)."""
    from semrob.perception import video as vid
    config = vid.load_video_config(video_config_path(video))
    tracks = vid.track_video(video, config, progress=progress)
    metres = vid.pixels_to_metres(tracks, config.metres_per_pixel)
    objects = {name: cls for name, cls in tracks.classes.items() if cls != "hand"}
    ontology = {name: (cls if ":" in cls else f"semrob:{cls[:1].upper()}{cls[1:]}")
                for name, cls in objects.items()}
    tools = tool_flags(kb, ontology)
    names = sorted(objects)
    stacked = np.stack([metres[n] for n in names], axis=1) if names else np.empty(
        (len(tracks.times), 0, 3))
    flags = np.array([tools[n] for n in names], dtype=bool)
    return {hand: Frames(tracks.times, metres[hand], stacked, names, flags)
            for hand in sorted(tracks.classes) if tracks.classes[hand] == "hand"}


def perceive_video(video: Path, kb, *, config: DetectorConfig | None = None,
                   online: bool = False) -> Perceived:
    """States per hand from a video: colour-blob and skin tracking, then the detector."""
    frames = video_frames(video, kb)
    states = {hand: (run_online(f, config) if online else
                     AtomicPropertyDetector(config, zero_phase=True).detect(f))
              for hand, f in frames.items()}
    return Perceived(None, states)


def validate_tree(root: Path, kb, check_truth: Callable[[Path, Truth], None] | None = None
                  ) -> dict:
    """Read every demonstration under ``root``; perceive it and compare with its truth
    (``check_truth(folder, truth)`` also sees each truth read, to check it further)."""
    from semrob.datasets.demonstration import MANIFEST, read_truth
    folders = sorted(p.parent for p in Path(root).rglob(MANIFEST))
    if not folders:
        from semrob.errors import DatasetError
        raise DatasetError(f"no demonstrations ({MANIFEST}) under this folder", where=str(root))
    rows, worst = [], 1.0
    for folder in folders:
        perceived = perceive(folder, kb)
        manifest = perceived.demonstration.manifest
        row = {"path": str(folder), "scenario": manifest.get("scenario"),
               "variation": manifest.get("variation"), "agreement": {}}
        if (folder / "truth" / "states.csv").is_file():
            truth = read_truth(folder)
            if check_truth is not None:
                check_truth(folder, truth)
            a = agreement(perceived, truth)
            row["agreement"] = a.per_hand
            worst = min([worst, *a.per_hand.values()])
        rows.append(row)
    return {"demonstrations": rows, "worst_agreement": worst}


def run_online(frames: Frames, config: DetectorConfig | None = None) -> States:
    """Push every frame through an :class:`OnlineDetector` and collect its answers."""
    detector = OnlineDetector(frames.names, frames.tools, rate_of(frames.times), config)
    skin = frames.skin if frames.skin is not None else np.full(len(frames.times), np.nan)
    hand, objects = frames.hand.tolist(), frames.objects.tolist()
    out = np.array([detector.push(h, o, s) for h, o, s in zip(hand, objects, skin.tolist())],
                   dtype=np.int64).reshape(-1, 3)
    n = len(frames.times)
    return States(frames.times, out[:, 0].astype(np.int8), out[:, 1].astype(np.int16),
                  out[:, 2].astype(np.int16), list(frames.names), np.full(n, np.nan),
                  np.full((n, len(frames.names)), np.nan))


def states_csv(states: dict[str, States]) -> str:
    """``time,hand,motion,acted_on,in_hand`` per hand and frame (the truth sidecar's format)."""
    text = io.StringIO()
    out = csv.writer(text)
    out.writerow(["time", "hand", "motion", "acted_on", "in_hand"])
    for hand, s in states.items():
        for i in range(len(s)):
            out.writerow([f"{s.times[i]:.6g}", hand, *s.names(i)])
    return text.getvalue()


def write_states(path: Path | str, states: dict[str, States]) -> None:
    """Write :func:`states_csv` to ``path``."""
    Path(path).write_text(states_csv(states), encoding="utf-8", newline="")


@dataclass
class Agreement:
    """How often detected states equal the ground truth, per hand and overall."""

    per_hand: dict[str, float]
    frames: int
    unknown: int

    @property
    def overall(self) -> float:
        """Agreement over all hands' frames."""
        return float(np.mean(list(self.per_hand.values()))) if self.per_hand else 0.0


def agreement(perceived: Perceived, truth: Truth) -> Agreement:
    """Frame-by-frame agreement on the common frames (times matched to the nearest frame)."""
    per_hand, frames, unknown = {}, 0, 0
    for hand, s in perceived.states.items():
        if hand not in truth.states:
            continue
        expected = truth.states[hand]
        half_step = 0.5 / rate_of(truth.times)  # match each frame to the nearest truth frame
        idx = np.clip(np.searchsorted(truth.times, s.times - half_step), 0,
                      len(expected) - 1)
        got = [s.names(i) for i in range(len(s))]
        same = [g == expected[j] for g, j in zip(got, idx)]
        per_hand[hand] = float(np.mean(same))
        frames += len(same)
        unknown += sum(g[0] == MOTION_NAMES[-1] for g in got)
    return Agreement(per_hand, frames, unknown)
