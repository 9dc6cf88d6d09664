"""semrob's own demonstration format: a folder with a manifest, sensor CSVs and a truth sidecar.

```
demo/
  demonstration.json     manifest (below)
  mocap.csv              time,<entity>_x,<entity>_y,<entity>_z,...   (metres; empty cell = no sample)
  skin.csv               time,<hand>_proximity,<hand>_force,...      (optional; each in [0, 1])
  truth/states.csv       time,hand,motion,acted_on,in_hand           (ground truth; loaders never need it)
  truth/activities.csv   hand,start,end,activity                     (annotator 1)
  truth/activities_annotator2.csv                                    (annotator 2, other boundaries)
  video.avi, video.json  (optional) a rendering and its colour configuration
```

The manifest:

```json
{"format": "semrob-demonstration", "version": 1, "scenario": "sandwich", "name": "...",
 "variation": {"subject": "s1", "speed": "normal", "style": "common", "handedness": "right"},
 "hands": ["left_hand", "right_hand"], "objects": {"bread_1": "semrob:Bread", ...},
 "sensors": [{"name": "mocap", "file": "mocap.csv", "kind": "positions", "rate_hz": 100,
              "clock_offset_s": 0.0}, ...],
 "truth_rate_hz": 100, "seed": 1}
```

Columns are found by name. Every problem is one :class:`DatasetError` naming the file, and the
row or column, and no value is ever filled in: an empty cell stays missing.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from semrob import vocab
from semrob.datasets.files import read_text
from semrob.errors import DatasetError, ValidationError
from semrob.perception.detector import MOTION_NAMES
from semrob.perception.tracks import SensorStream

FORMAT = "semrob-demonstration"
VERSION = 1
MANIFEST = "demonstration.json"
TRUTH_DIR = "truth"
SENSOR_KINDS = ("positions", "skin")
AXES = ("x", "y", "z")


@dataclass
class Demonstration:
    """A demonstration as read: its manifest and its sensor streams (truth not included)."""

    root: Path
    manifest: dict[str, Any]
    streams: list[SensorStream]

    @property
    def hands(self) -> list[str]:
        """The hands (or end effectors) whose states are wanted."""
        return list(self.manifest["hands"])

    @property
    def objects(self) -> dict[str, str]:
        """Object name → ontology class (prefixed name or IRI)."""
        return dict(self.manifest["objects"])

    @property
    def rate(self) -> float:
        """The rate of the common timeline: the fastest positions sensor's."""
        return max(float(s["rate_hz"]) for s in self.manifest["sensors"]
                   if s["kind"] == "positions")


@dataclass
class Truth:
    """Ground truth states per hand and frame, and two annotators' activity segments."""

    times: np.ndarray
    states: dict[str, list[tuple[str, str, str]]]  # hand → per frame (motion, acted_on, in_hand)
    activities: dict[str, list[tuple[str, float, float, str]]] = field(default_factory=dict)


