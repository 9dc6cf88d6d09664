"""Seeded stand-in demonstrations, because the original recordings are not reachable.

Each scenario is a script per hand of phases — idle, reach, take, carry, release, hold, and
tool strokes — played on a 3-D table scene. Hands move along minimum-jerk paths warped by the
subject's own speed and reach shape; a taken object travels with the hand. The generator then
writes what sensors would have seen (noise, dropouts, occlusion, sensors at different rates
with clock offsets) in semrob's demonstration format, and, in a sidecar the loaders never need,
the ground truth: the detector's definitions applied to the noise-free kinematics (so truth and
detector share one meaning of "move" and "acted on") and the activities of two annotators whose
segment boundaries differ.

Scenarios (method §1–3): ``sandwich``, ``pancake``, ``packing`` (a robot: camera at 30 Hz,
palm skin at 100 Hz, clock offset, a camera dropout, the orange hidden in the gripper),
``table-setting`` (TUM-Kitchen style), ``kth`` (object–action sequences of §2) and
``object-pairs`` (the five pairs of §3).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import json

from semrob.datasets import demonstration as fmt
from semrob.errors import ValidationError
from semrob.perception.detector import AtomicPropertyDetector, DetectorConfig, Frames

RATE = 100.0
# Where a held object's centre sits relative to the hand marker: below it, and towards the
# hand's own side (so the two hands stay apart when both work on one object).
GRASP_OFFSETS = {"left_hand": np.array([-0.025, 0.0, 0.02]),
                 "right_hand": np.array([0.025, 0.0, 0.02])}
REST = {"left_hand": np.array([-0.35, -0.25, 0.25]), "right_hand": np.array([0.35, -0.25, 0.25])}
# The scenes' instruments (kinds of semrob:Tool or semrob:PouringVessel, as the perception
# workflow asks the ontology); a test keeps the two in step.
TOOLS = {"semrob:Knife", "semrob:Spoon", "semrob:Spatula", "semrob:HammerTool", "semrob:Bottle",
         "semrob:Pitcher", "semrob:Teapot"}


# ================================================================================================
# Scripts
# ================================================================================================
@dataclass(frozen=True)
class Phase:
    """One step of a hand's script."""

    kind: str  # idle, reach, take, hold, carry, release, tool
    duration: float  # seconds, before the subject's speed factor
    target: str | None = None  # object reached, taken, carried to or worked on
    to: tuple[float, float, float] | None = None  # where a carry ends (object centre)
    label: str | None = None  # the activity annotators give it (default by kind)
    stroke: str = "saw"  # tool path: saw (figure of eight), circle (rolling), lift (pour/flip)

    @property
    def activity(self) -> str:
        """The activity label annotators give this phase."""
        return self.label or {"idle": "Idle", "reach": "Reach", "take": "Take", "hold": "Take",
                              "carry": "PutSomethingSomewhere", "release": "Release",
                              "tool": "GranularActivity"}[self.kind]


@dataclass
class Scene:
    """Objects (name → ontology class and start position) and per-hand scripts."""

    objects: dict[str, tuple[str, tuple[float, float, float]]]
    scripts: dict[str, list[Phase]]
    robot: bool = False


@dataclass(frozen=True)
class Subject:
    """How one person moves: speed factor, reach shape (time warp), arc height."""

    name: str
    speed: float
    warp: float
    arc: float


SUBJECTS = (Subject("s1", 1.0, 1.0, 0.05), Subject("s2", 0.85, 0.8, 0.08),
            Subject("s3", 1.2, 1.25, 0.03))


