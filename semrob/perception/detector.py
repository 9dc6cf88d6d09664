"""The atomic property detector: per hand and frame, the state (motion, acted-on, in-hand).

Method §1. Velocities and distances are smoothed by a second-order low-pass Butterworth
filter — zero-phase (``filtfilt``) offline, causal (``lfilter``) online. Then, per frame:

- ``motion`` is ``move`` when the filtered speed exceeds ``speed_threshold``, else ``not_move``,
  and ``tool_use`` when the hand moves holding a tool while acting on another object: one in
  reach that it has stopped approaching (the carry of a knife to the bread is not cutting);
- ``in_hand`` is the object within ``in_hand_distance`` of the hand that moves with it: it is
  taken once the distance has settled (changes by less than ``speed_threshold`` per second)
  and let go when the hand leaves it (the distance grows faster than ``release_speed``), so
  the last centimetres of a reach and the first of a release are not "holding"; with palm
  skin sensors, an object that was in hand and is no longer seen stays in hand while the mean
  of proximity and force stays above ``skin_threshold`` (occlusion by the hand);
- ``acted_on`` is the object the hand is moving towards. Within ``acted_on_distance`` it is the
  nearest object that the hand approached (distance falling faster than ``approach_speed``)
  while moving, and it stays acted on while it remains that close (a knife sawing at bread no
  longer approaches it) unless an empty hand moves away from it. Further away, for an empty
  hand (what it reaches for), it is the nearest object whose distance falls, relative to the
  hand's speed, by at least ``heading_cosine`` (the cosine between the hand's heading and the
  object's direction). Only a close object makes ``tool_use``;
- segments shorter than ``min_duration`` are merged: offline into the segment before; in the
  causal form a new state is only accepted once it has lasted ``min_duration`` (so the online
  form, :class:`OnlineDetector`, can give exactly what the causal offline form gives).

Frames where the hand's position is unknown get the state ``unknown``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.signal import butter, filtfilt, lfilter, lfilter_zi

from semrob.errors import ValidationError

NOT_MOVE, MOVE, TOOL_USE, UNKNOWN = 0, 1, 2, -1
MOTION_NAMES = {NOT_MOVE: "not_move", MOVE: "move", TOOL_USE: "tool_use", UNKNOWN: "unknown"}
NONE = -1  # no object


@dataclass(frozen=True)
class DetectorConfig:
    """Thresholds of the detector; the defaults are those of method §1."""

    # Butterworth cut-off, normalised by the Nyquist rate of the data. Under 5 mm of tracking
    # noise at 100 Hz, 5 Hz lets a hand held still "move" (noise alone exceeds 0.04 m/s); on the
    # stand-in sets 2.0, 2.5 and 3.0 Hz gave 93.9, 95.1 and 88.2% worst-case agreement.
    cutoff_hz: float = 2.5
    order: int = 2
    speed_threshold: float = 0.04  # m/s
    acted_on_distance: float = 0.15  # m (squared: 0.0225 m²)
    in_hand_distance: float = 0.05  # m: "distance ≈ 0" for a tracked object's centre
    approach_speed: float = 0.02  # m/s the distance must fall by to count as approaching
    # "Moving towards" an object further than acted_on_distance: within about 45° of the heading.
    # Above 1 it never holds, which gives the public implementation's close-only rule.
    heading_cosine: float = 0.7
    # An object in hand is let go when its distance grows faster than this: above the jitter
    # of a held object's distance during brisk tool strokes (0.04 m/s at 5 mm of noise).
    release_speed: float = 0.06  # m/s
    skin_threshold: float = 0.5  # mean of palm proximity and force, each in [0, 1]
    min_duration: float = 0.05  # s

    def checked(self, rate: float) -> "DetectorConfig":
        """Raise ValidationError unless the thresholds make sense at ``rate`` Hz."""
        if not rate > 0:
            raise ValidationError(f"rate must be positive, not {rate}", where="detector")
        for name in self.__dataclass_fields__:
            if not math.isfinite(getattr(self, name)):
                raise ValidationError(f"{name} must be a finite number", where=name)
        if self.order != int(self.order) or not 1 <= self.order <= 8:
            raise ValidationError(f"order must be a whole number from 1 to 8, not {self.order}",
                                  where="order")
        if not 0 <= self.skin_threshold <= 1:
            raise ValidationError("skin_threshold must lie in [0, 1] (the mean of proximity "
                                  "and force)", where="skin_threshold")
        if not 0 < self.cutoff_hz < rate / 2:
            raise ValidationError(f"cut-off {self.cutoff_hz:g} Hz must be positive and below "
                                  f"the Nyquist rate {rate / 2:g} Hz", where="cutoff_hz")
        for name in ("speed_threshold", "acted_on_distance", "in_hand_distance",
                     "approach_speed", "heading_cosine", "release_speed", "min_duration"):
            if not getattr(self, name) >= 0:  # NaN too
                raise ValidationError(f"{name} must be a number of at least 0, not "
                                      f"{getattr(self, name)!r}", where=name)
        if not self.heading_cosine <= 1:
            raise ValidationError(f"heading_cosine is a cosine: at most 1, not "
                                  f"{self.heading_cosine!r}", where="heading_cosine")
        if self.in_hand_distance >= self.acted_on_distance:
            raise ValidationError("in_hand_distance must be below acted_on_distance",
                                  where="in_hand_distance")
        return self

    def with_values(self, **values) -> "DetectorConfig":
        """A copy with some thresholds changed (unknown names refused)."""
        unknown = [k for k in values if k not in self.__dataclass_fields__]
        if unknown:
            raise ValidationError(f"unknown detector setting {unknown[0]!r}; settings are "
                                  + ", ".join(self.__dataclass_fields__), where="detector")
        if "order" in values and float(values["order"]).is_integer():
            values = {**values, "order": int(values["order"])}
        return replace(self, **values)


@dataclass
class States:
    """One hand's states, one row per frame; object indices refer to ``objects``."""

    times: np.ndarray
    motion: np.ndarray  # int8 codes: NOT_MOVE, MOVE, TOOL_USE, UNKNOWN
    acted_on: np.ndarray  # int16 object index or NONE
    in_hand: np.ndarray  # int16 object index or NONE
    objects: list[str]
    speed: np.ndarray = field(repr=False)  # filtered speed, m/s (NaN when unknown)
    distances: np.ndarray = field(repr=False)  # (frames, objects) filtered distances, m

    def __len__(self) -> int:
        return len(self.times)

    def names(self, i: int) -> tuple[str, str, str]:
        """Frame ``i`` as (motion, acted_on, in_hand) names ("none" for no object)."""
        return (MOTION_NAMES[int(self.motion[i])], self._name(self.acted_on[i]),
                self._name(self.in_hand[i]))

    def _name(self, index) -> str:
        return "none" if index < 0 else self.objects[int(index)]

    def codes(self) -> np.ndarray:
        """One integer per frame encoding the whole state (for comparisons and runs)."""
        k = len(self.objects) + 1
        return ((self.motion.astype(np.int64) + 1) * k + (self.acted_on + 1)) * k + (
            self.in_hand + 1)


