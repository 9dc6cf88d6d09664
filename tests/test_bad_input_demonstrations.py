"""Bad demonstration folders: one line naming the file and the problem, a non-zero exit, and
nothing changed.

Each case copies one generated demonstration, breaks one thing in it and runs the real
``semrob`` console script on the copy; "nothing changed" is checked byte for byte on the model
and rules files and on the knowledge base's N-Quads.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from semrob.datasets import standin

from conftest import fingerprint, learned_kb, one_error_line, semrob_cli


@pytest.fixture(scope="module")
def learned(tmp_path_factory) -> dict[str, Path]:
    """A knowledge base with a model stored, its model and rules files, one demonstration."""
    root = tmp_path_factory.mktemp("demos")
    demo = standin.generate("sandwich", root / "sandwich", seed=3)
    return {**learned_kb(root, demo), "demo": demo}


def _state(learned: dict[str, Path]) -> tuple:
    return fingerprint(learned["model"], learned["rules"]), semrob_cli("export", "-", "--format", "nquads", kb=learned["kb"]).stdout


def _broken(learned: dict[str, Path], tmp_path: Path, edit: Callable[[Path], None]) -> Path:
    """A copy of the module's demonstration (in a folder of its own), ``edit`` applied."""
    demo = tmp_path / "set" / "demo"
    shutil.copytree(learned["demo"], demo)
    edit(demo)
    return demo


def _manifest(change: Callable[[dict], None]) -> Callable[[Path], None]:
    def edit(demo: Path) -> None:
        path = demo / "demonstration.json"
        doc = json.loads(path.read_text())
        change(doc)
        path.write_text(json.dumps(doc))
    return edit


def _learning_refuses(learned: dict[str, Path], demo: Path, *words: str) -> None:
    """``activity learn`` storing into the knowledge base fails, changing nothing."""
    before = _state(learned)
    one_error_line(semrob_cli("activity", "learn", str(demo), "--out", str(learned["model"]),
                         "--rules", str(learned["rules"]), "--store", "kitchen",
                         kb=learned["kb"]), *words)
    assert _state(learned) == before


def _validate_refuses(demo: Path, *words: str) -> None:
    one_error_line(semrob_cli("datasets", "validate", str(demo.parent)), *words)


# --- the manifest ----------------------------------------------------------------------------
@pytest.mark.parametrize("text", ["[]", '"sandwich"', "3", "null"])
def test_a_manifest_that_is_json_but_not_an_object_is_refused(learned, tmp_path, text):
    demo = _broken(learned, tmp_path, lambda d: (d / "demonstration.json").write_text(text))
    _learning_refuses(learned, demo, "demonstration.json", "must be a JSON object")
    _validate_refuses(demo, "demonstration.json", "must be a JSON object")


@pytest.mark.parametrize("text, words", [
    ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ('{"seed": ' + "1" * 5000 + "}", "4300 digits"),
], ids=["deep", "long-integer"])
def test_json_that_python_cannot_hold_is_refused(learned, tmp_path, text, words):
    demo = _broken(learned, tmp_path, lambda d: (d / "demonstration.json").write_text(text))
    _validate_refuses(demo, "demonstration.json", words)


@pytest.mark.parametrize("change, words", [
    (lambda m: m.update(sensors=[1]), ("key sensors[0]", "a sensor must be an object, not 1")),
    (lambda m: m["sensors"][0].update(file=5), ("key sensors[0]", "file must be", "not 5")),
    (lambda m: m["sensors"][0].update(name=None), ("key sensors[0]", "name must be")),
    (lambda m: m["sensors"][0].update(kind=["positions"]), ("key sensors[0]", "kind")),
    (lambda m: m["sensors"][0].update(clock_offset_s="0"),
     ("key sensors[0]", "clock_offset_s must be a number")),
    (lambda m: m["objects"].update(bread_1=5), ("key objects", "'bread_1'", "not 5")),
    (lambda m: m["objects"].update(bread_1=None), ("key objects", "'bread_1'", "not null")),
    (lambda m: m.update(hands=["left_hand", 7]), ("key hands", "hand 1", "not 7")),
    (lambda m: m.update(hands=["left_hand", "left_hand"]), ("key hands", "listed twice")),
    (lambda m: m["objects"].update(left_hand="semrob:Plate"),
     ("key objects", "both a hand and an object")),
    (lambda m: m.update(version=True), ("key version", "true is not 1")),
    (lambda m: m.update(name=5), ("key name", "name must be")),
    (lambda m: m.update(scenario=["sandwich"]), ("key scenario", "scenario must be")),
    (lambda m: m.update(seed="1"), ("key seed", "whole number")),
    (lambda m: m.update(variation="s1"), ("key variation", "must be an object")),
    (lambda m: m.update(truth_rate_hz=None), ("key truth_rate_hz", "must be a number")),
    (lambda m: m.update(video={"file": 1, "config": "video.json"}), ("key video", "file")),
], ids=[
    "sensor-not-object", "file-number", "name-null", "kind-list", "offset-string",
    "class-number", "class-null", "hand-number", "hand-twice", "hand-and-object",
    "version-true", "name-number", "scenario-list", "seed-string", "variation-string",
    "truth-rate-null", "video-file-number"])