def _sandwich(style: str) -> Scene:
    objects = {"bread_1": ("semrob:Bread", (0.0, 0.05, 0.03)),
               "knife_1": ("semrob:Knife", (0.3, 0.1, 0.01)),
               "plate_1": ("semrob:Plate", (-0.25, 0.2, 0.01))}
    hold = Phase("hold", 5.0, "bread_1")
    right = [Phase("idle", 1.0), Phase("reach", 1.2, "knife_1"), Phase("take", 0.6, "knife_1"),
             Phase("carry", 1.2, "bread_1", to=(0.04, 0.05, 0.06))]
    if style == "presliced":
        # Spreading acts on a slice, cutting on the loaf: by state alone (a knife at work on
        # bread) the two are one, and the slice's class is what tells them apart.
        objects["bread_1"] = ("semrob:BreadSlice", objects["bread_1"][1])
        objects["jam_1"] = ("semrob:Jam", (0.2, 0.3, 0.03))
        right += [Phase("tool", 3.0, "bread_1", label="Spread", stroke="saw")]
    elif style == "rolling":
        right += [Phase("tool", 3.0, "bread_1", label="Cut", stroke="circle")]
    else:
        right += [Phase("tool", 3.0, "bread_1", label="Cut", stroke="saw")]
    right += [Phase("carry", 1.2, to=(0.3, 0.1, 0.01)), Phase("release", 0.8),
              Phase("idle", 1.0)]
    left = [Phase("idle", 0.6), Phase("reach", 1.4, "bread_1"), Phase("take", 0.8, "bread_1"),
            hold, Phase("carry", 1.4, to=(-0.25, 0.2, 0.03)), Phase("release", 0.8),
            Phase("idle", 1.0)]
    return Scene(objects, {"left_hand": left, "right_hand": right})


def _pancake(style: str) -> Scene:
    objects = {"dough_1": ("semrob:Bottle", (0.3, 0.15, 0.08)),
               "spatula_1": ("semrob:Spatula", (-0.3, 0.1, 0.01)),
               "maker_1": ("semrob:PancakeMaker", (0.0, 0.25, 0.02))}
    right = [Phase("idle", 0.8), Phase("reach", 1.2, "dough_1"), Phase("take", 0.6, "dough_1"),
             Phase("carry", 1.3, "maker_1", to=(0.04, 0.25, 0.05)),
             Phase("tool", 2.5, "maker_1", label="Pour", stroke="lift"),
             Phase("carry", 1.2, to=(0.3, 0.15, 0.08)), Phase("release", 0.8), Phase("idle", 4.5)]
    left = [Phase("idle", 7.5), Phase("reach", 1.2, "spatula_1"), Phase("take", 0.6, "spatula_1"),
            Phase("carry", 1.2, "maker_1", to=(-0.04, 0.25, 0.04)),
            Phase("tool", 2.0, "maker_1", label="Flip", stroke="lift"),
            Phase("carry", 1.2, to=(-0.3, 0.1, 0.01)), Phase("release", 0.8), Phase("idle", 1.0)]
    return Scene(objects, {"left_hand": left, "right_hand": right})


def _packing(style: str) -> Scene:
    objects = {"orange_1": ("semrob:Orange", (0.25, 0.1, 0.04)),
               "orange_2": ("semrob:Orange", (0.35, 0.25, 0.04)),
               "box_1": ("semrob:Box", (-0.2, 0.25, 0.05))}
    script = [Phase("idle", 1.0)]
    for i, orange in enumerate(("orange_1", "orange_2")):
        drop = (-0.2 + 0.05 * i, 0.25, 0.12)
        script += [Phase("reach", 1.6, orange), Phase("take", 0.8, orange),
                   Phase("carry", 1.8, "box_1", to=drop), Phase("release", 1.0),
                   Phase("idle", 0.8)]
    return Scene(objects, {"right_hand": script}, robot=True)


def _table_setting(style: str) -> Scene:
    # Cupboard things on each hand's own side, so the hands' paths never cross.
    objects = {"cup_1": ("semrob:Cup", (0.5, 0.4, 0.05)),
               "plate_1": ("semrob:Plate", (-0.5, 0.35, 0.01)),
               "spoon_1": ("semrob:Spoon", (0.55, 0.0, 0.01))}
    right = [Phase("idle", 0.8), Phase("reach", 1.5, "cup_1"), Phase("take", 0.6, "cup_1"),
             Phase("carry", 1.8, to=(0.1, 0.3, 0.05)), Phase("release", 0.8),
             Phase("reach", 1.4, "spoon_1"), Phase("take", 0.6, "spoon_1"),
             Phase("carry", 1.6, to=(0.2, 0.1, 0.01)), Phase("release", 0.8), Phase("idle", 1.0)]
    left = [Phase("idle", 1.6), Phase("reach", 1.6, "plate_1"), Phase("take", 0.6, "plate_1"),
            Phase("carry", 1.8, to=(-0.15, 0.25, 0.01)), Phase("release", 0.8), Phase("idle", 4.0)]
    return Scene(objects, {"left_hand": left, "right_hand": right})


