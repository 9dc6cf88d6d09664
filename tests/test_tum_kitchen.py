"""TUM Kitchen poses.csv and labels.csv: units, joining, quirks, every error, round trips."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from semrob.datasets import tum_kitchen as tk
from semrob.errors import DatasetError

PARTS = tk.BODY_PARTS


def _poses_text(rows: list[tuple[int, float]], parts=PARTS, header=None, cell=None) -> str:
    header = header or ["instance", "time"] + [p + a for p in parts for a in "XYZ"]
    lines = [",".join(header)]
    for instance, time in rows:
        values = [cell(instance, j) if cell else f"{1000.0 * instance + j:.1f}"
                  for j in range(len(header) - 2)]
        lines.append(",".join([str(instance), repr(time)] + values))
    return "\n".join(lines) + "\n"


LABELS = """\
instance,lefthand,righthand,trunk
0,IdleMotion,Reaching,StandingStill
1,IdleMotion,TakingSomeThing,StandingStill
2,Reaching,TakingSomething,CarryingWhileLocomoting
3,ClosingADoor,ReleasingGraspOfSomething,StandingStill
"""


def _episode(tmp_path: Path, poses: str, labels: str = LABELS) -> Path:
    folder = tmp_path / "episode"
    folder.mkdir(exist_ok=True)
    (folder / "poses.csv").write_text(poses, encoding="utf-8")
    (folder / "labels.csv").write_text(labels, encoding="utf-8")
    return folder


def test_poses_in_seconds_and_millimetres_become_seconds_and_metres(tmp_path):
    path = tmp_path / "poses.csv"
    path.write_text(_poses_text([(0, 0.0), (1, 0.04), (2, 0.08)]), encoding="utf-8")
    poses = tk.read_poses(path)
    assert poses.parts == list(PARTS) and len(poses.parts) == 28
    assert poses.positions.shape == (3, 28, 3) and poses.positions.dtype == np.float64
    assert poses.instances.tolist() == [0, 1, 2]
    assert poses.time.tolist() == [0.0, 0.04, 0.08] and poses.time_unit_in_file == "s"
    # Part j of PARTS holds columns 3j..3j+2; frame 1 writes 1000 + column index in mm.
    hal = PARTS.index("HAL")
    assert poses.part("HAL")[1].tolist() == pytest.approx(
        [(1000 + 3 * hal + a) / 1000 for a in range(3)])
    with pytest.raises(DatasetError, match="no body part 'XYZ'"):
        poses.part("XYZ")


def test_time_in_microseconds_is_detected_and_converted(tmp_path):
    path = tmp_path / "poses.csv"
    path.write_text(_poses_text([(0, 1_250_000_000.0), (1, 1_250_040_000.0),
                                 (2, 1_250_080_000.0)], parts=("HAL",)), encoding="utf-8")
    poses = tk.read_poses(path)
    assert poses.time_unit_in_file == "us"
    assert poses.time == pytest.approx([1250.0, 1250.04, 1250.08])


def test_parts_are_selected_by_name_whatever_the_column_order(tmp_path):
    header = ["HARZ", "time", "HALY", "HARX", "instance", "HALX", "HARY", "HALZ", "extra"]
    rows = ["3,0.0,2,4,7,1,5,6,junk", "30,0.04,20,40,8,10,50,60,junk"]
    path = tmp_path / "poses.csv"
    path.write_text(",".join(header) + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    poses = tk.read_poses(path, parts=["HAR", "HAL"])
    assert poses.parts == ["HAR", "HAL"]
    assert poses.instances.tolist() == [7, 8]
    assert poses.positions[0].tolist() == [[0.004, 0.005, 0.003], [0.001, 0.002, 0.006]]
    # Without parts= an unknown column is not silently dropped.
    with pytest.raises(DatasetError) as err:
        tk.read_poses(path)
    assert err.value.where == f"{path} column extra"


def test_empty_cells_are_nan_not_zero(tmp_path):
    path = tmp_path / "poses.csv"
    path.write_text("instance,time,HALX,HALY,HALZ\n0,0.0,1,,3\n1,0.04,NaN,5,6\n",
                    encoding="utf-8")
    poses = tk.read_poses(path)
    assert math.isnan(poses.positions[0, 0, 1]) and math.isnan(poses.positions[1, 0, 0])
    assert poses.positions[0, 0, 2] == 0.003


@pytest.mark.parametrize("text, where, words", [
    ("instance,time,HALX,HALY\n0,0,1,2\n", "column HALZ", "missing column 'HALZ'"),
    ("instance,HALX,HALY,HALZ\n0,1,2,3\n", "column time", "missing column 'time'"),
    ("time,HALX,HALY,HALZ\n0,1,2,3\n", "column instance", "missing column 'instance'"),
    ("instance,time,HALX,HALY,HALZ\n0,0,1,2,3\n1,0.04,1,abc,3\n", ":3:HALY",
     "'abc' is not a number"),
    ("instance,time,HALX,HALY,HALZ\n0,0,1,2,3\n1,0.04,1,1_0,3\n", ":3:HALY", "not a number"),
    ("instance,time,HALX,HALY,HALZ\n0,0,1,2,inf\n", ":2:HALZ", "not a finite number"),
    ("instance,time,HALX,HALY,HALZ\n0,0.08,1,2,3\n1,0.04,1,2,3\n", ":3:time",
     "time goes backwards"),
    ("instance,time,HALX,HALY,HALZ\n0,0,1,2,3\n1,0.04,1,2\n", ":3", "4 cells, but the header "
     "has 5"),
    ("instance,time,HALX,HALY,HALZ\n0,0,1,2,3\n0,0.04,1,2,3\n", ":3:instance",
     "instance 0 repeats row 2"),
    ("instance,time,HALX,HALY,HALZ\n0.5,0,1,2,3\n", ":2:instance", "not a frame number"),
    ("instance,time,HALX,HALY,HALZ\n0,,1,2,3\n", ":2:time", "no value"),
    ("instance,time,HALX,HALX,HALZ\n", ":1", "appears twice"),
    ("", ":1", "empty file"),
])
def test_bad_poses_give_one_error_naming_the_file_row_and_column(tmp_path, text, where, words):
    path = tmp_path / "poses.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(DatasetError) as err:
        tk.read_poses(path)
    assert err.value.where == (f"{path} {where}" if where.startswith("column") else
                               f"{path}{where}")
    assert words in err.value.message


def test_asking_for_a_part_the_file_lacks_names_the_column(tmp_path):
    path = tmp_path / "poses.csv"
    path.write_text(_poses_text([(0, 0.0)], parts=("HAL",)), encoding="utf-8")
    with pytest.raises(DatasetError) as err:
        tk.read_poses(path, parts=["HAL", "HAR"])
    assert err.value.where == f"{path} column HARX"


def test_labels_map_to_semrob_classes_and_report_what_has_none(tmp_path):
    path = tmp_path / "labels.csv"
    path.write_text(LABELS, encoding="utf-8")
    labels = tk.read_labels(path)
    assert labels.instances.tolist() == [0, 1, 2, 3]
    assert labels.righthand.tolist() == ["Reach", "Take", "Take", "Release"]
    assert labels.lefthand.tolist() == ["Idle", "Idle", "Reach", None]
    assert labels.trunk.tolist() == [None, None, "PutSomethingSomewhere", None]
    assert labels.raw["lefthand"][3] == "ClosingADoor"
    by_kind = {q.kind: q for q in labels.quirks}
    unmapped = by_kind["no semrob class"]
    assert unmapped.row == 5 and "ClosingADoor" in unmapped.detail
    assert "StandingStill" in by_kind["unknown label"].detail
    assert "on 3 frame(s)" in by_kind["unknown label"].detail
    assert all(not q.excluded for q in labels.quirks)


@pytest.mark.parametrize("text, where, words", [
    ("instance,lefthand,righthand\n0,Reaching,Reaching\n", " column trunk", "'trunk'"),
    ("instance,lefthand,righthand,trunk\n0,a,b\n", ":2", "3 cells"),
    ("instance,lefthand,righthand,trunk\n0,Reaching,Reaching,Idle\n0,Idle,Idle,Idle\n",
     ":3:instance", "repeats row 2"),
    ("instance,lefthand,righthand,trunk\nx,Reaching,Reaching,Idle\n", ":2:instance",
     "not a number"),
])
def test_bad_labels_give_one_error_naming_the_file_and_row(tmp_path, text, where, words):
    path = tmp_path / "labels.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(DatasetError) as err:
        tk.read_labels(path)
    assert err.value.where == f"{path}{where}"
    assert words in err.value.message


def test_episode_joins_on_instance_and_reports_frames_in_one_file_only(tmp_path):
    labels = LABELS.replace("0,IdleMotion,Reaching", "9,IdleMotion,Reaching")  # 9 has no pose
    poses = _poses_text([(1, 0.04), (2, 0.08), (3, 0.12), (4, 0.16)], parts=tk.HANDS)
    episode = tk.load_tum_kitchen(_episode(tmp_path, poses, labels))
    assert episode.poses.instances.tolist() == [1, 2, 3]
    assert episode.labels.instances.tolist() == [1, 2, 3]
    assert episode.labels.righthand.tolist() == ["Take", "Take", "Release"]
    assert episode.poses.parts == ["HAL", "HAR"]
    kinds = {q.kind: q for q in episode.quirks}
    assert kinds["frames without labels"].file == "poses.csv"
    assert "1 frame(s): 4" in kinds["frames without labels"].detail
    assert "1 frame(s): 9" in kinds["labels without poses"].detail
    assert "no semrob class" in kinds  # the labels' own quirks are part of the report



def test_episode_with_nothing_in_common_or_a_missing_file_is_an_error(tmp_path):
    folder = _episode(tmp_path, _poses_text([(100, 0.0)], parts=tk.HANDS))
    with pytest.raises(DatasetError, match="share no instance"):
        tk.load_tum_kitchen(folder)
    (folder / "labels.csv").unlink()
    with pytest.raises(DatasetError, match="missing file") as err:
        tk.load_tum_kitchen(folder)
    assert err.value.where.endswith("labels.csv")
    with pytest.raises(DatasetError, match="no such data folder"):
        tk.load_tum_kitchen(tmp_path / "nowhere")


def test_write_then_read_gives_the_same_poses_and_labels(tmp_path):
    rng = np.random.default_rng(7)
    n = 25
    positions = rng.normal(0.0, 0.8, size=(n, len(PARTS), 3))
    positions[3, 5] = np.nan  # a dropout stays a dropout
    poses = tk.Poses(instances=np.arange(10, 10 + n), time=np.cumsum(rng.uniform(0.03, 0.05, n)),
                     parts=list(PARTS), positions=positions)
    tk.write_poses(poses, tmp_path / "poses.csv")
    back = tk.read_poses(tmp_path / "poses.csv")
    assert back.parts == poses.parts
    assert back.instances.tolist() == poses.instances.tolist()
    assert back.time.tolist() == poses.time.tolist()  # seconds are written exactly
    # Metres → millimetres → metres is the only rounding: one multiply and one divide.
    np.testing.assert_allclose(back.positions, positions, rtol=1e-15, atol=1e-15)
    assert np.isnan(back.positions[3, 5]).all() and np.isfinite(back.positions).sum() == n * 84 - 3

    labels = tk.labels_from_raw(poses.instances, {
        "lefthand": ["Reaching"] * n, "righthand": ["TakingSomething"] * n,
        "trunk": ["has, a comma"] * (n - 1) + ['"quoted"']})
    tk.write_labels(labels, tmp_path / "labels.csv")
    again = tk.read_labels(tmp_path / "labels.csv")
    assert again.instances.tolist() == labels.instances.tolist()
    for column in tk.LABEL_COLUMNS:
        assert again.raw[column].tolist() == labels.raw[column].tolist()
        assert again.canonical[column].tolist() == labels.canonical[column].tolist()
    episode = tk.load_tum_kitchen(tmp_path)
    assert episode.poses.positions.shape == (n, 28, 3)
    assert [q.kind for q in episode.quirks] == ["unknown label", "unknown label"]


def test_undecodable_or_broken_csv_is_one_error(tmp_path):
    path = tmp_path / "labels.csv"
    path.write_bytes(b"instance,lefthand,righthand,trunk\n0,Caf\xe9,Idle,Idle\n")
    with pytest.raises(DatasetError, match="not UTF-8") as err:
        tk.read_labels(path)
    assert err.value.where == str(path)
    path.write_text('instance,lefthand,righthand,trunk\n0,Idle,Idle,Idle\n1,"a"b,c,d\n',
                    encoding="utf-8")
    with pytest.raises(DatasetError, match="not readable as CSV") as err:
        tk.read_labels(path)
    assert err.value.where == f"{path}:3"


def test_write_poses_refuses_arrays_that_do_not_fit(tmp_path):
    poses = tk.Poses(np.arange(3), np.zeros(3), ["HAL"], np.zeros((3, 2, 3)))
    with pytest.raises(DatasetError, match="do not fit"):
        tk.write_poses(poses, tmp_path / "poses.csv")
