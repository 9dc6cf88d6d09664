"""Colour-blob tracking of objects and skin-colour tracking of hands: a video file to pixel tracks.

The perception of Ramirez-Amaro et al. (method §1) and of Sun et al. (§3) is colour based:
each object class has a colour, the hands are skin coloured, and what the reasoning needs is
where every hand and object is in every frame, with the same name from start to end. This module
does that and nothing more; speeds, distances and the symbolic states are computed downstream
from the tracks (:func:`pixels_to_metres` puts them in metres on the table plane).

Per frame: one HSV conversion, one ``cv2.inRange`` per colour, a morphological opening that drops
specks and the thin rims of blended colour that JPEG compression leaves around every edge, and
``cv2.connectedComponentsWithStats`` over the box around the mask's set pixels. The largest
``counts[class]`` blobs of each class (the largest ``hands`` skin blobs) are matched to that
class's tracks by minimum total distance (``scipy.optimize.linear_sum_assignment``), each pair
gated: a blob farther from a track's last position than ``max_jump`` pixels per frame elapsed since
the track was last seen is never given to it. Matching is within a class only, so a hand that holds
(and hides part of) an object cannot take the object's identity, and the gate keeps two hands, or
two objects of one class, from trading names when their blobs touch and part again. A position is
the centroid of the *visible* part of a blob: an object partly covered by the hand holding it reads
a little off its centre.

Names: ``<class>_<k>`` for objects, k from 1 in order of first appearance (left to right within
a frame); every configured name is in the result, all NaN if never seen. New identities are made
only until a class has its count, so a track that loses its object (out of frame, hidden) keeps
its name and takes the next blob within its widened gate. Hands are ``left_hand`` (smaller x in
the first frame both are seen) and ``right_hand``; a single configured hand is ``right_hand``.

For speed the frame is reduced by ``downscale`` (nearest neighbour, so no colour is blended)
before any colour work; centroids and areas are scaled back to full-resolution pixels.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

# FFmpeg writes its own complaints about a corrupt file to stderr, past semrob's one line;
# quiet (-8) unless the user asks otherwise. Read when OpenCV first opens a video.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

import cv2  # noqa: E402 - after the setting above
import numpy as np
from scipy.optimize import linear_sum_assignment

from semrob.errors import DatasetError

HAND = "hand"
LEFT_HAND = "left_hand"
RIGHT_HAND = "right_hand"
DEFAULT_FPS = 30.0  # when the container does not say
HAND_ASPECT = 1.3  # rendered hands are ellipses this much taller than wide

# Cost of a gated-out pair: larger than any sum of real distances, so the assignment first
# maximises the number of admissible pairs and only then minimises their total distance.
_FORBIDDEN = 1e9


@dataclass(frozen=True)
class ColourRange:
    """An inclusive box in OpenCV HSV (H 0–179, S and V 0–255); lower H > upper H wraps past 179."""

    lower: tuple[int, int, int]
    upper: tuple[int, int, int]

    def __post_init__(self) -> None:
        for name in ("lower", "upper"):
            value = getattr(self, name)
            if not (isinstance(value, (tuple, list)) and len(value) == 3 and all(
                    isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in value)):
                raise DatasetError(f"ColourRange.{name} must be three integers, got {value!r}",
                                   where="ColourRange")
            h, s, v = (int(c) for c in value)
            if not (0 <= h <= 179 and 0 <= s <= 255 and 0 <= v <= 255):
                raise DatasetError(f"ColourRange.{name} {(h, s, v)} is outside H 0-179, S/V 0-255",
                                   where="ColourRange")
            object.__setattr__(self, name, (h, s, v))
        if self.lower[1] > self.upper[1] or self.lower[2] > self.upper[2]:
            raise DatasetError(f"ColourRange lower {self.lower} exceeds upper {self.upper} "
                               "in S or V", where="ColourRange")

    @property
    def wraps(self) -> bool:
        """True when the hue range runs past 179 back to 0 (reds)."""
        return self.lower[0] > self.upper[0]

    def mask(self, hsv: np.ndarray) -> np.ndarray:
        """The uint8 mask (255 inside) of an HSV image's pixels in the range."""
        lo, hi = self.lower, self.upper
        if not self.wraps:
            return cv2.inRange(hsv, lo, hi)
        return cv2.bitwise_or(cv2.inRange(hsv, lo, (179, hi[1], hi[2])),
                              cv2.inRange(hsv, (0, lo[1], lo[2]), hi))

    def to_json(self) -> dict:
        """``{"lower": [h, s, v], "upper": [h, s, v]}``."""
        return {"lower": list(self.lower), "upper": list(self.upper)}