KTH_COMBINATIONS = (("book", "Open", None), ("magazine", "Open", None), ("box", "Open", None),
                    ("book", "Hammer", None), ("hammer", "Hammer", None),
                    ("pitcher", "Pour", "box"), ("pitcher", "Pour", "cup"))
KTH_CLASSES = {"book": "semrob:Book", "magazine": "semrob:Magazine", "box": "semrob:Box",
               "hammer": "semrob:HammerTool", "pitcher": "semrob:Pitcher", "cup": "semrob:Cup"}


def _kth(style: str) -> Scene:
    index = int(style) % len(KTH_COMBINATIONS) if style.isdigit() else 0
    obj, action, into = KTH_COMBINATIONS[index]
    objects = {f"{obj}_1": (KTH_CLASSES[obj], (0.2, 0.15, 0.03))}
    target = f"{obj}_1"
    if into is not None:
        objects[f"{into}_1"] = (KTH_CLASSES[into], (-0.1, 0.25, 0.05))
        target = f"{into}_1"
    elif action == "Hammer":
        objects["nail_1"] = ("semrob:Something", (-0.1, 0.25, 0.01))
        target = "nail_1"
    # KTH clips are short single actions: a still start and end around one long action.
    script = [Phase("idle", 1.2), Phase("reach", 1.3, f"{obj}_1"), Phase("take", 0.6, f"{obj}_1")]
    if action == "Open":
        script += [Phase("tool", 3.0, f"{obj}_1", label="Open", stroke="lift")]
    else:
        script += [Phase("carry", 1.3, target, to=(-0.08, 0.25, 0.09)),
                   Phase("tool", 3.0, target, label=action,
                         stroke="lift" if action == "Pour" else "saw")]
    script += [Phase("carry", 1.2, to=(0.2, 0.15, 0.03)), Phase("release", 0.8),
               Phase("idle", 1.2)]
    return Scene(objects, {"right_hand": script})


OBJECT_PAIRS = (("teapot", "semrob:Teapot", "cup", "semrob:Cup", "Pour"),
                ("pencil", "semrob:Pencil", "pencilcase", "semrob:PencilCase", "Insert"),
                ("bottlecap", "semrob:BottleCap", "bottle", "semrob:Bottle", "Screw"),
                ("cd", "semrob:CD", "cdcase", "semrob:CDCase", "Insert"),
                ("spoon", "semrob:Spoon", "cup", "semrob:Cup", "Stir"))


def _object_pairs(style: str) -> Scene:
    index = int(style) % len(OBJECT_PAIRS) if style.isdigit() else 0
    first, first_class, second, second_class, action = OBJECT_PAIRS[index]
    objects = {f"{first}_1": (first_class, (0.25, 0.1, 0.03)),
               f"{second}_1": (second_class, (-0.1, 0.25, 0.04))}
    script = [Phase("idle", 1.2), Phase("reach", 1.3, f"{first}_1"),
              Phase("take", 0.6, f"{first}_1"),
              Phase("carry", 1.4, f"{second}_1", to=(-0.07, 0.25, 0.09)),
              Phase("tool", 3.0, f"{second}_1", label=action,
                    stroke="circle" if action in ("Stir", "Screw") else "lift"),
              Phase("carry", 1.2, to=(0.25, 0.1, 0.03)), Phase("release", 0.8),
              Phase("idle", 1.2)]
    return Scene(objects, {"right_hand": script})


SCENARIOS: dict[str, Callable[[str], Scene]] = {
    "sandwich": _sandwich, "pancake": _pancake, "packing": _packing,
    "table-setting": _table_setting, "kth": _kth, "object-pairs": _object_pairs}
