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
import math
import re
from collections.abc import Iterator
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
# Motion capture and robot joint logs run at a few hundred Hz, a few kHz at most; a faster
# rate is a slip (a period, or kHz written as Hz). The common timeline runs at the fastest
# rate: at 10 kHz it takes 14 MB per tracked thing and minute recorded, at 1 MHz 1.4 GB.
MAX_RATE_HZ = 10_000.0
NO_OBJECT = "none"  # what the states name when a hand acts on or holds nothing
# Numbers as a CSV holds them: plain decimals. float() also reads "1_000" (refused by the ARFF
# and TUM Kitchen readers too), "nan" and "inf"; here an empty cell is the one missing value.
DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
# Positions are metres about a workspace and skin readings lie in [0, 1]: a magnitude beyond
# 1000 km is a unit slip or a sentinel (1e308), never a place. The detector squares and
# differentiates positions, and such values overflow there: warnings, then nonsense states.
MAX_VALUE = 1e6
# Clocks count seconds. Unix time (1.7e9 s) fits; milliseconds or nanoseconds since 1970 read
# as seconds do not, and differences of times near the float limit overflow.
MAX_TIME_S = 1e10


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
    except RecursionError:
        raise DatasetError("not JSON a manifest can be: nested too deeply",
                           where=str(path)) from None
    except ValueError as exc:  # an integer longer than Python converts
        raise DatasetError(f"not JSON a manifest can be: {str(exc).split(';')[0]}",
                           where=str(path)) from None
    if not isinstance(manifest, dict):
        raise DatasetError(f"the manifest must be a JSON object, not {_shown(manifest)}",
                           where=str(path))
    if manifest.get("format") != FORMAT:
        raise DatasetError(f"format must be {FORMAT!r}", where=f"{path} key format")
    version = manifest.get("version")
    if isinstance(version, bool) or version != VERSION:  # true == 1 in Python, not in JSON
        raise DatasetError(f"version {_shown(version)} is not {VERSION}",
                           where=f"{path} key version")
    for key, kind in (("hands", list), ("objects", dict), ("sensors", list)):
        if not isinstance(manifest.get(key), kind) or not manifest[key]:
            raise DatasetError(f"key {key} must be a non-empty {kind.__name__}",
                               where=f"{path} key {key}")
    _check_descriptions(manifest, path)
    _check_entities(manifest, path)
    for i, sensor in enumerate(manifest["sensors"]):
        _check_sensor(sensor, f"{path} key sensors[{i}]")
    if not any(s["kind"] == "positions" for s in manifest["sensors"]):
        raise DatasetError("no positions sensor", where=f"{path} key sensors")
    return manifest


