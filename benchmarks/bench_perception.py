#!/usr/bin/env python3
"""Perception benchmark: the atomic property detector offline and online, and video tracking.

    python benchmarks/bench_perception.py [--frames 1000000]

Measured in one run:

1. offline detection of one hand over ``--frames`` frames with five objects, a few dropouts and
   palm skin, zero-phase and causal, in frames per second — against pushing the same frames
   through the online detector (target: at least 1,000,000 frames/s);
2. the online ``push`` per frame, median µs — against the straightforward online filter that
   calls ``scipy.signal.lfilter`` with carried state once per frame (target: at most 20 µs);
3. the video tracker's figures from ``benchmarks/bench_video.py`` (run it first; target
   100 frames/s at 640×480 on one core).

It writes results/perception.json and the perception section of RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from results_md import replace_section  # noqa: E402


def recording(n: int, k: int = 5, seed: int = 1):
    from semrob.perception.detector import Frames
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    hand = np.column_stack([0.3 * np.sin(t * 0.7), 0.25 * np.cos(t * 0.45), 0.1 + 0.05 *
                            np.sin(t * 1.3)]) + rng.normal(0, 0.005, (n, 3))
    for start in rng.integers(0, n - 100, max(1, n // 50_000)):
        hand[start:start + 40] = np.nan  # dropouts
    objects = np.stack([np.tile(rng.uniform(-0.3, 0.3, 3), (n, 1)) for _ in range(k)], axis=1)
    skin = rng.random(n)
    return Frames(t, hand, objects, [f"o{j}" for j in range(k)],
                  np.array([j == 1 for j in range(k)]), skin)


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


class NaiveOnline:
    """The obvious online filter: one scipy lfilter call per frame with carried state."""

    def __init__(self, k: int, rate: float) -> None:
        from scipy.signal import butter, lfilter_zi
        self.b, self.a = butter(2, 2.5 / (rate / 2))
        self.zi = lfilter_zi(self.b, self.a)
        self.state = None
        self.last = None
        self.rate = rate

    def push(self, hand, objects) -> float:
        from scipy.signal import lfilter
        hand = np.asarray(hand)
        v = np.zeros(3) if self.last is None else (hand - self.last) * self.rate
        self.last = hand
        x = np.concatenate([v, np.linalg.norm(np.asarray(objects) - hand, axis=1)])
        if self.state is None:
            self.state = self.zi[None, :] * x[:, None]
        y, self.state = lfilter(self.b, self.a, x[:, None], axis=1, zi=self.state)
        return float(np.linalg.norm(y[:3, 0]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=1_000_000)
    ap.add_argument("--online-frames", type=int, default=50_000)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "perception.json")
    args = ap.parse_args()
    from semrob.perception.detector import AtomicPropertyDetector, OnlineDetector

    load_start = os.getloadavg()[0]
    frames = recording(args.frames)
    zero = best_of(lambda: AtomicPropertyDetector(zero_phase=True).detect(frames), 3)
    causal = best_of(lambda: AtomicPropertyDetector(zero_phase=False).detect(frames), 3)
    small = recording(args.online_frames, seed=2)
    hand, objects, skin = small.hand.tolist(), small.objects.tolist(), small.skin.tolist()
    online = OnlineDetector(small.names, small.tools, 100.0)
    naive = NaiveOnline(len(small.names), 100.0)
    clock = time.perf_counter_ns
    per_push, per_naive = [], []
    t_all = clock()
    for h, o, s in zip(hand, objects, skin):
        t0 = clock()
        online.push(h, o, s)
        per_push.append(clock() - t0)
    online_total = (clock() - t_all) / 1e9
    for h, o in zip(hand[:10_000], objects[:10_000]):
        if h[0] != h[0]:
            continue
        t0 = clock()
        naive.push(h, o)
        per_naive.append(clock() - t0)
    result = {
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_start": load_start, "load_end": os.getloadavg()[0]},
        "frames": args.frames, "objects": len(frames.names),
        "offline_zero_phase_fps": args.frames / zero, "offline_causal_fps": args.frames / causal,
        "online_loop_fps": args.online_frames / online_total,
        "push_median_us": statistics.median(per_push) / 1e3,
        "push_p99_us": float(np.percentile(per_push, 99)) / 1e3,
        "naive_push_median_us": statistics.median(per_naive) / 1e3,
    }
    video = HERE / "results" / "video.json"
    if video.is_file():
        result["video"] = json.loads(video.read_text())
    args.out.parent.mkdir(exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "video"}, indent=1))
    write_section(result)


def _video_rows(video: dict) -> list[str]:
    if not video:
        return ["| video tracking 640×480 | not measured (run benchmarks/bench_video.py first) "
                "| | | ≥ 100 frames/s | **no** |"]
    fps, alt = video["fps"]["semrob"], video["fps"]["straightforward"]
    return [f"| video tracking 640×480 MJPG, one thread (`bench_video.py`, "
            f"{video['when']}) vs the straightforward tracker (full size, HSV per colour) | "
            f"{fps:.0f} frames/s | {alt:.0f} frames/s | {fps / alt:.1f}× | ≥ 100 frames/s | "
            f"{'yes' if fps >= 100 else '**no**'} |"]


def write_section(r: dict) -> None:
    lines = [
        "## Perception (`benchmarks/bench_perception.py`)", "",
        f"Run {r['when']} on {r['machine']['cpus']} cores, Python {r['machine']['python']}, "
        f"load average {r['machine']['load_start']:.2f} at start, "
        f"{r['machine']['load_end']:.2f} at end; {r['frames']:,} frames, "
        f"{r['objects']} objects, one hand.", "",
        "| measure | semrob | alternative | ratio | target | met |", "|---|---|---|---|---|---|",
        f"| offline detection, zero-phase, vs pushing every frame online | "
        f"{r['offline_zero_phase_fps'] / 1e6:.2f} M frames/s | "
        f"{r['online_loop_fps'] / 1e3:.0f} k frames/s | "
        f"{r['offline_zero_phase_fps'] / r['online_loop_fps']:.0f}× | ≥ 1 M frames/s | "
        f"{'yes' if r['offline_zero_phase_fps'] >= 1e6 else '**no**'} |",
        f"| offline detection, causal, vs pushing every frame online | "
        f"{r['offline_causal_fps'] / 1e6:.2f} M frames/s | "
        f"{r['online_loop_fps'] / 1e3:.0f} k frames/s | "
        f"{r['offline_causal_fps'] / r['online_loop_fps']:.0f}× | ≥ 1 M frames/s | "
        f"{'yes' if r['offline_causal_fps'] >= 1e6 else '**no**'} |",
        f"| online `push`, median per frame (p99 {r['push_p99_us']:.1f} µs), vs one "
        f"scipy `lfilter` call per frame | {r['push_median_us']:.1f} µs | "
        f"{r['naive_push_median_us']:.1f} µs | "
        f"{r['naive_push_median_us'] / r['push_median_us']:.1f}× | ≤ 20 µs | "
        f"{'yes' if r['push_median_us'] <= 20 else '**no**'} |",
        *_video_rows(r.get("video", {})), ""]
    replace_section("Perception", lines)


if __name__ == "__main__":
    main()