STYLES = {"sandwich": ("common", "rolling", "presliced"), "pancake": ("common",),
          "packing": ("common",), "table-setting": ("common",),
          "kth": tuple(str(i) for i in range(len(KTH_COMBINATIONS))),
          "object-pairs": tuple(str(i) for i in range(len(OBJECT_PAIRS)))}


# ================================================================================================
# Kinematics
# ================================================================================================
@dataclass
class Played:
    """A scene played out: true positions per entity and per-hand activity segments."""

    times: np.ndarray
    positions: dict[str, np.ndarray]  # entity → (n, 3), noise-free
    segments: dict[str, list[tuple[float, float, str]]]  # hand → (start, end, activity)
    held: dict[str, np.ndarray] = field(default_factory=dict)  # object → (n,) holding hand or ""


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def play(scene: Scene, subject: Subject, *, speed: float = 1.0, mirror: bool = False) -> Played:
    """Play every hand's script; ``mirror`` swaps hands and sides (a left-handed subject)."""
    factor = subject.speed * speed
    scripts = scene.scripts
    if mirror:
        scripts = {("left_hand" if h == "right_hand" else "right_hand"): p
                   for h, p in scripts.items()}
    sign = -1.0 if mirror else 1.0

    def place(p):
        return np.array([sign * p[0], p[1], p[2]])

    total = max(sum(p.duration for p in phases) for phases in scripts.values()) * factor
    n = int(np.ceil(total * RATE)) + 1
    times = np.arange(n) / RATE
    objects = {name: np.tile(place(pos), (n, 1)) for name, (_, pos) in scene.objects.items()}
    positions: dict[str, np.ndarray] = {}
    segments: dict[str, list[tuple[float, float, str]]] = {}
    held = {name: np.full(n, "", dtype=object) for name in scene.objects}
    # Hands play in a fixed order so a carried object's path is known before another hand
    # reaches for it.
    for hand in sorted(scripts):
        start = REST[hand] * np.array([1.0, 1.0, 1.0])
        grasp = GRASP_OFFSETS[hand]
        hand_pos = np.tile(start, (n, 1))
        current = start.copy()
        carrying: str | None = None
        t_index = 0
        segs = []
        for phase in scripts[hand]:
            steps = max(1, int(round(phase.duration * factor * RATE)))
            stop = min(n, t_index + steps)
            span = np.arange(stop - t_index)
            s = (span + 1) / steps
            if phase.kind in ("reach", "carry", "release"):
                if phase.kind == "reach":
                    goal = objects[phase.target][t_index] + grasp
                elif phase.kind == "carry":
                    goal = place(phase.to) + grasp
                else:
                    goal = current + np.array([0.0, -0.12, 0.2])
                warped = _min_jerk(s ** subject.warp)
                path = current + np.outer(warped, goal - current)
                path[:, 2] += subject.arc * np.sin(np.pi * warped) * (phase.kind != "release")
                hand_pos[t_index:stop] = path
            elif phase.kind == "tool":
                omega = 2 * np.pi * 1.4
                tt = span / RATE
                if phase.stroke == "circle":
                    # Small enough that the stroke never leaves the work piece's reach.
                    offset = np.column_stack([0.025 * np.sin(omega * tt), 0 * tt,
                                              0.025 * (1 - np.cos(omega * tt))])
                elif phase.stroke == "lift":
                    slow = omega * 0.75
                    # Slow, but well above the speed threshold all the way round.
                    # and small enough to stay within reach of the pan all the way round.
                    offset = np.column_stack([0.03 * np.sin(slow * tt),
                                              0.02 * np.sin(2 * slow * tt),
                                              0.02 * (1 - np.cos(slow * tt))])
                else:
                    offset = np.column_stack([0.03 * np.sin(omega * tt),
                                              0.02 * np.sin(2 * omega * tt), 0 * tt])
                hand_pos[t_index:stop] = current + offset
            else:
                hand_pos[t_index:stop] = current
            if phase.kind == "take":
                carrying = phase.target
            if phase.kind == "release":
                carrying = None
            if carrying is not None:
                objects[carrying][t_index:] = hand_pos[t_index:stop][-1] - grasp
                objects[carrying][t_index:stop] = hand_pos[t_index:stop] - grasp
                held[carrying][t_index:stop] = hand
            current = hand_pos[stop - 1].copy()
            segs.append((times[t_index], times[stop - 1] + 1 / RATE, phase.activity))
            t_index = stop
        hand_pos[t_index:] = current
        if t_index < n:
            segs.append((times[t_index], times[-1] + 1 / RATE, "Idle"))
        positions[hand] = hand_pos
        segments[hand] = segs
    positions.update(objects)
    return Played(times=times, positions=positions, segments=segments, held=held)