def check_folder(root: Path | str) -> None:
    """Raise DatasetError unless ``root`` is a folder with a manifest (a cheap first check,
    made before a knowledge base is opened)."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError("no such demonstration folder", where=str(root))
    if not (root / MANIFEST).is_file():
        raise DatasetError(f"not a demonstration folder (no {MANIFEST})", where=str(root))


def _manifest(root: Path) -> dict[str, Any]:
    path = root / MANIFEST
    check_folder(root)
    try:
        manifest = json.loads(read_text(path))
    except json.JSONDecodeError as exc:
        raise DatasetError(f"not JSON: {exc.msg}", where=f"{path}:{exc.lineno}") from None
    if manifest.get("format") != FORMAT:
        raise DatasetError(f"format must be {FORMAT!r}", where=f"{path} key format")
    if manifest.get("version") != VERSION:
        raise DatasetError(f"version {manifest.get('version')!r} is not {VERSION}",
                           where=f"{path} key version")
    for key, kind in (("hands", list), ("objects", dict), ("sensors", list)):
        if not isinstance(manifest.get(key), kind) or not manifest[key]:
            raise DatasetError(f"key {key} must be a non-empty {kind.__name__}",
                               where=f"{path} key {key}")
    for name, cls in manifest["objects"].items():
        # Said here, with the object and the file: later, the command that first asks the
        # ontology about the class would name only the class.
        try:
            vocab.expand(cls if isinstance(cls, str) else "")
        except ValidationError as exc:
            problem = exc.message if isinstance(cls, str) else f"{cls!r} is not a class name"
            raise DatasetError(f"object {name}: {problem}", where=f"{path} key objects") from None
    for i, sensor in enumerate(manifest["sensors"]):
        for key in ("name", "file", "kind", "rate_hz"):
            if key not in sensor:
                raise DatasetError(f"sensor {i} has no {key!r}", where=f"{path} key sensors")
        for key in ("rate_hz", "clock_offset_s"):
            value = sensor.get(key, 0.0)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    value == value and abs(value) != float("inf")):
                raise DatasetError(f"sensor {sensor['name']!r}: {key} must be a number, not "
                                   f"{value!r}", where=f"{path} key sensors")
        if sensor["rate_hz"] <= 0:
            raise DatasetError(f"sensor {sensor['name']!r}: rate_hz must be positive",
                               where=f"{path} key sensors")
        if sensor["kind"] not in SENSOR_KINDS:
            raise DatasetError(f"sensor {sensor['name']!r} has unknown kind {sensor['kind']!r}",
                               where=f"{path} key sensors")
    if not any(s["kind"] == "positions" for s in manifest["sensors"]):
        raise DatasetError("no positions sensor", where=f"{path} key sensors")
    return manifest


def read_demonstration(root: Path | str) -> Demonstration:
    """Read a demonstration folder: manifest and sensor streams, every column by name."""
    root = Path(root)
    manifest = _manifest(root)
    entities = list(manifest["hands"]) + list(manifest["objects"])
    streams = []
    for sensor in manifest["sensors"]:
        path = root / sensor["file"]
        header, times, table = read_table(path)
        channels: dict[str, np.ndarray] = {}
        if sensor["kind"] == "positions":
            for entity in entities:
                cols = [f"{entity}_{a}" for a in AXES]
                present = [c in header for c in cols]
                if any(present) and not all(present):
                    missing = cols[present.index(False)]
                    raise DatasetError(f"column {missing} missing (the others of {entity} are "
                                       "there)", where=str(path))
                if all(present):
                    channels[entity] = np.column_stack([table[:, header[c]] for c in cols])
            unknown = [h for h in header if h != "time"
                       and h.rsplit("_", 1)[0] not in entities]
            if unknown:
                raise DatasetError(f"column {unknown[0]} names no hand or object of the "
                                   "manifest", where=str(path))
        else:
            for hand in manifest["hands"]:
                cols = (f"{hand}_proximity", f"{hand}_force")
                if all(c in header for c in cols):
                    channels[f"{hand}.skin"] = (table[:, header[cols[0]]]
                                                + table[:, header[cols[1]]]) / 2.0
        if not channels:
            raise DatasetError(f"no columns for the manifest's hands or objects in sensor "
                               f"{sensor['name']!r}", where=str(path))
        streams.append(SensorStream(name=sensor["name"], times=times, channels=channels,
                                    clock_offset=float(sensor.get("clock_offset_s", 0.0)),
                                    source=str(path)).checked())
    seen = {name for s in streams for name in s.channels}
    for hand in manifest["hands"]:
        if hand not in seen:
            raise DatasetError(f"no positions of hand {hand!r} in any sensor", where=str(root))
    return Demonstration(root=root, manifest=manifest, streams=streams)


def read_table(path: Path) -> tuple[dict[str, int], np.ndarray, np.ndarray]:
    """A numeric CSV with a ``time`` column: (header → column, times, values); empty = NaN."""
    if not path.is_file():
        raise DatasetError("missing file", where=str(path))
    with io.StringIO(read_text(path), newline="") as fh:
        reader = csv.reader(fh)
        header_row = next(reader, None)
        if not header_row:
            raise DatasetError("empty file", where=str(path))
        header = {name.strip(): i for i, name in enumerate(header_row)}
        if len(header) != len(header_row):
            raise DatasetError("a column name appears twice", where=f"{path}:1")
        if "time" not in header:
            raise DatasetError("no time column", where=f"{path}:1")
        rows = []
        for line, cells in enumerate(reader, 2):
            if not cells:
                continue
            if len(cells) != len(header_row):
                raise DatasetError(f"{len(cells)} values for {len(header_row)} columns",
                                   where=f"{path}:{line}")
            row = []
            for name, cell in zip(header_row, cells):
                cell = cell.strip()
                if cell == "":
                    row.append(np.nan)
                    continue
                try:
                    row.append(float(cell))
                except ValueError:
                    raise DatasetError(f"{cell!r} is not a number", where=f"{path}:{line} "
                                       f"column {name.strip()}") from None
            rows.append(row)
    if not rows:
        raise DatasetError("no data rows", where=str(path))
    table = np.array(rows, dtype=np.float64)
    return header, table[:, header["time"]], table


def write_table(path: Path, columns: dict[str, np.ndarray]) -> None:
    """Write a numeric CSV (NaN as an empty cell), columns in the order given."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=np.float64) for n in names])
    with path.open("w", encoding="utf-8", newline="") as fh:
        fh.write(",".join(names) + "\n")
        for row in data:
            fh.write(",".join("" if v != v else f"{v:.6g}" for v in row) + "\n")


def write_manifest(root: Path, manifest: dict[str, Any]) -> None:
    """Write ``demonstration.json``."""
    full = {"format": FORMAT, "version": VERSION, **manifest}
    (root / MANIFEST).write_text(json.dumps(full, indent=2) + "\n", encoding="utf-8")