def test_every_manifest_field_is_type_checked_by_name(learned, tmp_path, change, words):
    demo = _broken(learned, tmp_path, _manifest(change))
    _validate_refuses(demo, "demonstration.json", *words)


def test_wrongly_typed_sensors_and_classes_stop_learning_without_a_change(learned, tmp_path):
    for i, change in enumerate((lambda m: m.update(sensors=[1]),
                                lambda m: m["sensors"][0].update(file=5),
                                lambda m: m["objects"].update(bread_1=None))):
        demo = _broken(learned, tmp_path / str(i), _manifest(change))
        _learning_refuses(learned, demo, "demonstration.json", "must be")


def test_an_object_named_none_is_refused(learned, tmp_path):
    demo = _broken(learned, tmp_path, _manifest(lambda m: m["objects"].update(
        none="semrob:Plate")))
    _learning_refuses(learned, demo, "demonstration.json key objects", "'none'")
    _validate_refuses(demo, "'none'")


@pytest.mark.parametrize("rate", [1e12, 20_000, 0, -100])
def test_a_sensor_rate_out_of_range_is_refused_by_name(learned, tmp_path, rate):
    demo = _broken(learned, tmp_path, _manifest(lambda m: m["sensors"][0].update(
        rate_hz=rate)))
    out = tmp_path / "states.csv"
    one_error_line(semrob_cli("perceive", str(demo), "--out", str(out)),
              "demonstration.json key sensors[0]", "rate_hz must be above 0 and at most")
    assert not out.exists()


# --- the truth sidecar -----------------------------------------------------------------------
def _cut_last_field(name: str, line: int) -> Callable[[Path], None]:
    def edit(demo: Path) -> None:
        path = demo / "truth" / name
        lines = path.read_text().splitlines()
        lines[line - 1] = lines[line - 1].rsplit(",", 1)[0]
        path.write_text("\n".join(lines) + "\n")
    return edit


def test_a_short_row_of_activities_is_refused_naming_its_line(learned, tmp_path):
    demo = _broken(learned, tmp_path, _cut_last_field("activities.csv", 3))
    _learning_refuses(learned, demo, "activities.csv:3", "3 values for 4 columns")
    one_error_line(semrob_cli("activity", "recognise", str(demo), "--model", str(learned["model"])),
              "activities.csv:3", "3 values for 4 columns")
    _validate_refuses(demo, "activities.csv:3", "3 values for 4 columns")


def test_rows_of_the_wrong_length_or_naming_no_activity_are_refused(learned, tmp_path):
    demo = _broken(learned, tmp_path / "states", _cut_last_field("states.csv", 5))
    _validate_refuses(demo, "states.csv:5", "4 values for 5 columns")

    def long_row_after_a_blank_line(demo: Path) -> None:
        path = demo / "truth" / "activities.csv"
        lines = path.read_text().splitlines()
        lines[2] += ",extra"
        path.write_text("\n".join(lines[:1] + [""] + lines[1:]) + "\n")
    demo = _broken(learned, tmp_path / "long", long_row_after_a_blank_line)
    _validate_refuses(demo, "activities.csv:4", "5 values for 4 columns")

    def no_activity(demo: Path) -> None:
        path = demo / "truth" / "activities.csv"
        lines = path.read_text().splitlines()
        lines[1] = lines[1].rsplit(",", 1)[0] + ","
        path.write_text("\n".join(lines) + "\n")
    demo = _broken(learned, tmp_path / "none", no_activity)
    _validate_refuses(demo, "activities.csv:2", "names no activity")


# --- the sensor CSVs -------------------------------------------------------------------------
def _set_cell(file: str, line: int, column: str, text: str) -> Callable[[Path], None]:
    def edit(demo: Path) -> None:
        path = demo / file
        lines = path.read_text().splitlines()
        cells = lines[line - 1].split(",")
        cells[lines[0].split(",").index(column)] = text
        lines[line - 1] = ",".join(cells)
        path.write_text("\n".join(lines) + "\n")
    return edit


