"""Sensor streams put on one timeline (method §1: sensors at different rates, clock offsets).

Each sensor has its own clock (``times`` plus a ``clock_offset`` to reach the common clock) and
its own rate. :func:`align` resamples every channel onto one regular timeline by linear
interpolation between valid samples; a dropout (NaN run) shorter than ``max_gap`` is bridged,
a longer one — and anything before a channel's first or after its last sample — is marked
unknown and left NaN, never invented.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from semrob.errors import DatasetError

DEFAULT_MAX_GAP = 0.2  # seconds
# The common timeline holds frames × 3 floats per hand and object, and the detector makes several
# arrays of that size: at ten million frames (28 h at 100 Hz) each is 240 MB. A longer timeline
# comes from times or a clock offset in the wrong unit, not from a recording.
MAX_FRAMES = 10_000_000


@dataclass
class SensorStream:
    """One sensor's samples: a time column and named channels of shape (n,) or (n, d)."""

    name: str
    times: np.ndarray
    channels: dict[str, np.ndarray]
    clock_offset: float = 0.0  # seconds to add to ``times`` to reach the common clock
    source: str | None = None  # the file it came from, for messages

    def checked(self) -> "SensorStream":
        """Raise DatasetError unless time runs forward and every channel has a whole sample."""
        where = self.source or self.name
        times = np.asarray(self.times, dtype=np.float64)
        if times.ndim != 1 or len(times) == 0:
            raise DatasetError("no samples", where=where)
        if not np.isfinite(times).all():
            row = int(np.flatnonzero(~np.isfinite(times))[0])
            raise DatasetError(f"time is not a number at row {row + 2}", where=where)
        back = np.flatnonzero(np.diff(times) <= 0)
        if len(back):
            i = int(back[0]) + 1
            raise DatasetError(f"time goes backwards (or repeats) at row {i + 2}: "
                               f"{times[i]:g} after {times[i - 1]:g}", where=where)
        for name, values in self.channels.items():
            values = np.asarray(values, dtype=np.float64)
            if len(values) != len(times):
                raise DatasetError(f"channel {name} has {len(values)} samples for "
                                   f"{len(times)} times", where=where)
            if not np.isfinite(values).any():
                raise DatasetError(f"channel {name} has no values (all NaN)", where=where)
            if values.ndim > 1 and not np.isfinite(values).reshape(len(values), -1).all(
                    axis=1).any():
                # Resampling interpolates whole samples: one with an axis missing is none.
                raise DatasetError(f"channel {name} has no sample with all its values "
                                   "(each row misses one)", where=where)
        return self


@dataclass
class Timeline:
    """Channels on one regular clock; NaN (and ``unknown``) where no sensor says anything."""

    times: np.ndarray
    rate: float
    channels: dict[str, np.ndarray] = field(default_factory=dict)

    def unknown(self, name: str) -> np.ndarray:
        """Frames where a channel has no value."""
        values = self.channels[name]
        return np.isnan(values) if values.ndim == 1 else np.isnan(values).any(axis=1)

    def __len__(self) -> int:
        return len(self.times)


def align(streams: Iterable[SensorStream], rate: float, *, max_gap: float = DEFAULT_MAX_GAP,
          start: float | None = None, end: float | None = None,
          where: str = "align") -> Timeline:
    """Resample every channel of every stream onto one clock at ``rate`` Hz; errors name where."""
    streams = [s.checked() for s in streams]
    if not streams:
        raise DatasetError("no sensor streams to align", where=where)
    if rate <= 0:
        raise DatasetError(f"rate must be positive, not {rate}", where=where)
    t0 = min(s.times[0] + s.clock_offset for s in streams) if start is None else start
    t1 = max(s.times[-1] + s.clock_offset for s in streams) if end is None else end
    span = float(t1) - float(t0)  # Python floats: an absurd span is inf, not a warning
    if not span * rate < MAX_FRAMES:
        raise DatasetError(f"the sensors span {span:g} s, {span * rate:.3g} frames at "
                           f"{rate:g} Hz: more than {MAX_FRAMES:,} (are the times in seconds?)",
                           where=where)
    n = int(np.floor((t1 - t0) * rate + 1e-9)) + 1
    grid = t0 + np.arange(n) / rate
    timeline = Timeline(times=grid, rate=rate)
    for stream in streams:
        common = np.asarray(stream.times, dtype=np.float64) + stream.clock_offset
        # A gap counts as a dropout only if it is clearly longer than the sensor's own period.
        period = float(np.median(np.diff(common))) if len(common) > 1 else 0.0
        limit = max(max_gap, 1.5 * period)
        for name, values in stream.channels.items():
            if name in timeline.channels:
                raise DatasetError(f"channel {name} comes from two sensors", where=stream.name)
            values = np.asarray(values, dtype=np.float64)
            timeline.channels[name] = _resample(common, values, grid, limit)
    return timeline


def _resample(times: np.ndarray, values: np.ndarray, grid: np.ndarray, limit: float
              ) -> np.ndarray:
    flat = values.reshape(len(values), -1)
    valid = np.isfinite(flat).all(axis=1)
    t = times[valid]
    v = flat[valid]
    out = np.empty((len(grid), flat.shape[1]))
    for d in range(flat.shape[1]):
        out[:, d] = np.interp(grid, t, v[:, d])
    after = np.searchsorted(t, grid, side="left")
    exact = (after < len(t)) & (t[np.minimum(after, len(t) - 1)] == grid)
    before = after - 1
    inside = (before >= 0) & (after < len(t))
    gap = np.where(inside, t[np.minimum(after, len(t) - 1)] - t[np.maximum(before, 0)], np.inf)
    unknown = ~exact & ((gap > limit) | ~inside)
    # A bridged dropout runs between anchors averaged over the samples on either side, not
    # between two single noisy samples: those would draw a slope across the gap that reads as
    # motion (5 mm of noise over 0.1 s is 0.05 m/s, above the speed threshold).
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    bridged = ~exact & ~unknown & inside & (gap > 1.5 * period)
    if bridged.any():
        a, b = before[bridged], after[bridged]
        anchor_a = _anchor(v, a, -1)
        anchor_b = _anchor(v, b, +1)
        share = ((grid[bridged] - t[a]) / (t[b] - t[a]))[:, None]
        out[bridged] = anchor_a + (anchor_b - anchor_a) * share
    out[unknown] = np.nan
    return out.reshape((len(grid),) + values.shape[1:])


ANCHOR = 4  # valid samples averaged on each side of a bridged dropout


def _anchor(v: np.ndarray, index: np.ndarray, direction: int) -> np.ndarray:
    """The mean of the ``ANCHOR`` valid samples from ``index`` away from the gap."""
    steps = np.arange(ANCHOR) * direction
    picks = np.clip(index[:, None] + steps[None, :], 0, len(v) - 1)
    return v[picks].mean(axis=1)