DEFAULT_SKIN = ColourRange((4, 40, 60), (24, 170, 255))
SKIN_BGR: tuple[int, int, int] = (150, 185, 230)  # HSV (13, 89, 230), well inside DEFAULT_SKIN

# Object colours for rendered scenes: a BGR colour to draw and an HSV range that finds it after
# MJPG compression but finds neither SKIN_BGR nor a light grey background (and DEFAULT_SKIN finds
# none of them). Hues sit at least ~15 apart, saturation >= 110 keeps the pale rims out, and no
# entry shares the skin's hues (orange would: its pale rim on a grey background reads as skin).
PALETTE: dict[str, tuple[ColourRange, tuple[int, int, int]]] = {
    "red": (ColourRange((170, 110, 60), (6, 255, 255)), (40, 30, 210)),  # HSV (178, 219, 210)
    "yellow": (ColourRange((25, 110, 60), (36, 255, 255)), (0, 220, 230)),  # (29, 255, 230)
    "green": (ColourRange((48, 110, 50), (72, 255, 255)), (40, 180, 40)),  # (60, 198, 180)
    "cyan": (ColourRange((82, 110, 60), (98, 255, 255)), (200, 200, 0)),  # (90, 255, 200)
    "blue": (ColourRange((104, 110, 60), (124, 255, 255)), (200, 60, 20)),  # (113, 229, 200)
    "purple": (ColourRange((134, 110, 50), (154, 255, 255)), (160, 30, 130)),  # (143, 207, 160)
}


