"""The TUM Kitchen Data Set (Tenorth, Bandouch, Beetz 2009): full-body poses and per-frame labels.

One episode is a folder with two comma-separated files, joined on the frame number ``instance``:

- ``poses.csv``, header ``instance,time,<PART>X,<PART>Y,<PART>Z,...`` for the 28 tracked body
  parts of :data:`BODY_PARTS`, positions in millimetres (returned in metres). The time column
  is in seconds in some exports and in microseconds in others; the reader decides from the
  median step between frames (over 1000 means microseconds) and records which it found.
- ``labels.csv``, header ``instance,lefthand,righthand,trunk``, one KnowRob-style activity label
  per body region and frame (``Reaching``, ``TakingSomething``, ``CarryingWhileLocomoting``...).

Columns are found by header name, never by position. Malformed input (a missing column, a cell
that is not a number, a row of the wrong width, a repeated frame, time running backwards) raises
one :class:`~semrob.errors.DatasetError` with the file, row and column. An empty position cell is
a tracking dropout and becomes NaN. What is unusual but usable is reported as a :class:`Quirk`
and never filled in: labels with no semrob class (``ClosingADoor``, trunk locomotion labels) keep
their raw text and get canonical None; frames present in only one file are left out of the
joined episode.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from semrob.datasets.cy101 import Quirk
from semrob.datasets.labels import UNMAPPED_ACTIVITIES, lookup_activity, normalise_label
from semrob.errors import DatasetError

POSES_FILE = "poses.csv"
LABELS_FILE = "labels.csv"
INSTANCE, TIME = "instance", "time"
LABEL_COLUMNS = ("lefthand", "righthand", "trunk")
AXES = ("X", "Y", "Z")

# The 28 body parts of the real data, in the order of its files (German abbreviations of the
# tracker's model). HAL/HAR are the hands, FIL/FIR the fingertips.
BODY_PARTS: tuple[str, ...] = (
    "BEC", "ULW", "OLW", "UBW", "OBW", "UHW", "BRK", "OHW", "KO", "SEH", "OSL", "USL", "FUL",
    "FBL", "OSR", "USR", "FUR", "FBR", "SBL", "OAL", "UAL", "HAL", "FIL", "SBR", "OAR", "UAR",
    "HAR", "FIR",
)
HANDS = ("HAL", "HAR")
FINGERTIPS = ("FIL", "FIR")

MM_PER_M = 1000.0
# A median frame step above this cannot be seconds (the tracker runs at 25 Hz): microseconds.
MICROSECOND_STEP_THRESHOLD = 1000.0
_UNMAPPED_KEYS = {normalise_label(s) for s in UNMAPPED_ACTIVITIES}


@dataclass
class Poses:
    """Body-part positions per frame, in metres and seconds."""

    instances: np.ndarray  # (n,) int64 frame numbers
    time: np.ndarray  # (n,) float64 seconds
    parts: list[str]
    positions: np.ndarray  # (n, len(parts), 3) float64 metres, NaN where the tracker gave none
    time_unit_in_file: str = "s"  # "s" or "us": what the time column was found to hold

    def part(self, name: str) -> np.ndarray:
        """The (n, 3) trajectory of one body part."""
        if name not in self.parts:
            raise DatasetError(f"no body part {name!r}; loaded: {', '.join(self.parts)}",
                               where="poses")
        return self.positions[:, self.parts.index(name)]

    def subset(self, rows: np.ndarray) -> "Poses":
        """The same poses restricted to some frames (an index or boolean array)."""
        return Poses(self.instances[rows], self.time[rows], list(self.parts),
                     self.positions[rows], self.time_unit_in_file)


@dataclass
class Labels:
    """Per-frame activity labels of the left hand, right hand and trunk, raw and canonical."""

    instances: np.ndarray  # (n,) int64 frame numbers
    raw: dict[str, np.ndarray]  # column → (n,) labels as written, dtype object
    canonical: dict[str, np.ndarray]  # column → (n,) semrob class names or None, dtype object
    quirks: list[Quirk] = field(default_factory=list)

    @property
    def lefthand(self) -> np.ndarray:
        """Canonical labels of the left hand."""
        return self.canonical["lefthand"]

    @property
    def righthand(self) -> np.ndarray:
        """Canonical labels of the right hand."""
        return self.canonical["righthand"]

    @property
    def trunk(self) -> np.ndarray:
        """Canonical labels of the trunk."""
        return self.canonical["trunk"]

    def subset(self, rows: np.ndarray) -> "Labels":
        """The same labels restricted to some frames (quirks kept)."""
        return Labels(self.instances[rows], {c: v[rows] for c, v in self.raw.items()},
                      {c: v[rows] for c, v in self.canonical.items()}, list(self.quirks))


@dataclass
class TumKitchen:
    """One episode: poses and labels on the same frames, and the report of what did not join."""

    root: Path
    poses: Poses
    labels: Labels  # row i labels frame poses.instances[i]
    quirks: list[Quirk] = field(default_factory=list)


# --- reading ---------------------------------------------------------------------------------

def _read_table(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    if not path.is_file():
        raise DatasetError("missing file", where=str(path))
    lines: list[tuple[int, list[str]]] = []
    with path.open(encoding="utf-8-sig", newline="") as fh:
        reader = csv.reader(fh, strict=True)  # a stray quote is an error, not a mangled cell
        try:
            for cells in reader:
                lines.append((reader.line_num, cells))
        except csv.Error as exc:
            raise DatasetError(f"not readable as CSV: {exc}",
                               where=f"{path}:{reader.line_num}") from None
        except UnicodeDecodeError as exc:
            raise DatasetError(f"not UTF-8 text ({exc.reason} at byte {exc.start})",
                               where=str(path)) from None
    lines = [(row, cells) for row, cells in lines if any(c.strip() for c in cells)]
    if not lines:
        raise DatasetError("empty file: no header", where=f"{path}:1")
    header_row, header = lines[0]
    header = [c.strip() for c in header]
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise DatasetError(f"column {name!r} appears twice in the header",
                               where=f"{path}:{header_row}")
        seen.add(name)
    body = []
    for row, cells in lines[1:]:
        if len(cells) != len(header):
            raise DatasetError(f"{len(cells)} cells, but the header has {len(header)} columns",
                               where=f"{path}:{row}")
        body.append((row, [c.strip() for c in cells]))
    return header, body


def _column(header: list[str], name: str, path: Path) -> int:
    try:
        return header.index(name)
    except ValueError:
        raise DatasetError(f"missing column {name!r}", where=f"{path} column {name}") from None


def _number(text: str, path: Path, row: int, column: str, *, allow_empty: bool) -> float:
    if not text or text.lower() == "nan":
        if allow_empty:
            return math.nan
        raise DatasetError(f"no value in the {column!r} cell", where=f"{path}:{row}:{column}")
    try:
        if "_" in text:  # float() takes "1_000"; a CSV number does not
            raise ValueError
        value = float(text)
    except ValueError:
        raise DatasetError(f"{text!r} is not a number", where=f"{path}:{row}:{column}") from None
    if math.isinf(value):
        raise DatasetError(f"{text!r} is not a finite number", where=f"{path}:{row}:{column}")
    return value


def _instance(text: str, path: Path, row: int) -> int:
    value = _number(text, path, row, INSTANCE, allow_empty=False)
    if not value.is_integer():
        raise DatasetError(f"{text!r} is not a frame number", where=f"{path}:{row}:{INSTANCE}")
    return int(value)


def _check_unique(instances: list[int], rows: list[int], path: Path) -> None:
    first: dict[int, int] = {}
    for instance, row in zip(instances, rows):
        if instance in first:
            raise DatasetError(f"instance {instance} repeats row {first[instance]}",
                               where=f"{path}:{row}:{INSTANCE}")
        first[instance] = row


def _parts_in_header(header: list[str], path: Path) -> list[str]:
    parts: list[str] = []
    for name in header:
        if name in (INSTANCE, TIME):
            continue
        part, axis = name[:-1], name[-1:]
        if axis not in AXES or not part:
            raise DatasetError(f"column {name!r} is not <PART>X/Y/Z (pass parts= to read only "
                               "named parts)", where=f"{path} column {name}")
        if part not in parts:
            parts.append(part)
    for part in parts:
        for axis in AXES:
            _column(header, part + axis, path)
    return parts


def read_poses(path: Path | str, parts: Sequence[str] | None = None) -> Poses:
    """Read ``poses.csv``: the named body parts (default: every part in the file) in metres.

    Time is returned in seconds: when the median step between frames exceeds 1000 the column
    is taken to be in microseconds and divided by 10^6 (``Poses.time_unit_in_file`` says which).
    """
    path = Path(path)
    header, body = _read_table(path)
    i_instance, i_time = _column(header, INSTANCE, path), _column(header, TIME, path)
    chosen = _parts_in_header(header, path) if parts is None else list(parts)
    if len(set(chosen)) != len(chosen):
        raise DatasetError(f"a body part is asked for twice: {chosen}", where=str(path))
    columns = [[_column(header, p + axis, path) for axis in AXES] for p in chosen]
    n = len(body)
    instances = np.empty(n, dtype=np.int64)
    time = np.empty(n)
    positions = np.empty((n, len(chosen), 3))
    for k, (row, cells) in enumerate(body):
        instances[k] = _instance(cells[i_instance], path, row)
        time[k] = _number(cells[i_time], path, row, TIME, allow_empty=False)
        if k and time[k] < time[k - 1]:
            raise DatasetError(f"time goes backwards: {cells[i_time]} after "
                               f"{float(time[k - 1])!r}", where=f"{path}:{row}:{TIME}")
        for j, part_columns in enumerate(columns):
            for a, c in enumerate(part_columns):
                positions[k, j, a] = _number(cells[c], path, row, header[c], allow_empty=True)
    _check_unique(instances.tolist(), [row for row, _ in body], path)
    unit = "s"
    if n > 1 and float(np.median(np.diff(time))) > MICROSECOND_STEP_THRESHOLD:
        time = time / 1e6
        unit = "us"
    return Poses(instances=instances, time=time, parts=chosen, positions=positions / MM_PER_M,
                 time_unit_in_file=unit)


def labels_from_raw(instances: Sequence[int], columns: Mapping[str, Sequence[str]],
                    file: str = LABELS_FILE, rows: Sequence[int] | None = None) -> Labels:
    """Labels from raw label texts per column; unmapped labels are reported, canonical None."""
    missing = [c for c in LABEL_COLUMNS if c not in columns]
    if missing:
        raise DatasetError(f"missing label column {missing[0]!r}", where=f"{file} column "
                           f"{missing[0]}")
    n = len(instances)
    rows = list(rows) if rows is not None else list(range(2, n + 2))
    quirks: list[Quirk] = []
    raw: dict[str, np.ndarray] = {}
    canonical: dict[str, np.ndarray] = {}
    for column in LABEL_COLUMNS:
        texts = list(columns[column])
        if len(texts) != n:
            raise DatasetError(f"{len(texts)} labels for {n} instances", where=f"{file} column "
                               f"{column}")
        mapped = np.empty(n, dtype=object)
        unmapped: dict[str, list[int]] = {}
        for k, text in enumerate(texts):
            mapped[k] = lookup_activity(text) if text else None
            if mapped[k] is None:
                unmapped.setdefault(text, []).append(rows[k])
        for text, where in unmapped.items():
            if not text:
                kind, detail = "unlabelled frame", "empty label"
            elif normalise_label(text) in _UNMAPPED_KEYS:
                kind, detail = "no semrob class", repr(text)
            else:
                kind, detail = "unknown label", repr(text)
            quirks.append(Quirk(file, where[0], kind, f"{column}: {detail} on {len(where)} "
                                "frame(s); canonical label None", excluded=False))
        raw[column] = np.array(texts, dtype=object)
        canonical[column] = mapped
    return Labels(instances=np.asarray(instances, dtype=np.int64), raw=raw, canonical=canonical,
                  quirks=quirks)


def read_labels(path: Path | str) -> Labels:
    """Read ``labels.csv``: per frame the raw and the canonical label of each body region."""
    path = Path(path)
    header, body = _read_table(path)
    i_instance = _column(header, INSTANCE, path)
    indices = {c: _column(header, c, path) for c in LABEL_COLUMNS}
    instances = [_instance(cells[i_instance], path, row) for row, cells in body]
    rows = [row for row, _ in body]
    _check_unique(instances, rows, path)
    return labels_from_raw(instances, {c: [cells[i] for _, cells in body]
                                       for c, i in indices.items()}, file=path.name, rows=rows)


def load_tum_kitchen(folder: Path | str, *, parts: Sequence[str] | None = None) -> TumKitchen:
    """Read one episode folder and join poses and labels on ``instance`` (frames in both only).

    Frames in only one of the two files are left out and reported as quirks, as are labels with
    no semrob class (which stay in, with canonical None).
    """
    root = Path(folder)
    if not root.is_dir():
        raise DatasetError("no such data folder", where=str(root))
    poses = read_poses(root / POSES_FILE, parts)
    labels = read_labels(root / LABELS_FILE)
    quirks = list(labels.quirks)
    label_row = {int(i): k for k, i in enumerate(labels.instances)}
    pose_set = set(poses.instances.tolist())
    keep = np.array([int(i) in label_row for i in poses.instances], dtype=bool)
    unlabelled = poses.instances[~keep]
    if len(unlabelled):
        quirks.append(Quirk(POSES_FILE, None, "frames without labels",
                            f"{len(unlabelled)} frame(s): {_sample(unlabelled)}"))
    orphans = np.array([i for i in labels.instances if int(i) not in pose_set], dtype=np.int64)
    if len(orphans):
        quirks.append(Quirk(LABELS_FILE, None, "labels without poses",
                            f"{len(orphans)} frame(s): {_sample(orphans)}"))
    joined = poses.subset(keep)
    order = np.array([label_row[int(i)] for i in joined.instances], dtype=np.int64)
    if not len(order):
        raise DatasetError("poses and labels share no instance", where=str(root))
    return TumKitchen(root=root, poses=joined, labels=labels.subset(order), quirks=quirks)


def _sample(instances: np.ndarray, limit: int = 5) -> str:
    shown = ", ".join(str(int(i)) for i in instances[:limit])
    return shown + (", ..." if len(instances) > limit else "")


# --- writing ---------------------------------------------------------------------------------

def _float_text(value: float) -> str:
    return "" if math.isnan(value) else repr(float(value))


def write_poses(poses: Poses, path: Path | str) -> None:
    """Write ``poses.csv``: time in seconds, positions in millimetres, empty cells for NaN."""
    n = len(poses.instances)
    if poses.positions.shape != (n, len(poses.parts), 3) or poses.time.shape != (n,):
        raise DatasetError(f"positions {poses.positions.shape} and time {poses.time.shape} do "
                           f"not fit {n} frames of {len(poses.parts)} parts", where=str(path))
    header = [INSTANCE, TIME] + [p + axis for p in poses.parts for axis in AXES]
    millimetres = poses.positions * MM_PER_M
    with open(path, "w", encoding="utf-8", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        for k in range(n):
            writer.writerow([str(int(poses.instances[k])), repr(float(poses.time[k]))]
                            + [_float_text(v) for v in millimetres[k].ravel()])


def write_labels(labels: Labels, path: Path | str) -> None:
    """Write ``labels.csv`` with the raw label of each body region per frame."""
    with open(path, "w", encoding="utf-8", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow((INSTANCE,) + LABEL_COLUMNS)
        for k, instance in enumerate(labels.instances):
            writer.writerow([str(int(instance))] + [labels.raw[c][k] for c in LABEL_COLUMNS])