@dataclass
class Frames:
    """What the detector reads for one hand: its track, the objects', and optional skin."""

    times: np.ndarray  # (n,) regular, seconds
    hand: np.ndarray  # (n, 3) metres, NaN unknown
    objects: np.ndarray  # (n, k, 3) metres, NaN when not seen
    names: list[str]
    tools: np.ndarray  # (k,) bool: which objects are tools (from the ontology)
    skin: np.ndarray | None = None  # (n,) mean of proximity and force in [0, 1], NaN unknown

    def __post_init__(self) -> None:
        n = len(self.times)
        if self.hand.shape != (n, 3) or self.objects.shape[:1] != (n,) or (
                self.objects.ndim != 3 or self.objects.shape[2] != 3):
            raise ValidationError(f"frames need hand (n, 3) and objects (n, k, 3); got "
                                  f"{self.hand.shape} and {self.objects.shape}", where="frames")
        if len(self.names) != self.objects.shape[1] or len(self.tools) != len(self.names):
            raise ValidationError("one name and one tool flag per object", where="frames")


def rate_of(times: np.ndarray) -> float:
    """The sampling rate of a regular time column."""
    if len(times) < 2:
        raise ValidationError("need at least two frames", where="times")
    return float(1.0 / np.median(np.diff(times)))