def truth_states(played: Played, scene: Scene, config: DetectorConfig | None = None
                 ) -> dict[str, list[tuple[str, str, str]]]:
    """The detector's definitions on the noise-free kinematics, per hand and frame."""
    detector = AtomicPropertyDetector(config, zero_phase=True, smoothing=False)
    names = list(scene.objects)
    tools = np.array([scene.objects[o][0] in TOOLS for o in names])
    out = {}
    for hand in sorted(played.segments):
        objects = np.stack([played.positions[o] for o in names], axis=1)
        frames = Frames(played.times, played.positions[hand], objects, names, tools)
        states = detector.detect(frames)
        out[hand] = [states.names(i) for i in range(len(states))]
    return out


# ================================================================================================
# Writing a demonstration
# ================================================================================================
@dataclass(frozen=True)
class Variation:
    """One demonstration's variation: subject, speed, style, handedness, noise."""

    subject: Subject
    speed: str = "normal"  # normal | fast
    style: str = "common"
    handedness: str = "right"
    noise: float = 0.005  # metres, standard deviation per axis

    def to_json(self) -> dict:
        """The manifest's ``variation`` entry."""
        return {"subject": self.subject.name, "speed": self.speed, "style": self.style,
                "handedness": self.handedness, "noise_m": self.noise}


def generate(scenario: str, out: Path | str, *, seed: int = 1, variation: Variation | None = None,
             name: str | None = None, video: bool = False) -> Path:
    """Write one seeded demonstration of a scenario to ``out`` and return its folder.

    With ``video``, the scene is also rendered top-down as ``video.avi`` (30 fps, 640×480)
    with its colour configuration ``video.json`` and the truth of what it shows
    (``truth/video_states.csv``: the definitions on the drawn, flat positions).
    """
    if scenario not in SCENARIOS:
        raise ValidationError(f"unknown scenario {scenario!r}; known: {', '.join(SCENARIOS)}",
                              where="scenario")
    variation = variation or Variation(SUBJECTS[0])
    if variation.style not in STYLES[scenario]:
        raise ValidationError(f"scenario {scenario} has no style {variation.style!r}; known: "
                              + ", ".join(STYLES[scenario]), where="style")
    rng = np.random.default_rng(seed)
    scene = SCENARIOS[scenario](variation.style)
    played = play(scene, variation.subject, speed=0.65 if variation.speed == "fast" else 1.0,
                  mirror=variation.handedness == "left")
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    hands = sorted(played.segments)
    sensors = _write_sensors(root, scene, played, hands, variation, rng)
    manifest = {"scenario": scenario, "name": name or root.name, "seed": seed,
                "variation": variation.to_json(), "hands": hands,
                "objects": {o: c for o, (c, _) in scene.objects.items()}, "sensors": sensors,
                "truth_rate_hz": RATE}
    fmt.write_manifest(root, manifest)
    truth = fmt.Truth(times=played.times, states=truth_states(played, scene),
                      activities={"annotator1": _segments(played),
                                  "annotator2": _segments(played, rng, jitter=0.15)})
    fmt.write_truth(root, truth)
    if scenario == "table-setting":
        write_tum_kitchen(root / "tum", played, rng, noise=variation.noise)
    if video:
        render(root, scene, played)
        manifest["video"] = {"file": "video.avi", "config": "video.json"}
        fmt.write_manifest(root, manifest)
    return root