@pytest.mark.parametrize("edit, words", [
    (_set_cell("mocap.csv", 6, "left_hand_x", "1e308"), ("mocap.csv:6 column left_hand_x",
                                                         "'1e308' is beyond")),
    (_set_cell("mocap.csv", 6, "bread_1_z", "-2e6"), ("mocap.csv:6 column bread_1_z",
                                                      "beyond")),
    (_set_cell("mocap.csv", 7, "left_hand_y", "1_000"), ("mocap.csv:7 column left_hand_y",
                                                         "'1_000' is not a number")),
    (_set_cell("mocap.csv", 8, "right_hand_x", "nan"), ("mocap.csv:8", "'nan' is not a number")),
    (_set_cell("mocap.csv", 8, "right_hand_x", "inf"), ("mocap.csv:8", "'inf' is not a number")),
    (_set_cell("mocap.csv", 9, "time", "1e11"), ("mocap.csv:9 column time", "seconds")),
    (_manifest(lambda m: m["sensors"][0].update(clock_offset_s=1e300)),
     ("key sensors[0]", "clock_offset_s", "seconds")),
], ids=["1e308", "beyond-a-million", "underscore", "nan", "inf", "time", "offset"])
def test_numbers_no_position_or_clock_can_be_are_refused_withone_error_line(
        learned, tmp_path, edit, words):
    demo = _broken(learned, tmp_path, edit)
    out = tmp_path / "states.csv"
    one_error_line(semrob_cli("perceive", str(demo), "--out", str(out)), *words)
    assert not out.exists()


def test_truth_times_are_plain_decimals_too(learned, tmp_path):
    demo = _broken(learned, tmp_path, _set_cell("truth/activities.csv", 3, "start", "0_6"))
    _learning_refuses(learned, demo, "activities.csv:3", "start '0_6' is not a number")
    demo = _broken(learned, tmp_path / "states", _set_cell("truth/states.csv", 4, "time",
                                                           "1e400"))
    _validate_refuses(demo, "states.csv:4", "beyond")


def _set_column(column: str, rows: Callable[[int, int], bool], text: str = ""
                ) -> Callable[[Path], None]:
    """Set the cells of ``column`` in the data rows ``rows(row, count)`` picks to ``text``."""
    def edit(demo: Path) -> None:
        path = demo / "mocap.csv"
        lines = path.read_text().splitlines()
        index = lines[0].split(",").index(column)
        for r in range(1, len(lines)):
            if rows(r - 1, len(lines) - 1):
                cells = lines[r].split(",")
                cells[index] = text
                lines[r] = ",".join(cells)
        path.write_text("\n".join(lines) + "\n")
    return edit


def test_an_axis_column_with_no_values_is_refused_by_name(learned, tmp_path):
    demo = _broken(learned, tmp_path / "empty", _set_column("left_hand_x", lambda r, n: True))
    words = ("mocap.csv", "column left_hand_x has no values")
    for command in (["perceive", str(demo), "--out", str(tmp_path / "states.csv")],
                    ["activity", "recognise", str(demo), "--model", str(learned["model"])]):
        one_error_line(semrob_cli(*command), *words)
    _learning_refuses(learned, demo, *words)
    _validate_refuses(demo, *words)
    demo = _broken(learned, tmp_path / "inf", _set_column("bread_1_y", lambda r, n: True, "inf"))
    _validate_refuses(demo, "mocap.csv:2 column bread_1_y", "'inf' is not a number")
    assert not (tmp_path / "states.csv").exists()


def test_axes_known_only_on_different_rows_give_no_sample_and_are_refused(learned, tmp_path):
    def split(demo: Path) -> None:
        _set_column("right_hand_x", lambda r, n: r >= n // 2)(demo)
        for axis in ("y", "z"):
            _set_column(f"right_hand_{axis}", lambda r, n: r < n // 2)(demo)
    demo = _broken(learned, tmp_path, split)
    one_error_line(semrob_cli("perceive", str(demo), "--out", str(tmp_path / "states.csv")),
              "mocap.csv", "channel right_hand has no sample with all its values")


def test_a_timeline_of_more_frames_than_a_recording_has_is_refused(learned, tmp_path):
    def late_last_row(demo: Path) -> None:
        path = demo / "mocap.csv"
        lines = path.read_text().splitlines()
        lines[-1] = "1e9" + lines[-1][lines[-1].index(","):]  # a time in another unit
        path.write_text("\n".join(lines) + "\n")
    demo = _broken(learned, tmp_path, late_last_row)
    for command in (["perceive", str(demo), "--out", str(tmp_path / "states.csv")],
                    ["activity", "recognise", str(demo), "--model", str(learned["model"])]):
        one_error_line(semrob_cli(*command), str(demo), "span 1e+09 s", "more than 10,000,000")


def test_validate_refuses_an_annotated_activity_the_ontology_does_not_know(learned, tmp_path):
    def misname(demo: Path) -> None:
        path = demo / "truth" / "activities.csv"
        path.write_text(path.read_text().replace(",Reach\n", ",Reacch\n", 1))
    demo = _broken(learned, tmp_path, misname)
    line = one_error_line(semrob_cli("datasets", "validate", str(demo), kb=learned["kb"]),
                          "annotates 'Reacch'", "no class semrob:Reacch")
    assert line.startswith(f"semrob: error: {demo / 'truth'}")
    _learning_refuses(learned, demo, "annotates 'Reacch'")
