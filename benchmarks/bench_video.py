#!/usr/bin/env python3
"""Video tracking benchmark: frames per second of ``track_video`` against a straightforward tracker.

    python benchmarks/bench_video.py [--frames 300] [--repeats 3]

Renders a 640×480 MJPG video (two hands, three objects of two classes, one carried, one leaving
the frame and coming back), then times on one thread (``cv2.setNumThreads(1)``), best of
``--repeats``, interleaved so load bursts hit all alike:

- semrob: ``track_video`` as shipped (colour work on a frame reduced 2× per side by nearest
  neighbour, one HSV conversion per frame, blobs labelled only in the box around each mask's
  set pixels with the BBDT/Grana algorithm);
- semrob at full resolution (``downscale=1``), to show what the reduction buys;
- the straightforward tracker: full resolution, an HSV conversion per colour, a 5×5 opening,
  ``cv2.connectedComponentsWithStats`` over the whole mask; the same association code, so only
  detection differs;
- decoding alone (``VideoCapture.read`` in a loop), the floor under every tracker.

Each tracker's mean error against the true centres (frames where the entity is wholly in view)
is recorded beside its speed. Prints a Markdown table and writes ``results/video.json``. Target:
≥ 100 frames per second.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import cv2  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))

from semrob.perception import video  # noqa: E402

W, H, FPS = 640, 480, 30.0
TARGET_FPS = 100.0


def scene(n: int) -> dict[str, tuple[str, np.ndarray, int]]:
    """Name -> (class, (n, 2) true centres, radius): hands circling and carrying, an orange away."""
    t = np.arange(n) / n
    left = np.c_[110 + 40 * np.sin(6 * np.pi * t), 330 + 30 * np.cos(6 * np.pi * t)]
    # The right hand goes back and forth between the first orange's rest place and a drop place,
    # carrying it on the way there.
    phase = (t * 3) % 1.0
    pick, drop = np.array([260.0, 268.0]), np.array([400.0, 298.0])
    right = pick + (drop - pick) * (0.5 - 0.5 * np.cos(2 * np.pi * phase))[:, None]
    grip = np.array([0.0, -48.0])
    orange_1 = right + grip
    x2 = 540 + 180 * np.clip(np.sin(2 * np.pi * t) * 1.5, 0, 1)  # out of frame around t = 0.25
    orange_2 = np.c_[x2, np.full(n, 120.0)]
    box = np.tile((470.0, 360.0), (n, 1))
    return {"left_hand": ("hand", left, 26), "right_hand": ("hand", right, 26),
            "orange_1": ("orange", orange_1, 18), "orange_2": ("orange", orange_2, 18),
            "box_1": ("box", box, 30)}


def config(downscale: int = 2) -> video.VideoConfig:
    """The tracker's configuration for :func:`scene`."""
    return video.VideoConfig(objects={"orange": video.PALETTE["yellow"][0],
                                      "box": video.PALETTE["blue"][0]},
                             counts={"orange": 2}, downscale=downscale)


def naive_detector(cfg: video.VideoConfig) -> video.Detector:
    """Full resolution, HSV conversion per colour, everything recomputed per class."""
    kernel = np.ones((5, 5), np.uint8)
    ranges = [(label, colour, cfg.count(label)) for label, colour in cfg.objects.items()]
    ranges.append((video.HAND, cfg.skin, cfg.hands))

    def detect(frame: np.ndarray) -> dict[str, video.Blobs]:
        out = {}
        for label, colour, keep in ranges:
            hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
            mask = cv2.morphologyEx(colour.mask(hsv), cv2.MORPH_OPEN, kernel)
            _, _, stats, centroids = cv2.connectedComponentsWithStats(mask)
            areas = stats[1:, cv2.CC_STAT_AREA].astype(float)
            order = [i for i in np.argsort(-areas) if areas[i] >= cfg.min_area][:keep]
            out[label] = (centroids[1:][order], areas[order])
        return out

    return detect


def decode_only(path: Path) -> int:
    """Frames read by ``VideoCapture`` alone."""
    capture = cv2.VideoCapture(str(path))
    n, frame = 0, None
    while True:
        ok, frame = capture.read(frame)
        if not ok:
            break
        n += 1
    capture.release()
    return n