@dataclass
class VideoConfig:
    """What to track: a colour per object class, how many of each, the hands, and the gates."""

    objects: dict[str, ColourRange]
    counts: dict[str, int] = field(default_factory=dict)  # a class left out counts 1
    skin: ColourRange = DEFAULT_SKIN
    hands: int = 2
    min_area: int = 30  # full-resolution pixels
    max_jump: float = 80.0  # pixels per frame elapsed since a track was last seen
    metres_per_pixel: float = 0.002
    downscale: int = 2  # colour work on a frame reduced this many times per side (1 = full size)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self, where: str | None = None) -> None:
        """Raise :class:`DatasetError` naming the first unusable field."""
        if not isinstance(self.objects, dict):
            raise DatasetError("'objects' must map class labels to colour ranges", where=where)
        for label, colour in self.objects.items():
            if not isinstance(label, str) or not label or label == HAND:
                raise DatasetError(f"'objects': bad class label {label!r} ('hand' is reserved)",
                                   where=where)
            if not isinstance(colour, ColourRange):
                raise DatasetError(f"'objects.{label}' is not a ColourRange", where=where)
        for label, count in self.counts.items():
            if label not in self.objects:
                raise DatasetError(f"'counts.{label}': no such object class", where=where)
            if isinstance(count, bool) or not isinstance(count, int) or count < 0:
                raise DatasetError(f"'counts.{label}' must be a non-negative integer", where=where)
        if not isinstance(self.skin, ColourRange):
            raise DatasetError("'skin' is not a ColourRange", where=where)
        if isinstance(self.hands, bool) or self.hands not in (0, 1, 2):
            raise DatasetError("'hands' must be 0, 1 or 2", where=where)
        if not self.objects and not self.hands:
            raise DatasetError("nothing to track: no 'objects' and 'hands' is 0", where=where)
        for name, low in (("min_area", 0), ("downscale", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise DatasetError(f"'{name}' must be an integer >= {low}", where=where)
        for name in ("max_jump", "metres_per_pixel"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 \
                    or not math.isfinite(value):
                raise DatasetError(f"'{name}' must be a positive number", where=where)

    def count(self, label: str) -> int:
        """How many objects of class ``label`` to track."""
        return self.counts.get(label, 1)

    def to_json(self) -> dict:
        """A JSON-ready dict that :meth:`from_json` reads back."""
        return {"objects": {k: v.to_json() for k, v in self.objects.items()},
                "counts": dict(self.counts),
                "skin": self.skin.to_json(), "hands": self.hands, "min_area": self.min_area,
                "max_jump": self.max_jump, "metres_per_pixel": self.metres_per_pixel,
                "downscale": self.downscale}

    @classmethod
    def from_json(cls, data: dict, *, where: str | None = None) -> "VideoConfig":
        """A config from the dict :meth:`to_json` writes; a bad or missing key is a DatasetError."""
        if not isinstance(data, dict):
            raise DatasetError("a video config must be a JSON object", where=where)
        known = {"objects", "counts", "skin", "hands", "min_area", "max_jump",
                 "metres_per_pixel", "downscale"}
        for key in data:
            if key not in known:
                raise DatasetError(f"unknown key {key!r} (known: {', '.join(sorted(known))})",
                                   where=where)
        if "objects" not in data:
            raise DatasetError("missing key 'objects'", where=where)
        if not isinstance(data["objects"], dict):
            raise DatasetError("'objects' must be an object of class -> colour range", where=where)
        kwargs = {k: data[k] for k in known - {"objects", "counts", "skin"} if k in data}
        kwargs["objects"] = {label: _colour_from_json(value, f"objects.{label}", where)
                             for label, value in data["objects"].items()}
        if "skin" in data:
            kwargs["skin"] = _colour_from_json(data["skin"], "skin", where)
        counts = data.get("counts", {})
        if not isinstance(counts, dict):
            raise DatasetError("'counts' must be an object of class -> integer", where=where)
        kwargs["counts"] = dict(counts)
        if isinstance(kwargs.get("max_jump"), int) and not isinstance(kwargs["max_jump"], bool):
            kwargs["max_jump"] = float(kwargs["max_jump"])
        try:
            return cls(**kwargs)
        except DatasetError as error:  # validation does not know the file; say it
            raise DatasetError(error.message, where=where) from None


def _colour_from_json(value, key: str, where: str | None) -> ColourRange:
    if not isinstance(value, dict) or set(value) != {"lower", "upper"}:
        raise DatasetError(f"'{key}' must be an object with exactly 'lower' and 'upper'",
                           where=where)
    try:
        return ColourRange(tuple(value["lower"]), tuple(value["upper"]))
    except (DatasetError, TypeError) as error:
        message = error.message if isinstance(error, DatasetError) else str(error)
        raise DatasetError(f"'{key}': {message}", where=where) from None


def load_video_config(path: Path | str) -> VideoConfig:
    """Read a :class:`VideoConfig` from a JSON file (the format of :meth:`VideoConfig.to_json`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DatasetError("no such video config file", where=str(path)) from None
    except (OSError, UnicodeDecodeError) as error:
        raise DatasetError(f"cannot read video config: {error}", where=str(path)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise DatasetError(f"not JSON: {error.msg}", where=f"{path}:{error.lineno}") from None
    return VideoConfig.from_json(data, where=str(path))


@dataclass
class VideoTracks:
    """Per-frame pixel centroids of every tracked hand and object (NaN where not seen)."""

    fps: float
    times: np.ndarray  # (n,) seconds from the first frame
    positions: dict[str, np.ndarray]  # track name -> (n, 2) x right, y down, pixels
    classes: dict[str, str]  # track name -> class label; hands are "hand"
    size: tuple[int, int] | None = None  # frame (width, height), when known

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.times.shape[0])

    def seen(self, name: str) -> np.ndarray:
        """(n,) bool, the frames where track ``name`` was seen."""
        return ~np.isnan(self.positions[name][:, 0])


# --- detection -------------------------------------------------------------------------------
Blobs = tuple[np.ndarray, np.ndarray]  # (m, 2) centroids and (m,) areas, full-resolution pixels
Detector = Callable[[np.ndarray], dict[str, Blobs]]


def _largest_blobs(mask: np.ndarray, kernel: np.ndarray, keep: int, min_area: float,
                   scale: float) -> Blobs:
    # The opening removes specks and JPEG's blended rims, which are thin.
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
    # Labelling costs in proportion to the area it scans and most of a colour's mask is empty,
    # so it scans only the box around what is set (with the BBDT/Grana algorithm, which computes
    # the statistics about 3x faster than OpenCV's default here).
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0:
        return np.empty((0, 2)), np.empty(0)
    _, _, stats, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(
        mask[y:y + h, x:x + w], 8, cv2.CV_32S, cv2.CCL_GRANA)
    areas = stats[1:, cv2.CC_STAT_AREA].astype(np.float64) * (scale * scale)
    good = np.flatnonzero(areas >= min_area)
    if good.size > keep:
        good = good[np.argsort(-areas[good], kind="stable")[:keep]]
    return (centroids[1:][good] + (x, y)) * scale, areas[good]


def make_detector(config: VideoConfig) -> Detector:
    """The per-frame detector ``track_video`` uses: BGR frame -> class label -> blobs."""
    scale = config.downscale
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))
    ranges = [(label, colour, config.count(label)) for label, colour in config.objects.items()]
    if config.hands:
        ranges.append((HAND, config.skin, config.hands))

    def detect(frame: np.ndarray) -> dict[str, Blobs]:
        if scale > 1:
            h, w = frame.shape[:2]
            # Nearest neighbour keeps pixel (scale*i, scale*j): no blended colours appear, and a
            # small-frame coordinate times scale is a full-frame coordinate.
            frame = cv2.resize(frame, (w // scale, h // scale), interpolation=cv2.INTER_NEAREST)
        hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
        return {label: _largest_blobs(colour.mask(hsv), kernel, keep, config.min_area, scale)
                for label, colour, keep in ranges}

    return detect


# --- association -----------------------------------------------------------------------------
@dataclass
class _Track:
    order: int  # creation order within its class
    last: np.ndarray  # last seen position
    last_frame: int
    frames: list[int] = field(default_factory=list)
    points: list[np.ndarray] = field(default_factory=list)


class _ClassTracker:
    """Keeps up to ``capacity`` identities of one class across frames."""

    def __init__(self, capacity: int, max_jump: float) -> None:
        self.capacity, self.max_jump = capacity, max_jump
        self.tracks: list[_Track] = []

    def update(self, frame: int, centroids: np.ndarray) -> None:
        taken = np.zeros(len(centroids), dtype=bool)
        if self.tracks and len(centroids):
            last = np.array([t.last for t in self.tracks])
            dist = np.linalg.norm(last[:, None, :] - centroids[None, :, :], axis=2)
            gate = self.max_jump * np.array([frame - t.last_frame for t in self.tracks], float)
            allowed = dist <= gate[:, None]
            rows, cols = linear_sum_assignment(np.where(allowed, dist, _FORBIDDEN))
            for r, c in zip(rows, cols):
                if allowed[r, c]:
                    self._see(self.tracks[r], frame, centroids[c])
                    taken[c] = True
        free = np.flatnonzero(~taken)
        # New identities, left to right, only while the class has fewer than it should.
        for c in free[np.argsort(centroids[free, 0], kind="stable")] if free.size else ():
            if len(self.tracks) >= self.capacity:
                break
            track = _Track(len(self.tracks), centroids[c].copy(), frame)
            self.tracks.append(track)
            self._see(track, frame, centroids[c])

    @staticmethod
    def _see(track: _Track, frame: int, point: np.ndarray) -> None:
        track.last, track.last_frame = point.copy(), frame
        track.frames.append(frame)
        track.points.append(point)

    def series(self, n: int) -> list[np.ndarray]:
        """Each track's (n, 2) positions, NaN where unseen, in creation order."""
        out = []
        for track in self.tracks:
            xy = np.full((n, 2), np.nan)
            if track.frames:
                xy[np.asarray(track.frames)] = np.asarray(track.points)
            out.append(xy)
        return out


def _frames(path: Path) -> tuple[Iterator[np.ndarray], float, tuple[int, int]]:
    if not path.is_file():
        raise DatasetError("no such video file", where=str(path))
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        capture.release()
        raise DatasetError("cannot open the video (corrupt or not a video)", where=str(path))
    ok, first = capture.read()
    if not ok or first is None:
        capture.release()
        raise DatasetError("the video has no readable frame (empty or corrupt)", where=str(path))
    fps = capture.get(cv2.CAP_PROP_FPS)
    fps = float(fps) if fps and math.isfinite(fps) and fps > 0 else DEFAULT_FPS
    size = (int(first.shape[1]), int(first.shape[0]))

    def frames() -> Iterator[np.ndarray]:
        try:
            frame = first
            yield frame
            while True:
                ok, frame = capture.read(frame)  # decodes into the same buffer
                if not ok:
                    return
                yield frame
        finally:
            capture.release()

    return frames(), fps, size


def track_video(path: Path | str, config: VideoConfig, *,
                progress: Callable[[int], None] | None = None) -> VideoTracks:
    """Track ``config``'s objects and hands through a video; ``progress(frames_done)`` per frame."""
    return _track(Path(path), config, make_detector(config), progress)


def _track(path: Path, config: VideoConfig, detect: Detector,
           progress: Callable[[int], None] | None = None) -> VideoTracks:
    labels = list(config.objects) + ([HAND] if config.hands else [])
    trackers = {label: _ClassTracker(config.hands if label == HAND else config.count(label),
                                     config.max_jump) for label in labels}
    frames, fps, size = _frames(path)
    n = 0
    for frame in frames:
        blobs = detect(frame)
        for label in labels:
            trackers[label].update(n, blobs[label][0])
        n += 1
        if progress is not None:
            progress(n)
    positions: dict[str, np.ndarray] = {}
    classes: dict[str, str] = {}
    for label in config.objects:
        series = trackers[label].series(n)
        for k in range(config.count(label)):
            name = f"{label}_{k + 1}"
            positions[name] = series[k] if k < len(series) else np.full((n, 2), np.nan)
            classes[name] = label
    if config.hands:
        series = _pad(trackers[HAND].series(n), config.hands, n)
        for name, xy in zip(_hand_names(series, size[0]), series):
            positions[name], classes[name] = xy, HAND
    return VideoTracks(fps=fps, times=np.arange(n) / fps, positions=positions, classes=classes,
                       size=size)


def _pad(series: list[np.ndarray], count: int, n: int) -> list[np.ndarray]:
    return series + [np.full((n, 2), np.nan) for _ in range(count - len(series))]


def _hand_names(series: list[np.ndarray], width: int) -> list[str]:
    if len(series) == 1:
        return [RIGHT_HAND]
    a, b = _first_x(series[0]), _first_x(series[1])
    both = np.flatnonzero(~np.isnan(series[0][:, 0]) & ~np.isnan(series[1][:, 0]))
    if both.size:
        first_is_left = series[0][both[0], 0] <= series[1][both[0], 0]
    elif math.isinf(b):  # only one hand ever seen: its side of the frame names it
        first_is_left = a < width / 2
    else:  # never seen together: compare where each was first seen
        first_is_left = a <= b
    return [LEFT_HAND, RIGHT_HAND] if first_is_left else [RIGHT_HAND, LEFT_HAND]


def _first_x(xy: np.ndarray) -> float:
    seen = np.flatnonzero(~np.isnan(xy[:, 0]))
    return float(xy[seen[0], 0]) if seen.size else math.inf


# --- rendering -------------------------------------------------------------------------------
@dataclass
class RenderEntity:
    """One hand or object to draw: a colour, a radius and an (n, 2) pixel path."""

    name: str
    kind: Literal["hand", "object"]
    colour_bgr: tuple[int, int, int]
    radius: int
    positions: np.ndarray  # (n, 2) pixel centres; NaN rows are not drawn
    visible: np.ndarray | None = None  # (n,) bool; None = every frame


_SHIFT = 4  # sub-pixel bits for cv2 drawing, so paths are drawn where they are, not rounded


def render_video(path: Path | str, *, entities: list[RenderEntity],
                 size: tuple[int, int] = (640, 480), fps: float = 30.0,
                 background: tuple[int, int, int] = (235, 235, 235)) -> Path:
    """Draw entities (objects as discs, then hands as ellipses over them) into an MJPG .avi."""
    path = Path(path)
    if not entities:
        raise DatasetError("nothing to render", where=str(path))
    n = None
    for e in entities:
        positions = np.asarray(e.positions, dtype=float)
        if positions.ndim != 2 or positions.shape[1] != 2:
            raise DatasetError(f"entity {e.name!r}: positions must be (n, 2)", where=str(path))
        if n is None:
            n = positions.shape[0]
        if positions.shape[0] != n or (e.visible is not None and np.shape(e.visible) != (n,)):
            raise DatasetError(f"entity {e.name!r}: {positions.shape[0]} frames, expected {n}",
                               where=str(path))
        if e.kind not in ("hand", "object"):
            raise DatasetError(f"entity {e.name!r}: kind must be 'hand' or 'object'",
                               where=str(path))
    width, height = size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), float(fps),
                             (int(width), int(height)))
    if not writer.isOpened():
        raise DatasetError("cannot write an MJPG video here", where=str(path))
    # Objects first, hands last, so a hand holding an object hides part of it.
    ordered = sorted(entities, key=lambda e: e.kind == "hand")
    one = 1 << _SHIFT
    paths = [np.clip(np.asarray(e.positions, dtype=float), -1e4, 1e4) * one for e in ordered]
    shown = [np.ones(n, bool) if e.visible is None else np.asarray(e.visible, bool)
             for e in ordered]
    canvas = np.empty((int(height), int(width), 3), np.uint8)
    try:
        for i in range(n):
            canvas[:] = background
            for e, xy, vis in zip(ordered, paths, shown):
                if not vis[i] or np.isnan(xy[i]).any():
                    continue
                centre = (int(round(xy[i, 0])), int(round(xy[i, 1])))
                colour = tuple(int(c) for c in e.colour_bgr)
                if e.kind == "object":
                    cv2.circle(canvas, centre, int(e.radius) * one, colour, -1, cv2.LINE_8, _SHIFT)
                else:
                    axes = (int(e.radius) * one, int(round(e.radius * HAND_ASPECT)) * one)
                    cv2.ellipse(canvas, centre, axes, 0, 0, 360, colour, -1, cv2.LINE_8, _SHIFT)
            writer.write(canvas)
    finally:
        writer.release()
    return path


# --- units -----------------------------------------------------------------------------------
def pixels_to_metres(tracks: VideoTracks, metres_per_pixel: float, *,
                     flip_y: bool = True) -> dict[str, np.ndarray]:
    """Each track as (n, 3) metres on the table plane: x right, y up (``flip_y``), z = 0."""
    out = {}
    height = tracks.size[1] if tracks.size else None
    for name, xy in tracks.positions.items():
        xyz = np.zeros((xy.shape[0], 3))
        xyz[:, 0] = xy[:, 0] * metres_per_pixel
        if flip_y:
            # Origin at the bottom-left pixel when the frame height is known, else the top-left.
            base = (height - 1) if height else 0.0
            xyz[:, 1] = (base - xy[:, 1]) * metres_per_pixel
        else:
            xyz[:, 1] = xy[:, 1] * metres_per_pixel
        xyz[np.isnan(xy[:, 0]), 2] = np.nan
        out[name] = xyz
    return out
