"""onto_agent-style motion logs: one row per segment of one effector's activity, read and written.

The format is the one the public reimplementation of Ramirez-Amaro et al.'s recogniser writes.
The first line is the header

    effector_name, start_time, end_time, moving, tool_use, obj_acted_on, obj_in_hand, activity

and every row gives one segment with the same ``", "`` separator: the effector (``LeftHand``,
``RightHand``, ``left``...), start and end in seconds, ``moving`` and ``tool_use`` as Python
booleans (``True``/``False``; ``true``/``false``/``1``/``0`` are accepted on reading), the object
acted on and the object in hand (``None`` for no object), and the activity label.

Columns are found by header name, so a log with its columns in another order reads the same;
extra columns are ignored. Activity labels go through
:func:`semrob.datasets.labels.canonical_activity` (the raw text is kept beside the class name), so
an unknown label is an error here: these logs are written by recognisers that speak semrob's
classes. Segments of one effector must not overlap: a segment that starts before the previous
segment of the same effector ended means time went backwards. Every malformed row raises one
:class:`~semrob.errors.DatasetError` with ``where`` = ``file:row`` (1-based lines of the file)
or ``file:row:column``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from semrob.datasets.labels import canonical_activity
from semrob.datasets.files import read_text
from semrob.errors import DatasetError

COLUMNS = ("effector_name", "start_time", "end_time", "moving", "tool_use", "obj_acted_on",
           "obj_in_hand", "activity")
SEPARATOR = ", "
HEADER = SEPARATOR.join(COLUMNS)
NO_OBJECT = "None"
_BOOLEANS = {"true": True, "false": False, "1": True, "0": False}
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


@dataclass(frozen=True)
class MotionSegment:
    """One segment of one effector: when, whether moving or using a tool, which objects, what."""

    effector_name: str
    start_time: float  # seconds
    end_time: float  # seconds
    moving: bool
    tool_use: bool
    obj_acted_on: str | None
    obj_in_hand: str | None
    activity: str  # semrob activity class local name (any known spelling is canonicalised)
    raw_activity: str | None = None  # the label as written; defaults to ``activity`` as given

    def __post_init__(self) -> None:
        # Frozen: set the derived fields through object.__setattr__ once, at construction.
        if self.raw_activity is None:
            object.__setattr__(self, "raw_activity", self.activity)
        canonical = canonical_activity(self.activity)
        if canonical_activity(self.raw_activity) != canonical:
            raise DatasetError(f"raw activity {self.raw_activity!r} does not name {canonical}",
                               where=f"segment of {self.effector_name}")
        object.__setattr__(self, "activity", canonical)
        object.__setattr__(self, "start_time", float(self.start_time))
        object.__setattr__(self, "end_time", float(self.end_time))

    @property
    def duration(self) -> float:
        """End minus start, in seconds."""
        return self.end_time - self.start_time


# --- reading ---------------------------------------------------------------------------------

def _time(text: str, where: str) -> float:
    if not _NUMBER.fullmatch(text):
        raise DatasetError(f"{text!r} is not a time in seconds", where=where)
    return float(text)


def _boolean(text: str, where: str) -> bool:
    try:
        return _BOOLEANS[text.lower()]
    except KeyError:
        raise DatasetError(f"{text!r} is not a boolean (True/False, true/false, 1/0)",
                           where=where) from None


def _object(text: str, where: str) -> str | None:
    if not text:
        raise DatasetError(f"empty object cell (write {NO_OBJECT} for no object)", where=where)
    return None if text.lower() == NO_OBJECT.lower() else text


def read_motion_log(path: Path | str) -> list[MotionSegment]:
    """Read a motion log, checking every row, into segments in file order."""
    path = Path(path)
    text = read_text(path)
    lines = [(row, line) for row, line in enumerate(text.splitlines(), 1) if line.strip()]
    if not lines:
        raise DatasetError("empty file: no header", where=f"{path}:1")
    header_row, header_line = lines[0]
    header = [c.strip().lower() for c in header_line.split(",")]
    for k, name in enumerate(header):
        if name in header[:k]:
            raise DatasetError(f"column {name!r} appears twice in the header (row "
                               f"{header_row})", where=f"{path} column {name}")
    for name in COLUMNS:
        if name not in header:
            raise DatasetError(f"the header (row {header_row}) has no column {name!r}",
                               where=f"{path} column {name}")
    index = {name: header.index(name) for name in COLUMNS}
    segments: list[MotionSegment] = []
    rows: list[int] = []
    for row, line in lines[1:]:
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != len(header):
            raise DatasetError(f"{len(cells)} fields, but the header has {len(header)}",
                               where=f"{path}:{row}")
        cell = {name: cells[i] for name, i in index.items()}

        def at(column: str) -> str:
            return f"{path}:{row}:{column}"

        effector = cell["effector_name"]
        if not effector:
            raise DatasetError("empty effector name", where=at("effector_name"))
        if not cell["activity"]:
            raise DatasetError("empty activity label", where=at("activity"))
        segments.append(MotionSegment(
            effector_name=effector,
            start_time=_time(cell["start_time"], at("start_time")),
            end_time=_time(cell["end_time"], at("end_time")),
            moving=_boolean(cell["moving"], at("moving")),
            tool_use=_boolean(cell["tool_use"], at("tool_use")),
            obj_acted_on=_object(cell["obj_acted_on"], at("obj_acted_on")),
            obj_in_hand=_object(cell["obj_in_hand"], at("obj_in_hand")),
            activity=canonical_activity(cell["activity"], where=at("activity")),
            raw_activity=cell["activity"]))
        rows.append(row)
    _check_times(segments, lambda k: f"{path}:{rows[k]}", lambda k: f"row {rows[k]}")
    return segments


def _check_times(segments: Sequence[MotionSegment], where_of: Callable[[int], str],
                 name_of: Callable[[int], str]) -> None:
    last: dict[str, int] = {}
    for k, segment in enumerate(segments):
        if segment.end_time < segment.start_time:
            raise DatasetError(f"ends at {segment.end_time!r} s, before it starts at "
                               f"{segment.start_time!r} s", where=where_of(k))
        previous = last.get(segment.effector_name)
        if previous is not None and segment.start_time < segments[previous].end_time:
            raise DatasetError(f"time goes backwards for {segment.effector_name}: starts at "
                               f"{segment.start_time!r} s, before the segment of "
                               f"{name_of(previous)} ends at {segments[previous].end_time!r} s",
                               where=where_of(k))
        last[segment.effector_name] = k


# --- writing ---------------------------------------------------------------------------------

def _name_text(value: str | None, what: str, where: str, *, optional: bool) -> str:
    if value is None:
        if optional:
            return NO_OBJECT
        raise DatasetError(f"{what} is None", where=where)
    # Anything that would not read back as itself is refused rather than mangled.
    if (not value or value != value.strip() or "," in value or "\n" in value or "\r" in value
            or any(ch in value for ch in "\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029")):
        raise DatasetError(f"{what} {value!r} cannot be written: it must be non-empty, without "
                           "commas, line breaks or surrounding spaces", where=where)
    if optional and value.lower() == NO_OBJECT.lower():
        raise DatasetError(f"{what} {value!r} would read back as no object", where=where)
    return value


def _time_text(value: float, what: str, where: str) -> str:
    if not math.isfinite(value):
        raise DatasetError(f"{what} {value!r} is not a finite time", where=where)
    return repr(float(value))  # shortest text that reads back to the same float


def format_motion_log(segments: Iterable[MotionSegment]) -> str:
    """The text of a motion log (header and one line per segment, each checked)."""
    segments = list(segments)
    lines = [HEADER]
    for k, s in enumerate(segments):
        where = f"segment {k}"
        lines.append(SEPARATOR.join((
            _name_text(s.effector_name, "effector name", where, optional=False),
            _time_text(s.start_time, "start time", where),
            _time_text(s.end_time, "end time", where),
            str(bool(s.moving)),
            str(bool(s.tool_use)),
            _name_text(s.obj_acted_on, "object acted on", where, optional=True),
            _name_text(s.obj_in_hand, "object in hand", where, optional=True),
            _name_text(s.raw_activity, "activity label", where, optional=False),
        )))
    _check_times(segments, lambda k: f"segment {k}", lambda k: f"segment {k}")
    return "\n".join(lines) + "\n"


def write_motion_log(segments: Iterable[MotionSegment], path: Path | str) -> None:
    """Write segments as a motion log (UTF-8, ``\\n`` line ends)."""
    text = format_motion_log(segments)
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