def _shown(value: Any) -> str:
    """A JSON value as the manifest spells it, cut short for a one-line message."""
    text = json.dumps(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _text(value: Any, what: str, where: str) -> str:
    """``value`` if it is a non-empty string, else a DatasetError saying what it must be."""
    if not isinstance(value, str) or not value.strip():
        raise DatasetError(f"{what} must be a non-empty string, not {_shown(value)}",
                           where=where)
    return value


def _finite(value: Any, what: str, where: str) -> float:
    """``value`` as a float if it is a finite JSON number, else a DatasetError."""
    try:
        # JSON has integers of any length; beyond a float's range they are no usable number.
        number = float(value) if isinstance(value, (int, float)) else None
    except OverflowError:
        number = None
    if isinstance(value, bool) or number is None or not math.isfinite(number):
        raise DatasetError(f"{what} must be a number, not {_shown(value)}", where=where)
    return number


def _check_descriptions(manifest: dict[str, Any], path: Path) -> None:
    """The optional keys that describe a demonstration have the types the format gives."""
    for key in ("scenario", "name"):
        if key in manifest:
            _text(manifest[key], key, f"{path} key {key}")
    if "seed" in manifest and (isinstance(manifest["seed"], bool)
                               or not isinstance(manifest["seed"], int)):
        raise DatasetError(f"seed must be a whole number, not {_shown(manifest['seed'])}",
                           where=f"{path} key seed")
    if "variation" in manifest and not isinstance(manifest["variation"], dict):
        raise DatasetError(f"variation must be an object, not {_shown(manifest['variation'])}",
                           where=f"{path} key variation")
    if "truth_rate_hz" in manifest:
        _rate(manifest["truth_rate_hz"], "truth_rate_hz", f"{path} key truth_rate_hz")
    if "video" in manifest:
        video = manifest["video"]
        if not isinstance(video, dict):
            raise DatasetError(f"video must be an object, not {_shown(video)}",
                               where=f"{path} key video")
        for key in ("file", "config"):
            _text(video.get(key), key, f"{path} key video")


def _check_entities(manifest: dict[str, Any], path: Path) -> None:
    """Hands are distinct names; objects map distinct names to class names."""
    hands = manifest["hands"]
    for i, hand in enumerate(hands):
        _text(hand, f"hand {i}", f"{path} key hands")
        if hands.index(hand) != i:
            raise DatasetError(f"hand {hand!r} is listed twice", where=f"{path} key hands")
    for name, cls in manifest["objects"].items():
        _text(name, "an object's name", f"{path} key objects")
        _text(cls, f"the class of object {name!r}", f"{path} key objects")
        if name == NO_OBJECT:
            # The states would read every "no object" as this object, and this object as none.
            raise DatasetError(f"no object may be named {NO_OBJECT!r}: that is the states' "
                               "word for no object", where=f"{path} key objects")
        if name in hands:
            raise DatasetError(f"{name!r} is both a hand and an object",
                               where=f"{path} key objects")
        try:
            # Said here, with the object and the file: later, the command that first asks the
            # ontology about the class would name only the class.
            vocab.expand(cls)
        except ValidationError as exc:
            raise DatasetError(f"object {name}: {exc.message}", where=f"{path} key objects"
                               ) from None


def _check_sensor(sensor: Any, where: str) -> None:
    """One entry of ``sensors``: an object with every key it needs, each of its type."""
    if not isinstance(sensor, dict):
        raise DatasetError(f"a sensor must be an object, not {_shown(sensor)}", where=where)
    for key in ("name", "file", "kind", "rate_hz"):
        if key not in sensor:
            raise DatasetError(f"sensor has no {key!r}", where=where)
    for key in ("name", "file", "kind"):
        _text(sensor[key], key, where)
    if sensor["kind"] not in SENSOR_KINDS:
        raise DatasetError(f"sensor {sensor['name']!r} has unknown kind {sensor['kind']!r}",
                           where=where)
    _rate(sensor["rate_hz"], "rate_hz", where)
    offset = _finite(sensor.get("clock_offset_s", 0.0), "clock_offset_s", where)
    if abs(offset) > MAX_TIME_S:
        raise DatasetError(f"clock_offset_s {_shown(offset)} is beyond ±{MAX_TIME_S:g} s "
                           "(offsets are seconds)", where=where)


def _rate(value: Any, what: str, where: str) -> float:
    """A sampling rate: a finite number above zero and at most ``MAX_RATE_HZ``."""
    rate = _finite(value, what, where)
    if not 0 < rate <= MAX_RATE_HZ:
        raise DatasetError(f"{what} must be above 0 and at most {MAX_RATE_HZ:g} Hz, not "
                           f"{_shown(value)}", where=where)
    return rate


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
                    channels[entity] = np.column_stack([_column(table, header, c, path)
                                                        for c in cols])
            unknown = [h for h in header if h != "time"
                       and h.rsplit("_", 1)[0] not in entities]
            if unknown:
                raise DatasetError(f"column {unknown[0]} names no hand or object of the "
                                   "manifest", where=str(path))
        else:
            for hand in manifest["hands"]:
                cols = (f"{hand}_proximity", f"{hand}_force")
                if all(c in header for c in cols):
                    channels[f"{hand}.skin"] = (_column(table, header, cols[0], path)
                                                + _column(table, header, cols[1], path)) / 2.0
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


def _column(table: np.ndarray, header: dict[str, int], name: str, path: Path) -> np.ndarray:
    """One column of a sensor CSV that a channel is made of; it must have a value somewhere."""
    values = table[:, header[name]]
    if not np.isfinite(values).any():
        # A channel is resampled from its rows with every column known: with this one empty,
        # there are none.
        raise DatasetError(f"column {name} has no values", where=str(path))
    return values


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
                name, cell = name.strip(), cell.strip()
                row.append(np.nan if cell == "" else _cell(cell, name, f"{path}:{line}"))
            rows.append(row)
    if not rows:
        raise DatasetError("no data rows", where=str(path))
    table = np.array(rows, dtype=np.float64)
    return header, table[:, header["time"]], table


def _cell(text: str, column: str, where: str) -> float:
    """A number of a sensor CSV: a plain decimal, within the bounds of its column."""
    where = f"{where} column {column}"
    if not DECIMAL.fullmatch(text):
        raise DatasetError(f"{text!r} is not a number", where=where)
    value = float(text)
    if column == "time":
        if not abs(value) <= MAX_TIME_S:
            raise DatasetError(f"{text!r} is beyond ±{MAX_TIME_S:g} s (times are seconds)",
                               where=where)
    elif not abs(value) <= MAX_VALUE:
        raise DatasetError(f"{text!r} is beyond ±{MAX_VALUE:g}, more than any position in "
                           "metres or skin reading", where=where)
    return value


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


def _truth_rows(path: Path, columns: tuple[str, ...]) -> Iterator[tuple[int, dict[str, str]]]:
    """(line number, row) of a truth CSV, its header checked and every row as long as it."""
    with io.StringIO(read_text(path), newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in columns if c not in (reader.fieldnames or ())]
        if missing:
            raise DatasetError(f"no column {missing[0]!r}", where=f"{path}:1")
        for row in reader:
            # DictReader fills a short row with None and keeps a long one's rest under None.
            if None in row or None in row.values():
                cells = (sum(v is not None for k, v in row.items() if k is not None)
                         + len(row.get(None) or ()))
                raise DatasetError(f"{cells} values for {len(reader.fieldnames)} columns",
                                   where=f"{path}:{reader.line_num}")
            yield reader.line_num, row


def _number(text: str, path: Path, number: int, column: str) -> float:
    """A time of a truth CSV, in seconds: a plain decimal within ``MAX_TIME_S``."""
    if not DECIMAL.fullmatch(text.strip()):
        raise DatasetError(f"{column} {text!r} is not a number", where=f"{path}:{number}")
    value = float(text)
    if not abs(value) <= MAX_TIME_S:
        raise DatasetError(f"{column} {text!r} is beyond ±{MAX_TIME_S:g} s (times are seconds)",
                           where=f"{path}:{number}")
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
    hands, objects = set(manifest["hands"]), set(manifest["objects"]) | {NO_OBJECT}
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
            if not r["activity"].strip():
                raise DatasetError("the segment names no activity", where=f"{file}:{number}")
            segments.append((r["hand"], start, end, r["activity"]))
        activities[annotator] = segments
    return Truth(times=np.array(times[first_hand]), states=states, activities=activities)