class AtomicPropertyDetector:
    """Offline detection over whole arrays, zero-phase or causal."""

    def __init__(self, config: DetectorConfig | None = None, *, zero_phase: bool = True,
                 smoothing: bool = True) -> None:
        self.config = config or DetectorConfig()
        self.zero_phase = zero_phase
        # Without smoothing the definitions apply to the signals as they are: that is how the
        # stand-in generator computes ground truth from noise-free kinematics.
        self.smoothing = smoothing

    def detect(self, frames: Frames) -> States:
        """The states of one hand for every frame."""
        rate = rate_of(frames.times)
        cfg = self.config.checked(rate)
        b, a = butter(cfg.order, cfg.cutoff_hz / (rate / 2))
        smooth = (_zero_phase if self.zero_phase else _causal) if self.smoothing else _as_is
        hand = frames.hand
        unknown = np.isnan(hand).any(axis=1)
        # Every signal is laid out as rows (axes or objects) of frames, each row contiguous:
        # the filters, derivatives and latches run along rows (faster than down columns).
        hand_t = np.ascontiguousarray(hand.T)
        if self.zero_phase:
            # Offline, smooth the positions and differentiate after: the same filter (both are
            # linear), without filtfilt's edge transients on a noisy derivative.
            velocity = _derivative(smooth(b, a, hand_t), rate, central=True)
        else:
            velocity = smooth(b, a, _derivative(hand_t, rate, central=False))
        speed = np.sqrt(_sum_squares(velocity[0], velocity[1], velocity[2]))
        k = len(frames.names)
        objects = _objects_by_axis(frames.objects)
        raw = np.empty((k, len(hand)))
        for j in range(k):
            raw[j] = np.sqrt(_sum_squares(hand_t[0] - objects[j, 0], hand_t[1] - objects[j, 1],
                                          hand_t[2] - objects[j, 2]))
        seen = ~(np.isnan(objects[:, 0]) | np.isnan(objects[:, 1]) | np.isnan(objects[:, 2]))
        distances = smooth(b, a, raw) if k else raw
        approach = _derivative(distances, rate, central=self.zero_phase)
        skin = frames.skin if frames.skin is not None else np.full(len(hand), np.nan)
        motion, acted_on, in_hand = _classify(cfg, speed, distances, approach, seen,
                                              skin, frames.tools, unknown)
        states = States(frames.times, motion, acted_on, in_hand, list(frames.names), speed,
                        distances.T)
        m = max(1, int(round(cfg.min_duration * rate)))
        return _merge(states, m) if self.zero_phase else _debounce(states, m)


TRANSPOSE_BLOCK = 8192  # frames per block: a block's three transposed planes stay in cache


def _objects_by_axis(objects: np.ndarray) -> np.ndarray:
    """(frames, objects, 3) as (objects, 3, frames), copied a block of frames at a time.

    One whole-array transposing copy strides across memory; block by block it runs twice as
    fast.
    """
    n, k, _ = objects.shape
    out = np.empty((k, 3, n))
    for start in range(0, n, TRANSPOSE_BLOCK):
        out[:, :, start:start + TRANSPOSE_BLOCK] = objects[
            start:start + TRANSPOSE_BLOCK].transpose(1, 2, 0)
    return out


def _sum_squares(x, y, z):
    # Written out in one order so the online form (plain floats) rounds identically.
    return x * x + y * y + z * z