# ================================================================================================
# The TUM Kitchen format (table setting)
# ================================================================================================
# KnowRob's spellings, as the TUM Kitchen labels use them (both TakingSomething spellings occur).
TUM_LABELS = {"Reach": "Reaching", "Take": ("TakingSomething", "TakingSomeThing"),
              "PutSomethingSomewhere": "CarryingWhileLocomoting",
              "Release": "ReleasingGraspOfSomething", "Idle": "IdleMotion"}
TUM_PARTS = {"left_hand": "HAL", "right_hand": "HAR"}


def write_tum_kitchen(folder: Path, played: Played, rng: np.random.Generator, *,
                      noise: float) -> Path:
    """``poses.csv`` (hands and the trunk, millimetres) and ``labels.csv`` of a played scene."""
    from semrob.datasets import tum_kitchen as tum
    folder.mkdir(parents=True, exist_ok=True)
    n = len(played.times)
    trunk = np.tile([0.0, -0.45, 1.0], (n, 1))  # the trunk stands before the table
    parts = ["BEC"] + [TUM_PARTS[h] for h in sorted(played.segments)]
    positions = np.stack([trunk] + [played.positions[h] for h in sorted(played.segments)], axis=1)
    positions = positions + rng.normal(0.0, noise, positions.shape)
    instances = np.arange(n, dtype=np.int64)
    tum.write_poses(tum.Poses(instances, played.times.copy(), parts, positions), folder /
                    tum.POSES_FILE)
    columns = {"trunk": ["IdleMotion"] * n}
    for hand, column in (("left_hand", "lefthand"), ("right_hand", "righthand")):
        labels = ["IdleMotion"] * n
        alternate = 0
        for start, end, activity in played.segments.get(hand, []):
            spelling = TUM_LABELS.get(activity, activity)
            if isinstance(spelling, tuple):
                spelling, alternate = spelling[alternate % 2], alternate + 1
            first, stop = (int(i) for i in np.searchsorted(played.times, [start, end - 1e-9]))
            stop = min(stop + 1, n)
            labels[first:stop] = [spelling] * (stop - first)
        columns[column] = labels
    tum.write_labels(tum.labels_from_raw(instances, columns), folder / tum.LABELS_FILE)
    return folder


# ================================================================================================
# Rendering a demonstration as video
# ================================================================================================
VIDEO_FPS = 30.0
VIDEO_SIZE = (640, 480)
METRES_PER_PIXEL = 0.002
VIDEO_ORIGIN = (-0.64, -0.45)  # table point at the bottom-left pixel
VIDEO_COLOURS = ("yellow", "blue", "green", "purple", "cyan", "red")


def _class_label(name: str) -> str:
    return name.rsplit("_", 1)[0]