def write_truth(root: Path, truth: Truth) -> None:
    """Write the ground-truth sidecar (states per frame, each annotator's segments)."""
    folder = root / TRUTH_DIR
    folder.mkdir(exist_ok=True)
    with (folder / "states.csv").open("w", encoding="utf-8", newline="") as fh:
        fh.write("time,hand,motion,acted_on,in_hand\n")
        for hand, states in truth.states.items():
            for t, (m, oa, oh) in zip(truth.times, states):
                fh.write(f"{t:.6g},{hand},{m},{oa},{oh}\n")
    for annotator, segments in truth.activities.items():
        name = "activities.csv" if annotator == "annotator1" else f"activities_{annotator}.csv"
        with (folder / name).open("w", encoding="utf-8", newline="") as fh:
            fh.write("hand,start,end,activity\n")
            for hand, start, end, activity in segments:
                fh.write(f"{hand},{start:.6g},{end:.6g},{activity}\n")


TRUTH_MOTIONS = tuple(MOTION_NAMES.values())  # the detector's motions, "unknown" included


def _truth_rows(path: Path, columns: tuple[str, ...]):
    """(row number, row) of a truth CSV, its header checked."""
    with io.StringIO(read_text(path), newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in columns if c not in (reader.fieldnames or ())]
        if missing:
            raise DatasetError(f"no column {missing[0]!r}", where=f"{path}:1")
        for number, row in enumerate(reader, start=2):
            yield number, row


def _number(text: str | None, path: Path, number: int, column: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise DatasetError(f"{column} {text!r} is not a number", where=f"{path}:{number}") from None
    if not np.isfinite(value):
        raise DatasetError(f"{column} {text!r} is not finite", where=f"{path}:{number}")
    return value


def has_truth(root: Path | str) -> bool:
    """Whether a demonstration folder carries a ground-truth sidecar (annotated recordings do;
    an incomplete one is still one, for read_truth to say what it lacks)."""
    return (Path(root) / TRUTH_DIR).exists()


def read_truth(root: Path | str) -> Truth:
    """Read the ground-truth sidecar of a generated demonstration, checked against its manifest.

    Every hand has one row per frame, at the same times; hands and objects are those the
    manifest declares (``none`` for no object); motions are the detector's.
    """
    root = Path(root)
    manifest = _manifest(root)
    hands, objects = set(manifest["hands"]), set(manifest["objects"]) | {"none"}
    folder = root / TRUTH_DIR
    path = folder / "states.csv"
    if not path.is_file():
        raise DatasetError("no ground truth (truth/states.csv)", where=str(root))
    states: dict[str, list[tuple[str, str, str]]] = {}
    times: dict[str, list[float]] = {}
    for number, row in _truth_rows(path, ("time", "hand", "motion", "acted_on", "in_hand")):
        hand, motion = row["hand"], row["motion"]
        if hand not in hands:
            raise DatasetError(f"hand {hand!r} is not one of the manifest's hands "
                               f"({', '.join(sorted(hands))})", where=f"{path}:{number}")
        if motion not in TRUTH_MOTIONS:
            raise DatasetError(f"motion {motion!r} is not one of {', '.join(TRUTH_MOTIONS)}",
                               where=f"{path}:{number}")
        for column in ("acted_on", "in_hand"):
            if row[column] not in objects:
                raise DatasetError(f"{column} names {row[column]!r}, which the manifest does "
                                   "not declare", where=f"{path}:{number}")
        time = _number(row["time"], path, number, "time")
        column = times.setdefault(hand, [])
        if column and not time > column[-1]:
            # As the sensor streams are: a segment would otherwise end before it starts.
            raise DatasetError(f"time goes backwards (or repeats) for {hand}: {row['time']} "
                               f"after {column[-1]:g}", where=f"{path}:{number}")
        states.setdefault(hand, []).append((motion, row["acted_on"], row["in_hand"]))
        column.append(time)
    missing = sorted(hands - set(states))
    if missing:
        raise DatasetError(f"no states of {missing[0]}", where=str(path))
    first_hand = next(iter(times))
    for hand, column in times.items():
        if column != times[first_hand]:
            raise DatasetError(f"hand {hand} has other frames than {first_hand} ({len(column)} "
                               f"rows against {len(times[first_hand])}): every hand needs one "
                               "row per frame", where=str(path))
    activities = {}
    for file in sorted(folder.glob("activities*.csv")):
        annotator = "annotator1" if file.stem == "activities" else file.stem.split("_", 1)[1]
        segments = []
        for number, r in _truth_rows(file, ("hand", "start", "end", "activity")):
            if r["hand"] not in hands:
                raise DatasetError(f"hand {r['hand']!r} is not one of the manifest's hands",
                                   where=f"{file}:{number}")
            start, end = (_number(r["start"], file, number, "start"),
                          _number(r["end"], file, number, "end"))
            if end < start:
                raise DatasetError(f"the segment ends ({end:g} s) before it starts ({start:g} s)",
                                   where=f"{file}:{number}")
            segments.append((r["hand"], start, end, r["activity"]))
        activities[annotator] = segments
    return Truth(times=np.array(times[first_hand]), states=states, activities=activities)