def _derivative(values: np.ndarray, rate: float, central: bool) -> np.ndarray:
    """d/dt per sample along the last axis, unknown (NaN) samples splitting the runs.

    Offline, central differences with one-sided ones at the ends of each run, exactly as
    ``np.gradient`` on the run; causally, backward differences, 0 at the first sample of a run.
    """
    matrix = values[None, :] if values.ndim == 1 else values
    k, n = matrix.shape
    out = np.empty(matrix.shape)
    if n < 2:
        out[:] = np.where(np.isfinite(matrix), 0.0, np.nan)
        return out.reshape(values.shape)
    forward = (matrix[:, 1:] - matrix[:, :-1]) * rate  # NaN unless both samples known
    if central:
        out[:, 1:-1] = (matrix[:, 2:] - matrix[:, :-2]) / 2.0 * rate
    else:
        out[:, 1:] = forward
    # Runs of known samples are few: only their first and last samples (beside a change from
    # known to unknown, or at the ends of a row) need one-sided differences. Those few are
    # worked out one by one; the rest are done.
    finite = np.isfinite(matrix)
    np.copyto(out, np.nan, where=~finite)
    rows, cols = np.nonzero(finite[:, 1:] != finite[:, :-1])  # between cols and cols + 1
    edge_rows = np.concatenate([rows, rows, np.arange(k), np.arange(k)])
    edge_cols = np.concatenate([cols, cols + 1, np.zeros(k, np.intp), np.full(k, n - 1)])
    known = finite[edge_rows, edge_cols]
    edge_rows, edge_cols = edge_rows[known], edge_cols[known]
    before = edge_cols > 0
    before[before] = finite[edge_rows[before], edge_cols[before] - 1]
    if central:
        after = edge_cols < n - 1
        after[after] = finite[edge_rows[after], edge_cols[after] + 1]
        value = out[edge_rows, edge_cols]  # both neighbours known: the central difference
        start_only = after & ~before
        value[start_only] = forward[edge_rows[start_only], edge_cols[start_only]]
        end_only = before & ~after
        value[end_only] = forward[edge_rows[end_only], edge_cols[end_only] - 1]
        value[~before & ~after] = 0.0  # a run of one sample
    else:
        value = np.where(before, out[edge_rows, edge_cols], 0.0)
    out[edge_rows, edge_cols] = value
    return out.reshape(values.shape)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of every run of True."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return list(zip(edges[::2], edges[1::2]))


def _causal(b, a, values: np.ndarray) -> np.ndarray:
    """lfilter over each known run of a signal (or of each row), started in steady state at
    the run's first value."""
    if values.ndim == 2:
        return np.stack([_causal(b, a, row) for row in values]) if len(values) else values
    out = np.full(len(values), np.nan)
    zi = lfilter_zi(b, a)
    for start, stop in _runs(np.isfinite(values)):
        run = values[start:stop]
        out[start:stop], _ = lfilter(b, a, run, zi=zi * run[0])
    return out


EDGE_WINDOW = 200  # samples refiltered with Gustafsson's method at each end of a run


def _zero_phase(b, a, values: np.ndarray) -> np.ndarray:
    """filtfilt over each known run of a signal, or of the rows of a matrix.

    Rows with the same missing samples are filtered together. Runs too short to pad are
    left as they are. Gustafsson's initial conditions keep the ends of a run free of start-up
    transients that would read as motion, but cost about ten times plain filtfilt; so a long
    run is filtered plainly and only its two ends are refiltered with Gustafsson's method on a
    short window, spliced in where the two agree (the filter forgets its start within a few
    dozen samples).
    """
    matrix = values[None, :] if values.ndim == 1 else values
    out = np.full(matrix.shape, np.nan)
    finite = np.isfinite(matrix)
    groups: dict[bytes, list[int]] = {}
    for r in range(matrix.shape[0]):
        groups.setdefault(np.packbits(finite[r]).tobytes(), []).append(r)
    pad = 3 * max(len(a), len(b))
    half = EDGE_WINDOW // 2
    for rows in groups.values():
        block = matrix if len(rows) == len(matrix) else matrix[rows]
        smoothed = out if len(rows) == len(matrix) else np.full(block.shape, np.nan)
        for start, stop in _runs(finite[rows[0]]):
            run = block[:, start:stop]
            if run.shape[1] <= pad:
                smooth = run
            elif run.shape[1] <= 2 * EDGE_WINDOW:
                smooth = filtfilt(b, a, run, method="gust")
            else:
                smooth = filtfilt(b, a, run)
                smooth[:, :half] = filtfilt(b, a, run[:, :EDGE_WINDOW], method="gust")[:, :half]
                smooth[:, -half:] = filtfilt(b, a, run[:, -EDGE_WINDOW:],
                                             method="gust")[:, -half:]
            smoothed[:, start:stop] = smooth
        if smoothed is not out:
            out[rows] = smoothed
    return out[0] if values.ndim == 1 else out