def render(root: Path, scene: Scene, played: Played) -> Path:
    """Draw the scene top-down (objects as discs, hands in skin colour) and write its config."""
    from semrob.perception import video as vid
    times = np.arange(0.0, played.times[-1], 1.0 / VIDEO_FPS)
    labels = sorted({_class_label(o) for o in scene.objects})
    if len(labels) > len(VIDEO_COLOURS):
        raise ValidationError(f"{len(labels)} object classes, only {len(VIDEO_COLOURS)} colours",
                              where="render")
    colour_of = {label: vid.PALETTE[c] for label, c in zip(labels, VIDEO_COLOURS)}

    def pixels(entity: str) -> np.ndarray:
        xyz = played.positions[entity]
        x = np.interp(times, played.times, xyz[:, 0])
        y = np.interp(times, played.times, xyz[:, 1])
        return np.column_stack([(x - VIDEO_ORIGIN[0]) / METRES_PER_PIXEL,
                                (VIDEO_SIZE[1] - 1) - (y - VIDEO_ORIGIN[1]) / METRES_PER_PIXEL])

    # Tools are drawn small, so a knife at work covers little of the bread it cuts.
    entities = [vid.RenderEntity(o, "object", colour_of[_class_label(o)][1],
                                 9 if scene.objects[o][0] in TOOLS else 20, pixels(o))
                for o in scene.objects]
    entities += [vid.RenderEntity(h, "hand", vid.SKIN_BGR, 12, pixels(h))
                 for h in sorted(played.segments)]
    vid.render_video(root / "video.avi", entities=entities, size=VIDEO_SIZE, fps=VIDEO_FPS)
    counts = {}
    for o in scene.objects:
        counts[_class_label(o)] = counts.get(_class_label(o), 0) + 1
    config = vid.VideoConfig(objects={label: colour_of[label][0] for label in labels},
                             counts=counts, hands=len(played.segments),
                             metres_per_pixel=METRES_PER_PIXEL)
    (root / "video.json").write_text(json.dumps(config.to_json(), indent=2) + "\n",
                                     encoding="utf-8")
    # What the video shows is flat: truth on the drawn positions (metres from the bottom-left).
    flat = {}
    for entity in played.positions:
        px = pixels(entity)
        flat[entity] = np.column_stack([px[:, 0] * METRES_PER_PIXEL,
                                        ((VIDEO_SIZE[1] - 1) - px[:, 1]) * METRES_PER_PIXEL,
                                        np.zeros(len(times))])
    shown = Played(times=times, positions=flat, segments=played.segments, held=played.held)
    states = truth_states(shown, scene)
    with (root / fmt.TRUTH_DIR / "video_states.csv").open("w", encoding="utf-8") as fh:
        fh.write("time,hand,motion,acted_on,in_hand\n")
        for hand, rows in states.items():
            for t, (m, oa, oh) in zip(times, rows):
                fh.write(f"{t:.6g},{hand},{m},{oa},{oh}\n")
    return root / "video.avi"


def _segments(played: Played, rng: np.random.Generator | None = None, jitter: float = 0.0):
    rows = []
    for hand, segs in played.segments.items():
        bounds = [s for s, _, _ in segs[1:]]
        if rng is not None and jitter:
            # A second annotator moves each boundary, but never past 40% of a neighbour.
            moved = []
            for i, b in enumerate(bounds):
                before = segs[i][1] - segs[i][0]
                after = segs[i + 1][1] - segs[i + 1][0]
                limit = min(jitter, 0.4 * before, 0.4 * after)
                moved.append(b + rng.uniform(-limit, limit))
            bounds = moved
        starts = [segs[0][0]] + bounds
        ends = bounds + [segs[-1][1]]
        for (_, _, activity), start, end in zip(segs, starts, ends):
            if end > start:
                rows.append((hand, start, end, activity))
    return rows


