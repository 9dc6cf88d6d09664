"""onto_agent-style motion logs: reading by column name, every error, round trips."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from semrob.datasets.motion_log import (HEADER, MotionSegment, format_motion_log, read_motion_log,
                                        write_motion_log)
from semrob.errors import DatasetError

LOG = """\
effector_name, start_time, end_time, moving, tool_use, obj_acted_on, obj_in_hand, activity
RightHand, 0.0, 1.25, False, False, None, None, IdleMotion
LeftHand, 0.0, 0.8, True, False, bread, None, Reaching
RightHand, 1.25, 2.5, True, False, knife, None, reach
LeftHand, 0.8, 3.0, False, False, None, bread, TakingSomeThing
RightHand, 2.5, 4.0, true, 1, bread, knife, GranularActivity
RightHand, 4.0, 4.5, 1, 0, None, knife, put_something_somewhere
"""


def _write(tmp_path: Path, text: str, name: str = "log.txt") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_a_log_reads_into_segments_with_canonical_and_raw_activities(tmp_path):
    segments = read_motion_log(_write(tmp_path, LOG))
    assert len(segments) == 6
    first = segments[0]
    assert (first.effector_name, first.start_time, first.end_time) == ("RightHand", 0.0, 1.25)
    assert (first.moving, first.tool_use, first.obj_acted_on, first.obj_in_hand) == (
        False, False, None, None)
    assert (first.activity, first.raw_activity) == ("Idle", "IdleMotion")
    assert [s.activity for s in segments] == ["Idle", "Reach", "Reach", "Take",
                                              "GranularActivity", "PutSomethingSomewhere"]
    tool = segments[4]
    assert tool.moving is True and tool.tool_use is True
    assert (tool.obj_acted_on, tool.obj_in_hand) == ("bread", "knife")
    assert segments[5].moving is True and segments[5].tool_use is False
    assert segments[3].duration == pytest.approx(2.2)


def test_a_byte_order_mark_before_the_header_is_ignored(tmp_path):
    path = tmp_path / "bom.txt"
    path.write_bytes(b"\xef\xbb\xbf" + LOG.encode("utf-8"))
    assert read_motion_log(path) == read_motion_log(_write(tmp_path, LOG))


def test_columns_in_another_order_read_the_same(tmp_path):
    lines = [line.split(", ") for line in LOG.splitlines()]
    order = [7, 3, 0, 6, 2, 5, 1, 4]
    shuffled = "\n".join(", ".join(cells[i] for i in order) for cells in lines) + "\n"
    assert read_motion_log(_write(tmp_path, shuffled, "shuffled.txt")) == read_motion_log(
        _write(tmp_path, LOG))
    # Extra columns are ignored and "," without a space is accepted on reading.
    header, *rows = LOG.splitlines()
    extra = "\n".join([header + ", note"] + [row + ",ok" for row in rows]) + "\n"
    assert read_motion_log(_write(tmp_path, extra, "extra.txt")) == read_motion_log(
        _write(tmp_path, LOG))


BAD_ROW = "RightHand, 0.0, 1.0, True, False, None, None, Reaching"


@pytest.mark.parametrize("rows, where, words", [
    ([BAD_ROW.replace(", Reaching", "")], ":2", "7 fields, but the header has 8"),
    ([BAD_ROW + ", extra"], ":2", "9 fields"),
    ([BAD_ROW.replace("0.0, 1.0", "2.0, 1.0")], ":2", "ends at 1.0 s, before it starts at 2.0 s"),
    ([BAD_ROW, "LeftHand, 0.0, 5.0, True, False, None, None, Reaching",
      BAD_ROW.replace("0.0, 1.0", "0.5, 2.0")], ":4",
     "time goes backwards for RightHand: starts at 0.5 s, before the segment of row 2 ends"),
    ([BAD_ROW.replace("True", "yes")], ":2:moving", "'yes' is not a boolean"),
    ([BAD_ROW.replace("False", "maybe")], ":2:tool_use", "'maybe' is not a boolean"),
    ([BAD_ROW.replace("0.0", "soon")], ":2:start_time", "'soon' is not a time"),
    ([BAD_ROW.replace("1.0", "nan")], ":2:end_time", "'nan' is not a time"),
    ([BAD_ROW.replace("Reaching", "Juggling")], ":2:activity", "unknown activity label 'Juggling'"),
    ([BAD_ROW.replace("Reaching", "ClosingADoor")], ":2:activity", "has no semrob class"),
    ([BAD_ROW.replace("RightHand", "")], ":2:effector_name", "empty effector name"),
    ([BAD_ROW.replace("None, None", ", None")], ":2:obj_acted_on", "empty object cell"),
    ([BAD_ROW.replace("Reaching", "")], ":2:activity", "empty activity label"),
])
def test_bad_rows_give_one_error_naming_the_file_and_row(tmp_path, rows, where, words):
    path = _write(tmp_path, "\n".join([HEADER] + rows) + "\n")
    with pytest.raises(DatasetError) as err:
        read_motion_log(path)
    assert err.value.where == f"{path}{where}"
    assert words in err.value.message


def test_a_missing_or_repeated_column_names_the_file_and_column(tmp_path):
    path = _write(tmp_path, HEADER.replace(", tool_use", "") + "\n")
    with pytest.raises(DatasetError) as err:
        read_motion_log(path)
    assert err.value.where == f"{path} column tool_use"
    assert "the header (row 1) has no column 'tool_use'" in err.value.message
    path = _write(tmp_path, HEADER + ", moving\n")
    with pytest.raises(DatasetError, match="appears twice"):
        read_motion_log(path)
    with pytest.raises(DatasetError, match="empty file") as err:
        read_motion_log(_write(tmp_path, "\n\n"))
    with pytest.raises(DatasetError, match="missing file"):
        read_motion_log(tmp_path / "absent.txt")
    latin1 = tmp_path / "latin1.txt"
    latin1.write_bytes(HEADER.encode() + b"\nleft, 0, 1, True, False, caf\xe9, None, Reach\n")
    with pytest.raises(DatasetError, match="not UTF-8"):
        read_motion_log(latin1)


def test_write_then_read_gives_the_same_segments_in_the_exact_format(tmp_path):
    segments = read_motion_log(_write(tmp_path, LOG))
    path = tmp_path / "out.txt"
    write_motion_log(segments, path)
    text = path.read_text(encoding="utf-8")
    assert text.splitlines()[0] == HEADER
    assert text.splitlines()[5] == "RightHand, 2.5, 4.0, True, True, bread, knife, GranularActivity"
    assert read_motion_log(path) == segments


def test_segments_built_by_hand_are_canonicalised_and_checked():
    segment = MotionSegment("left", 0, 1, True, False, "cup", None, "Reaching")
    assert (segment.activity, segment.raw_activity) == ("Reach", "Reaching")
    assert segment.start_time == 0.0 and isinstance(segment.start_time, float)
    with pytest.raises(DatasetError, match="unknown activity label"):
        MotionSegment("left", 0, 1, True, False, None, None, "Juggling")
    with pytest.raises(DatasetError, match="does not name Take"):
        MotionSegment("left", 0, 1, True, False, None, None, "Take", raw_activity="Reaching")


@pytest.mark.parametrize("change, words", [
    (dict(obj_in_hand="a, b"), "cannot be written"),
    (dict(obj_acted_on="None"), "would read back as no object"),
    (dict(effector_name=" left"), "cannot be written"),
    (dict(end_time=float("inf")), "not a finite time"),
    (dict(start_time=2.0), "before it starts"),
])
def test_the_writer_refuses_what_would_not_read_back(tmp_path, change, words):
    fields = dict(effector_name="left", start_time=0.0, end_time=1.0, moving=True, tool_use=False,
                  obj_acted_on=None, obj_in_hand=None, activity="Reach")
    fields.update(change)
    with pytest.raises(DatasetError, match=words):
        format_motion_log([MotionSegment(**fields)])


# --- property: read(write(x)) == x -----------------------------------------------------------

NAMES = st.text(alphabet=st.sampled_from(list("abcXYZ_-.09é")), min_size=1, max_size=8).filter(
    lambda s: s.lower() != "none")
ACTIVITIES = st.sampled_from(["Reach", "Reaching", "take", "TakingSomeThing", "Idle", "none",
                              "put something somewhere", "GranularActivity", "Pour", "Flip"])


@st.composite
def logs(draw) -> list[MotionSegment]:
    effectors = draw(st.lists(NAMES, min_size=1, max_size=3, unique=True))
    clock = {e: draw(st.floats(-1e3, 1e3, allow_nan=False)) for e in effectors}
    segments = []
    for _ in range(draw(st.integers(0, 8))):
        effector = draw(st.sampled_from(effectors))
        start = clock[effector] + draw(st.floats(0, 10, allow_nan=False))
        end = start + draw(st.floats(0, 10, allow_nan=False))
        clock[effector] = end
        segments.append(MotionSegment(
            effector, start, end, draw(st.booleans()), draw(st.booleans()),
            draw(st.none() | NAMES), draw(st.none() | NAMES), draw(ACTIVITIES)))
    return segments


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(logs())
def test_property_write_then_read_round_trips_exactly(tmp_path, segments):
    path = tmp_path / "prop.txt"
    write_motion_log(segments, path)
    assert read_motion_log(path) == segments