def _as_is(b, a, values: np.ndarray) -> np.ndarray:
    return values


def _latch(set_: np.ndarray, reset: np.ndarray, carried: np.ndarray) -> np.ndarray:
    """True from a frame where ``set_`` holds until the next frame where ``reset`` holds.

    Frames run along the last axis (``(objects, frames)`` arrays, contiguous per object);
    ``carried`` says per row whether the latch was already set before the first frame.
    """
    # Frame i is index i + 1, so a latch carried in from before the block is a set at index 0.
    idx = np.arange(1, set_.shape[-1] + 1, dtype=np.int32)
    last_set = np.where(set_, idx, np.where(carried, np.int32(0), np.int32(-1))[:, None])
    np.maximum.accumulate(last_set, axis=-1, out=last_set)
    last_reset = np.where(reset & ~set_, idx, np.int32(-1))
    np.maximum.accumulate(last_reset, axis=-1, out=last_reset)
    return last_set > last_reset


# Frames per block of the per-frame classification: a block's (objects, frames) planes stay in
# cache, which runs about a third faster than whole-recording arrays.
CLASSIFY_BLOCK = 32768


@dataclass
class _Carry:
    """What the per-frame classification carries from one block of frames into the next."""

    holding: np.ndarray  # (objects,) bool: latched at the block's last frame
    engaged: np.ndarray
    working: np.ndarray
    held_since: np.ndarray  # (objects,) int32: the frame the current hold began, else -1

    @classmethod
    def none(cls, k: int) -> "_Carry":
        return cls(np.zeros(k, bool), np.zeros(k, bool), np.zeros(k, bool),
                   np.full(k, -1, dtype=np.int32))


def _classify(cfg: DetectorConfig, speed, distances, approach, seen, skin, tools, unknown,
              block: int | None = None):
    """Motion, acted-on and in-hand codes per frame, classified a block of frames at a time."""
    k, n = distances.shape
    block = block or CLASSIFY_BLOCK
    motion = np.empty(n, np.int8)
    acted_on = np.empty(n, np.int16)
    in_hand = np.empty(n, np.int16)
    carry = _Carry.none(k)
    for first in range(0, n, block):
        frames = slice(first, first + block)
        motion[frames], acted_on[frames], in_hand[frames] = _classify_block(
            cfg, speed[frames], distances[:, frames], approach[:, frames], seen[:, frames],
            skin[frames], tools, unknown[frames], carry, first)
    return motion, acted_on, in_hand


def _classify_block(cfg: DetectorConfig, speed, distances, approach, seen, skin, tools, unknown,
                    carry: _Carry, first: int):
    # Objects by frames, each object's frames contiguous: the latches accumulate along rows,
    # and picking one object per frame is k passes over n values (5× faster than columns).
    k, n = distances.shape
    moving = speed > cfg.speed_threshold
    near = seen & (distances < cfg.in_hand_distance)
    settled = near & (np.abs(approach) <= cfg.speed_threshold)
    leaving = approach > cfg.release_speed
    held_by_skin = skin > cfg.skin_threshold
    # In hand: near and moving with the hand; kept through occlusion while the palm feels it.
    holding = _latch(settled, (seen & (~near | leaving)) | (~seen & ~held_by_skin),
                     carry.holding)
    in_hand = _held_longest(holding, distances, carry, first)
    close = seen & (distances < cfg.acted_on_distance)
    acquire = close & (approach < -cfg.approach_speed) & moving
    # Acted on from an approach until the object is out of reach, or reached (once it is at
    # the hand it is held, or just let go), or an empty hand leaves it: a tool sawing back and
    # forth keeps its work piece, a hand withdrawing from what it put down does not.
    leaving_free = (approach > cfg.approach_speed) & (in_hand < 0)
    engaged = _latch(acquire, ~close | near | leaving_free, carry.engaged)
    # Working on it: the approach has ended (the distance stopped falling) and the object is
    # still in reach. Carrying a knife to the bread is not yet cutting it.
    working = _latch(engaged & (approach >= 0), ~engaged, carry.working)
    if k:
        # The latches carry on from the block's last frame, before the holding hand's own
        # object is taken out of what is acted on.
        carry.holding, carry.engaged, carry.working = (
            holding[:, -1].copy(), engaged[:, -1].copy(), working[:, -1].copy())
    frames = np.arange(n)
    if k:
        engaged[np.maximum(in_hand, 0), frames] &= in_hand < 0
    ranked = np.where(np.isnan(distances), OCCLUDED, distances)
    acted_on = _nearest(engaged, ranked)
    motion = np.where(moving, MOVE, NOT_MOVE).astype(np.int8)
    tool_in_hand = (in_hand >= 0) & tools[np.maximum(in_hand, 0)] if k else np.zeros(n, bool)
    works = working[np.maximum(acted_on, 0), frames] & (acted_on >= 0) if k else tool_in_hand
    motion[moving & tool_in_hand & works] = TOOL_USE
    if k:
        # Where no close object is acted on, the far one the moving, empty hand heads for
        # (only an empty hand reaches for something; where a full hand goes is the close
        # rule's): -approach / speed >= cosine, multiplied out as online (speed > 0 here).
        free = (acted_on < 0) & moving & (in_hand < 0)
        ahead = seen & free & (-approach >= cfg.heading_cosine * speed)
        # Of the objects ahead, the nearest: objects in one direction differ more in distance
        # than in heading, so the choice is steadier under noise.
        acted_on = np.where(free, _nearest(ahead, ranked), acted_on).astype(np.int16)
    motion[unknown] = UNKNOWN
    acted_on[unknown] = NONE
    in_hand[unknown] = NONE
    return motion, acted_on, in_hand