def _write_sensors(root: Path, scene: Scene, played: Played, hands: list[str],
                   variation: Variation, rng: np.random.Generator) -> list[dict]:
    n = len(played.times)
    noisy = {e: p + rng.normal(0.0, variation.noise, p.shape) for e, p in played.positions.items()}
    for entity in noisy:
        for _ in range(2):  # short dropouts, bridged by interpolation
            start = int(rng.integers(50, max(51, n - 60)))
            noisy[entity][start:start + int(rng.integers(4, 12))] = np.nan
    if not scene.robot:
        columns = {"time": played.times}
        for entity, values in noisy.items():
            for d, axis in enumerate(fmt.AXES):
                columns[f"{entity}_{axis}"] = values[:, d]
        fmt.write_table(root / "mocap.csv", columns)
        return [{"name": "mocap", "file": "mocap.csv", "kind": "positions", "rate_hz": RATE,
                 "clock_offset_s": 0.0}]
    # A robot: the end effector from joint data at 100 Hz; a camera at 30 Hz that cannot see
    # an object inside the gripper and drops out once; palm skin at 100 Hz on its own clock.
    effector = {"time": played.times}
    for hand in hands:
        for d, axis in enumerate(fmt.AXES):
            effector[f"{hand}_{axis}"] = noisy[hand][:, d]
    fmt.write_table(root / "effector.csv", effector)
    camera_offset, skin_offset = 0.05, -0.02
    idx = np.unique(np.round(np.arange(0, n, RATE / 30.0)).astype(int))  # 30 Hz frames
    camera = {"time": played.times[idx] - camera_offset}
    dropout = slice(len(idx) // 2, len(idx) // 2 + 12)  # 0.4 s without a picture
    cover = int(0.1 * RATE)  # the closing fingers hide the object a moment after the grasp
    for name in scene.objects:
        values = noisy[name][idx].copy()
        held = played.held[name] != ""
        hidden = held & np.concatenate([np.zeros(cover, bool), held[:-cover]])
        values[hidden[idx]] = np.nan  # hidden in the gripper
        values[dropout] = np.nan
        for d, axis in enumerate(fmt.AXES):
            camera[f"{name}_{axis}"] = values[:, d]
    fmt.write_table(root / "camera.csv", camera)
    skin = {"time": played.times - skin_offset}
    for hand in hands:
        holding = np.zeros(n, dtype=bool)
        for name in scene.objects:
            holding |= played.held[name] == hand
        nearest = np.min([np.linalg.norm(played.positions[hand] - played.positions[o], axis=1)
                          for o in scene.objects], axis=0)
        proximity = np.clip(1.0 - nearest / 0.1, 0.0, 1.0)  # rises as the palm nears an object
        force = np.where(holding, 0.85, 0.02)
        skin[f"{hand}_proximity"] = np.clip(proximity + rng.normal(0, 0.03, n), 0, 1)
        skin[f"{hand}_force"] = np.clip(force + rng.normal(0, 0.05, n), 0, 1)
    fmt.write_table(root / "skin.csv", skin)
    return [{"name": "effector", "file": "effector.csv", "kind": "positions", "rate_hz": RATE,
             "clock_offset_s": 0.0},
            {"name": "camera", "file": "camera.csv", "kind": "positions", "rate_hz": 30.0,
             "clock_offset_s": camera_offset},
            {"name": "skin", "file": "skin.csv", "kind": "skin", "rate_hz": RATE,
             "clock_offset_s": skin_offset}]


def variations(scenario: str) -> list[tuple[str, Variation]]:
    """The standard set of variations generated for a scenario (name, variation)."""
    out = []
    first = STYLES[scenario][0]
    for subject in SUBJECTS:
        out.append((f"{subject.name}-normal", Variation(subject, style=first)))
    if scenario in ("sandwich", "pancake"):
        out.append(("s1-fast", Variation(SUBJECTS[0], speed="fast")))
        out.append(("s2-left", Variation(SUBJECTS[1], handedness="left")))
    for style in STYLES[scenario][1:]:
        out.append((f"s1-{style}", Variation(SUBJECTS[0], style=style)))
    return out


def check_target(folder: Path | str, scenario: str) -> None:
    """Raise ValidationError unless a scenario's demonstration may be written to ``folder``:
    new, empty, or holding a demonstration of the same scenario (regenerated in place).

    Variations share names across scenarios (s1-normal), so another scenario's demonstration,
    or a folder of anything else, is never written over.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValidationError("is a file, not a demonstration folder", where=str(folder))
    if not folder.is_dir() or not any(folder.iterdir()):
        return
    try:
        held = json.loads((folder / fmt.MANIFEST).read_text(encoding="utf-8")).get("scenario")
    except (OSError, ValueError, AttributeError):
        held = None
    if held != scenario:
        what = (f"a {held} demonstration" if isinstance(held, str) else
                "files that are not a demonstration")
        raise ValidationError(f"holds {what}; generating {scenario} here would write over it "
                              "(choose another folder)", where=str(folder))


def generate_set(scenario: str, out: Path | str, *, seed: int = 1) -> list[Path]:
    """Every standard variation of a scenario, each in its own folder under ``out`` (every
    folder checked by :func:`check_target` before the first is written)."""
    for name, _ in variations(scenario):
        check_target(Path(out) / name, scenario)
    folders = []
    for i, (name, variation) in enumerate(variations(scenario)):
        folders.append(generate(scenario, Path(out) / name, seed=seed * 1000 + i,
                                variation=variation, name=name))
    return folders


__all__ = ["SCENARIOS", "Variation", "Subject", "check_target", "generate", "generate_set",
           "play", "truth_states", "variations"]