def mean_error(tracks: video.VideoTracks, truth: dict) -> float:
    """Mean pixel distance to the true centres over frames where each entity is wholly in view."""
    errors = []
    for name, (_, xy, r) in truth.items():
        inside = (xy[:, 0] - r >= 0) & (xy[:, 0] + r <= W - 2)
        errors.append(np.linalg.norm(tracks.positions[name][inside] - xy[inside], axis=1))
    return float(np.mean(np.concatenate(errors)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "video.json")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    load_start = os.getloadavg()[0]

    truth = scene(args.frames)
    colours = {"orange": video.PALETTE["yellow"][1], "box": video.PALETTE["blue"][1],
               "hand": video.SKIN_BGR}
    entities = [video.RenderEntity(name, "hand" if cls == "hand" else "object", colours[cls], r, xy)
                for name, (cls, xy, r) in truth.items()]
    runs = {
        "semrob": lambda p: video.track_video(p, config()),
        "semrob_full_resolution": lambda p: video.track_video(p, config(downscale=1)),
        "straightforward": lambda p: video._track(p, config(downscale=1),
                                                  naive_detector(config(downscale=1))),
        "decode_only": decode_only,
    }
    best = {k: float("inf") for k in runs}
    errors = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = video.render_video(Path(tmp) / "bench.avi", entities=entities, size=(W, H), fps=FPS)
        size_mb = path.stat().st_size / 1e6
        for _ in range(args.repeats):
            for name, run in runs.items():
                t0 = time.perf_counter()
                result = run(path)
                best[name] = min(best[name], time.perf_counter() - t0)
                if isinstance(result, video.VideoTracks):
                    errors[name] = mean_error(result, truth)
    fps = {k: args.frames / v for k, v in best.items()}
    result = {
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "opencv": cv2.__version__, "numpy": np.__version__, "threads": 1,
                    "load_start": load_start, "load_end": os.getloadavg()[0]},
        "video": {"frames": args.frames, "size": [W, H], "codec": "MJPG", "mb": size_mb},
        "repeats": args.repeats, "best_s": best, "fps": fps, "mean_error_px": errors,
        "ratio_semrob_vs_straightforward": fps["semrob"] / fps["straightforward"],
        "target_fps": TARGET_FPS, "target_met": fps["semrob"] >= TARGET_FPS,
    }
    args.out.parent.mkdir(exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(table(result))


def table(r: dict) -> str:
    """The Markdown section for RESULTS.md."""
    fps, err = r["fps"], r["mean_error_px"]
    m = r["machine"]
    rows = [
        "## Video tracking (`benchmarks/bench_video.py`)", "",
        f"Run {r['when']}: {r['video']['frames']} frames of 640×480 MJPG, one OpenCV thread, "
        f"best of {r['repeats']}; OpenCV {m['opencv']}, {m['cpus']} cores, load average "
        f"{m['load_start']:.2f} at start, {m['load_end']:.2f} at end.", "",
        "| tracker | frames/s | mean error (px) | vs straightforward |", "|---|---|---|---|",
    ]
    labels = {"semrob": "semrob `track_video` (2× reduced colour work, one HSV conversion, "
                        "labelling in the mask's box)",
              "semrob_full_resolution": "semrob, `downscale=1` (the rest as shipped)",
              "straightforward": "straightforward (full size, HSV per colour)",
              "decode_only": "decoding alone (floor)"}
    for key, label in labels.items():
        e = f"{err[key]:.2f}" if key in err else "—"
        rows.append(f"| {label} | {fps[key]:.0f} | {e} | "
                    f"{fps[key] / fps['straightforward']:.2f}× |")
    met = "met" if r["target_met"] else "**not met**"
    rows += ["", f"Target ≥ {r['target_fps']:.0f} frames/s: {met} "
             f"({fps['semrob']:.0f} frames/s, {r['ratio_semrob_vs_straightforward']:.2f}× the "
             "straightforward tracker).", ""]
    return "\n".join(rows)


if __name__ == "__main__":
    main()