OCCLUDED = 1e300  # the "distance" of an object held out of sight: after every seen one


def _first_smallest(keys: np.ndarray) -> np.ndarray:
    """Per frame (column), the first object (row) with the smallest key, else NONE (all inf)."""
    best = np.full(keys.shape[1], NONE, dtype=np.int16)
    best_key = np.full(keys.shape[1], np.inf)
    for j in range(keys.shape[0]):  # strict <: ties keep the first, as np.argmin and online
        better = keys[j] < best_key
        best[better] = j
        np.minimum(best_key, keys[j], out=best_key)
    return best


def _held_longest(holding: np.ndarray, distances: np.ndarray, carry: _Carry,
                  first: int) -> np.ndarray:
    """Per frame, the object held since the earliest frame (ties: the nearest), else NONE.

    A hand keeps what it holds: another object passing close (the knife in the other hand)
    does not take its place. Arrays are (objects, frames) of a block starting at frame
    ``first``; ``carry`` holds when each hold still running at the block's start began.
    """
    k, n = holding.shape
    if k == 0:
        return np.full(n, NONE, dtype=np.int16)
    began = np.concatenate([holding[:, :1] & ~carry.holding[:, None],
                            holding[:, 1:] & ~holding[:, :-1]], axis=1)
    start = np.where(began, np.arange(first, first + n, dtype=np.int32),
                     carry.held_since[:, None])
    np.maximum.accumulate(start, axis=-1, out=start)
    carry.held_since = start[:, -1].copy()
    key = np.where(holding, start + np.where(np.isnan(distances), 0.5, distances / 10.0), np.inf)
    return _first_smallest(key)


def _nearest(mask: np.ndarray, ranked: np.ndarray) -> np.ndarray:
    """Per frame, the nearest object where ``mask`` holds, else NONE ((objects, frames) arrays;
    ``ranked`` holds the distances with OCCLUDED for objects out of sight)."""
    if mask.shape[0] == 0:
        return np.full(mask.shape[1], NONE, dtype=np.int16)
    return _first_smallest(np.where(mask, ranked, np.inf))


def _run_starts(codes: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.concatenate([[True], codes[1:] != codes[:-1]]))


def _take(states: States, source: np.ndarray) -> States:
    return replace(states, motion=states.motion[source], acted_on=states.acted_on[source],
                   in_hand=states.in_hand[source])


def _merge(states: States, m: int) -> States:
    """Offline: runs shorter than ``m`` frames take the state of the long run before them."""
    codes = states.codes()
    starts = _run_starts(codes)
    lengths = np.diff(np.append(starts, len(codes)))
    long_run = lengths >= m
    if not long_run.any() or long_run.all():
        return states
    run_of_frame = np.repeat(np.arange(len(starts)), lengths)
    # The long run at or before each run; leading short runs take the first long run.
    owner = np.maximum.accumulate(np.where(long_run, np.arange(len(starts)), -1))
    owner[owner < 0] = int(np.flatnonzero(long_run)[0])
    return _take(states, starts[owner[run_of_frame]])


def _debounce(states: States, m: int) -> States:
    """Causal: a new state is accepted once it has lasted ``m`` frames (the first at once)."""
    if m <= 1:
        return states
    codes = states.codes()
    starts = _run_starts(codes)
    lengths = np.diff(np.append(starts, len(codes)))
    accepted_at = np.where(lengths >= m, starts + m - 1, -1)
    accepted_at[0] = 0
    mark = np.full(len(codes), -1)
    ok = accepted_at >= 0
    mark[accepted_at[ok]] = starts[ok]
    source = np.maximum.accumulate(mark)
    return _take(states, source)


class OnlineDetector:
    """Push one frame, get that frame's state: exactly the causal offline result, frame by frame.

    The arithmetic mirrors the offline causal path operation for operation (scipy's ``lfilter``
    is direct form II transposed), so the two agree bit for bit, not just approximately.
    """

    def __init__(self, objects: Sequence[str], tools: Sequence[bool], rate: float,
                 config: DetectorConfig | None = None) -> None:
        self.config = (config or DetectorConfig()).checked(rate)
        cfg = self.config
        self.rate = float(rate)
        self.objects = list(objects)
        self.tools = [bool(t) for t in tools]
        if len(self.tools) != len(self.objects):
            raise ValidationError("one tool flag per object", where="OnlineDetector")
        b, a = butter(cfg.order, cfg.cutoff_hz / (rate / 2))
        # lfilter normalises by a[0]; butter already returns a[0] == 1.
        self._b = [float(x) for x in b / a[0]]
        self._a = [float(x) for x in a / a[0]]
        self._zi = [float(x) for x in lfilter_zi(b, a)]
        k = len(self.objects)
        self._vel = [_Channel() for _ in range(3)]
        self._dist = [_Channel() for _ in range(k)]
        self._last_hand: list[float] | None = None
        self._last_dist: list[float | None] = [None] * k
        self._holding = [False] * k
        self._hold_start = [0] * k
        self._frame = 0
        self._engaged = [False] * k
        self._working = [False] * k
        self._m = max(1, int(round(cfg.min_duration * rate)))
        self._accepted: tuple[int, int, int] | None = None
        self._candidate: tuple[int, int, int] | None = None
        self._candidate_len = 0

    def push(self, hand: Sequence[float], objects: Sequence[Sequence[float]],
             skin: float = math.nan) -> tuple[int, int, int]:
        """The state (motion code, acted-on index, in-hand index) after one more frame."""
        raw = self._raw_state(hand, objects, skin)
        return self._debounced(raw)

    def push_named(self, hand, objects, skin: float = math.nan) -> tuple[str, str, str]:
        """:meth:`push`, with names ("move", "bread_1", "none")."""
        motion, acted, held = self.push(hand, objects, skin)
        return (MOTION_NAMES[motion], "none" if acted < 0 else self.objects[acted],
                "none" if held < 0 else self.objects[held])

    def _filter(self, channel: "_Channel", x: float) -> float:
        if x != x:  # NaN: the run ends, the filter restarts at the next value
            channel.z = None
            return math.nan
        b0, b1, b2 = self._b
        _, a1, a2 = self._a
        z = channel.z
        if z is None:
            z = [self._zi[0] * x, self._zi[1] * x]
        y = z[0] + b0 * x
        channel.z = [z[1] + x * b1 - y * a1, x * b2 - y * a2]
        return y

    def _raw_state(self, hand, objects, skin) -> tuple[int, int, int]:
        cfg, rate = self.config, self.rate
        hx, hy, hz = (float(v) for v in hand)
        known = hx == hx and hy == hy and hz == hz
        last = self._last_hand
        if known:
            if last is None:
                vx = vy = vz = 0.0
            else:
                vx, vy, vz = (hx - last[0]) * rate, (hy - last[1]) * rate, (hz - last[2]) * rate
            self._last_hand = [hx, hy, hz]
        else:
            vx = vy = vz = math.nan
            self._last_hand = None
        fx, fy, fz = (self._filter(c, v) for c, v in zip(self._vel, (vx, vy, vz)))
        speed = math.sqrt(fx * fx + fy * fy + fz * fz) if known else math.nan
        moving = speed > cfg.speed_threshold
        held_by_skin = skin > cfg.skin_threshold
        distances, near, close, acquire, seen_list, slopes = [], [], [], [], [], []
        for j, position in enumerate(objects):
            ox, oy, oz = (float(v) for v in position)
            seen = ox == ox and oy == oy and oz == oz
            if known and seen:
                dx, dy, dz = hx - ox, hy - oy, hz - oz
                d = self._filter(self._dist[j], math.sqrt(dx * dx + dy * dy + dz * dz))
                previous = self._last_dist[j]
                slope = 0.0 if previous is None else (d - previous) * rate
                self._last_dist[j] = d
            else:
                d = self._filter(self._dist[j], math.nan)
                slope = math.nan
                self._last_dist[j] = None
            distances.append(d)
            slopes.append(slope)
            seen_list.append(seen)
            is_near = seen and d < cfg.in_hand_distance
            is_close = seen and d < cfg.acted_on_distance
            near.append(is_near)
            close.append(is_close)
            acquire.append(is_close and slope < -cfg.approach_speed and moving)
        t = self._frame
        self._frame += 1
        limit = cfg.speed_threshold
        for j in range(len(objects)):
            if near[j] and abs(slopes[j]) <= limit:
                if not self._holding[j]:
                    self._hold_start[j] = t
                self._holding[j] = True
            elif ((seen_list[j] and (not near[j] or slopes[j] > cfg.release_speed))
                  or (not seen_list[j] and not held_by_skin)):
                self._holding[j] = False
        in_hand, best_key = NONE, math.inf
        for j in range(len(objects)):
            if self._holding[j]:
                d = distances[j]
                key = float(self._hold_start[j]) + (0.5 if d != d else d / 10.0)
                if key < best_key:
                    in_hand, best_key = j, key
        for j in range(len(objects)):
            if acquire[j]:
                self._engaged[j] = True
            elif not close[j] or near[j] or (in_hand < 0 and slopes[j] > cfg.approach_speed):
                self._engaged[j] = False
            if self._engaged[j] and slopes[j] >= 0:
                self._working[j] = True
            elif not self._engaged[j]:
                self._working[j] = False
        engaged = [e and not (j == in_hand) for j, e in enumerate(self._engaged)]
        acted_on = self._nearest(engaged, distances)
        if not known:
            return (UNKNOWN, NONE, NONE)
        motion = MOVE if moving else NOT_MOVE
        if (moving and in_hand >= 0 and self.tools[in_hand] and acted_on >= 0
                and self._working[acted_on]):
            motion = TOOL_USE
        if acted_on < 0 and moving and in_hand < 0:
            acted_on = self._headed_for(slopes, speed, seen_list, in_hand, distances)
        return (motion, acted_on, in_hand)

    def _headed_for(self, slopes: list[float], speed: float, seen: list[bool],
                    in_hand: int, distances: list[float]) -> int:
        limit = self.config.heading_cosine * speed
        ahead = [seen[j] and j != in_hand and -slope >= limit for j, slope in enumerate(slopes)]
        return self._nearest(ahead, distances)

    @staticmethod
    def _nearest(mask: list[bool], distances: list[float]) -> int:
        # The same choice as np.argmin in the offline form: first of the smallest.
        best, best_d = NONE, math.inf
        for j, (m, d) in enumerate(zip(mask, distances)):
            if m:
                value = d if d == d else OCCLUDED
                if value < best_d:
                    best, best_d = j, value
        return best

    def _debounced(self, raw: tuple[int, int, int]) -> tuple[int, int, int]:
        if self._accepted is None:
            self._accepted = raw
        if raw == self._candidate:
            self._candidate_len += 1
        else:
            self._candidate, self._candidate_len = raw, 1
        if self._candidate_len >= self._m:
            self._accepted = raw
        return self._accepted


@dataclass
class _Channel:
    z: list[float] | None = None
