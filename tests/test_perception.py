"""From sensors to states: timeline alignment, the detector, the stand-in sets, video, the CLI."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from semrob.datasets import standin
from semrob.datasets.demonstration import read_demonstration, read_truth
from semrob.errors import DatasetError, UnknownTermError, ValidationError
from semrob.perception.detector import (AtomicPropertyDetector, DetectorConfig, Frames,
                                        OnlineDetector)
from semrob.perception.tracks import SensorStream, align
from semrob.workflows import perceive as pw

from conftest import semrob_cli


@pytest.fixture(scope="module")
def kb(memory_kb):
    return memory_kb


@pytest.fixture(scope="module")
def standin_sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("standin")
    return {scenario: standin.generate_set(scenario, root / scenario, seed=1)
            for scenario in standin.SCENARIOS}


# --- timeline ----------------------------------------------------------------------------------
def test_streams_at_different_rates_and_offsets_meet_on_one_timeline():
    t_fast = np.arange(0, 2, 0.01)
    t_slow = np.arange(0, 2, 1 / 30) - 0.05  # its own clock runs 50 ms behind
    fast = SensorStream("fast", t_fast, {"a": t_fast * 2})
    slow = SensorStream("slow", t_slow, {"b": (t_slow + 0.05) * 3}, clock_offset=0.05)
    timeline = align([fast, slow], 100.0)
    assert timeline.rate == 100.0 and abs(timeline.times[1] - 0.01) < 1e-12
    inside = ~np.isnan(timeline.channels["b"])
    np.testing.assert_allclose(timeline.channels["b"][inside], timeline.times[inside] * 3,
                               atol=1e-9)
    np.testing.assert_allclose(timeline.channels["a"][:150], timeline.times[:150] * 2, atol=1e-9)


def test_short_dropouts_are_bridged_and_long_ones_stay_unknown():
    t = np.arange(0, 3, 0.01)
    v = np.sin(t)
    v[50:55] = np.nan  # 50 ms
    v[150:200] = np.nan  # 0.5 s
    timeline = align([SensorStream("s", t, {"x": v})], 100.0, max_gap=0.2)
    x = timeline.channels["x"]
    assert np.isfinite(x[50:55]).all()
    np.testing.assert_allclose(x[52], np.sin(t[52]), atol=1e-3)
    assert np.isnan(x[151:200]).all() and timeline.unknown("x")[160]


@pytest.mark.parametrize("times, values, message", [
    ([0.0, 0.1, 0.05, 0.2], [1.0, 2.0, 3.0, 4.0], "time goes backwards .* at row 4"),
    ([0.0, 0.1, 0.2], [np.nan, np.nan, np.nan], "channel x has no values"),
    ([], [], "no samples"),
])
def test_bad_streams_are_refused_by_name(times, values, message):
    with pytest.raises(DatasetError, match=message):
        align([SensorStream("s", np.array(times), {"x": np.array(values)}, source="s.csv")],
              100.0)


# --- detector ----------------------------------------------------------------------------------
def _random_frames(seed: int, n: int = 2000) -> Frames:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    hand = np.column_stack([0.3 * np.sin(t * rng.uniform(0.3, 1.2)), 0.2 * np.cos(t * 0.5),
                            0.1 + 0 * t]) + rng.normal(0, 0.005, (n, 3))
    hand[rng.integers(100, n - 100):][:30] = np.nan
    objects = np.stack([np.tile(rng.uniform(-0.3, 0.3, 3), (n, 1)) for _ in range(3)], axis=1)
    objects[rng.integers(100, n - 200):][:150, 1] = np.nan
    skin = rng.random(n)
    return Frames(t, hand, objects, ["a", "b", "c"], np.array([False, True, False]), skin)


@pytest.mark.parametrize("seed", range(5))
def test_online_push_equals_the_causal_offline_form_frame_by_frame(seed):
    frames = _random_frames(seed)
    offline = AtomicPropertyDetector(zero_phase=False).detect(frames)
    online = OnlineDetector(frames.names, frames.tools, 100.0)
    for i in range(len(frames.times)):
        got = online.push(frames.hand[i], frames.objects[i], frames.skin[i])
        assert got == (offline.motion[i], offline.acted_on[i], offline.in_hand[i]), i


def test_online_equals_causal_on_a_robot_demonstration_with_occlusion(standin_sets, kb):
    folder = standin_sets["packing"][0]
    demo = read_demonstration(folder)
    frames = pw.frames_of(demo, pw.tool_flags(kb, demo.objects))["right_hand"]
    offline = AtomicPropertyDetector(zero_phase=False).detect(frames)
    online = pw.run_online(frames)
    np.testing.assert_array_equal(online.codes(), offline.codes())
    # The orange vanishes inside the gripper, yet the palm keeps it in hand.
    hidden = np.isnan(frames.objects[:, 0]).any(axis=1)
    held = offline.in_hand == 0
    assert (hidden & held).sum() > 50


def test_thresholds_are_configurable_and_checked():
    cfg = DetectorConfig().with_values(speed_threshold=0.1, min_duration=0.2)
    assert cfg.speed_threshold == 0.1
    with pytest.raises(ValidationError, match="unknown detector setting 'speed'"):
        DetectorConfig().with_values(speed=1)
    with pytest.raises(ValidationError, match="Nyquist"):
        DetectorConfig(cutoff_hz=80).checked(100.0)
    frames = _random_frames(1)
    slow = AtomicPropertyDetector(DetectorConfig(speed_threshold=10.0)).detect(frames)
    assert set(np.unique(slow.motion)) <= {0, -1}


def test_tool_use_is_asked_of_the_ontology(standin_sets, kb):
    folder = standin_sets["sandwich"][0]
    demo = read_demonstration(folder)
    flags = pw.tool_flags(kb, demo.objects)
    assert flags["knife_1"] and not flags["bread_1"]
    as_bread = {name: False for name in flags}
    frames = pw.frames_of(demo, as_bread)["right_hand"]
    states = AtomicPropertyDetector().detect(frames)
    assert not (states.motion == 2).any()  # no tool, no tool_use
    with pytest.raises(UnknownTermError, match="object mystery_1 has class semrob:Unobtainium"):
        pw.tool_flags(kb, {"mystery_1": "semrob:Unobtainium"})


def test_the_generator_s_instruments_are_the_ontology_s(kb):
    # Truth uses the generator's TOOLS, perception asks the ontology: they must agree.
    for scenario, scene_of in standin.SCENARIOS.items():
        for style in ("common", "rolling", "presliced"):
            objects = {name: cls for name, (cls, _) in scene_of(style).objects.items()}
            flags = pw.tool_flags(kb, objects)
            assert {n for n, f in flags.items() if f} == \
                {n for n, c in objects.items() if c in standin.TOOLS}, scenario


def test_a_pouring_bottle_is_tool_use_and_a_leaving_hand_acts_on_nothing(standin_sets, kb):
    folder = standin_sets["pancake"][0]
    truth = read_truth(folder)
    poured = {tuple(s) for s in truth.states["right_hand"]}
    assert ("tool_use", "maker_1", "dough_1") in poured
    # Reaching from afar already names what the hand reaches for (METHODS.md §1: "the object
    # the hand is moving towards"), and an empty hand moving off names nothing.
    states = pw.perceive(folder, kb).states["right_hand"]
    names = [states.names(i) for i in range(len(states))]
    reach = [i for i, n in enumerate(names) if n == ("move", "dough_1", "none")]
    assert reach and min(states.distances[i][list(states.objects).index("dough_1")]
                         for i in reach) < 0.15 < max(
        states.distances[i][list(states.objects).index("dough_1")] for i in reach)


# --- the stand-in sets -------------------------------------------------------------------------
def test_every_variation_of_every_scenario_agrees_with_its_ground_truth(standin_sets, kb):
    report = {}
    for scenario, folders in standin_sets.items():
        for folder in folders:
            a = pw.agreement(pw.perceive(folder, kb), read_truth(folder))
            report[f"{scenario}/{folder.name}"] = a.per_hand
    worst = min(v for hands in report.values() for v in hands.values())
    below = {k: v for k, v in report.items() if min(v.values()) < 0.95}
    # Target: 95% of frames per variation at 5 mm of position noise.
    assert worst >= 0.95 and not below, below


def test_generation_is_seeded_and_reproducible(tmp_path):
    a = standin.generate("pancake", tmp_path / "a", seed=5)
    b = standin.generate("pancake", tmp_path / "b", seed=5)
    c = standin.generate("pancake", tmp_path / "c", seed=6)
    assert (a / "mocap.csv").read_bytes() == (b / "mocap.csv").read_bytes()
    assert (a / "mocap.csv").read_bytes() != (c / "mocap.csv").read_bytes()
    truth = read_truth(a)
    one, two = truth.activities["annotator1"], truth.activities["annotator2"]
    assert [r[3] for r in one] == [r[3] for r in two]
    assert any(abs(x[1] - y[1]) > 0.01 for x, y in zip(one, two))


def test_robot_sensors_have_their_own_rates_offsets_and_a_dropout(standin_sets):
    demo = read_demonstration(standin_sets["packing"][0])
    rates = {s["name"]: s["rate_hz"] for s in demo.manifest["sensors"]}
    offsets = {s["name"]: s["clock_offset_s"] for s in demo.manifest["sensors"]}
    assert rates == {"effector": 100.0, "camera": 30.0, "skin": 100.0}
    assert offsets["camera"] != 0 and offsets["skin"] != offsets["camera"]


def test_the_video_pipeline_reproduces_the_rendered_states(tmp_path, kb):
    folder = standin.generate("sandwich", tmp_path / "video", seed=3, video=True)
    perceived = pw.perceive_any(folder / "video.avi", kb)
    truth: dict[str, list] = {}
    with (folder / "truth" / "video_states.csv").open() as fh:
        for row in csv.DictReader(fh):
            truth.setdefault(row["hand"], []).append((row["motion"], row["acted_on"],
                                                      row["in_hand"]))
    for hand, states in perceived.states.items():
        got = [states.names(i) for i in range(len(states))]
        n = min(len(got), len(truth[hand]))
        assert n > 300
        assert np.mean([got[i] == truth[hand][i] for i in range(n)]) >= 0.90, hand


# --- CLI and bad input -------------------------------------------------------------------------
def test_cli_generate_perceive_validate_and_figure(tmp_path):
    out = tmp_path / "sets"
    gen = semrob_cli("datasets", "generate", "sandwich", "--out", str(out), "--seed", "2",
                     "--variation", "s1-normal")
    assert gen.returncode == 0, gen.stderr
    demo = out / "s1-normal"
    states = tmp_path / "states.csv"
    figure = tmp_path / "timeline.png"
    run = semrob_cli("perceive", str(demo), "--out", str(states), "--figure", str(figure))
    assert run.returncode == 0, run.stderr
    rows = list(csv.DictReader(states.open()))
    assert {r["hand"] for r in rows} == {"left_hand", "right_hand"}
    assert {r["motion"] for r in rows} >= {"move", "not_move", "tool_use"}
    assert figure.read_bytes()[:4] == b"\x89PNG"
    assert run.stdout.splitlines() == [str(states), str(figure)]  # what it wrote
    online = semrob_cli("perceive", str(demo), "--out", str(tmp_path / "online.csv"), "--online")
    assert online.returncode == 0, online.stderr
    check = semrob_cli("datasets", "validate", str(out))
    assert check.returncode == 0, check.stderr
    assert "worst_agreement=" in check.stdout
    assert f"{demo}: ok sandwich subject=s1 speed=normal " in check.stdout
    listing = semrob_cli("datasets", "list")
    assert "packing:" in listing.stdout and "kth:" in listing.stdout


def _break(folder: Path, edit) -> None:
    path = folder / "mocap.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")


@pytest.mark.parametrize("edit, message", [
    (lambda ls: [ls[0].replace("left_hand_x", "left_hand_q")] + ls[1:],
     "column left_hand_x missing"),
    (lambda ls: ls[:5] + [ls[5].replace(ls[5].split(",")[1], "abc", 1)] + ls[6:],
     r"mocap.csv:6 column left_hand_x: 'abc' is not a number"),
    (lambda ls: ls[:10] + [ls[3]] + ls[11:], "time goes backwards .* at row 11"),
    (lambda ls: [], "mocap.csv: empty file"),
    (lambda ls: [ls[0]] + [",".join([r.split(",")[0]] + [""] * (len(r.split(",")) - 1))
                           for r in ls[1:]], "has no values"),
])
def test_cli_bad_input_is_one_line_naming_file_row_or_column(tmp_path, edit, message):
    folder = standin.generate("sandwich", tmp_path / "bad", seed=1)
    _break(folder, edit)
    result = semrob_cli("perceive", str(folder), "--out", str(tmp_path / "s.csv"))
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("semrob: error:"), result.stderr
    import re
    assert re.search(message, lines[0]), lines[0]
    assert not (tmp_path / "s.csv").exists()


def test_cli_refuses_unknown_objects_and_corrupt_video(tmp_path):
    folder = standin.generate("pancake", tmp_path / "p", seed=1)
    manifest = folder / "demonstration.json"
    manifest.write_text(manifest.read_text().replace("semrob:Spatula", "semrob:Flubber"))
    result = semrob_cli("perceive", str(folder), "--out", str(tmp_path / "s.csv"))
    assert result.returncode == 1 and "semrob:Flubber" in result.stderr
    video = tmp_path / "broken.avi"
    video.write_bytes(b"\x00garbage" * 100)
    (tmp_path / "broken.json").write_text('{"objects": {}}')
    result = semrob_cli("perceive", str(video), "--out", str(tmp_path / "v.csv"))
    assert result.returncode == 1 and "broken.avi" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_the_shipped_stand_in_sets_validate(kb):
    root = Path(__file__).resolve().parent.parent / "datasets"
    report = pw.validate_tree(root, kb)
    scenarios = {row["scenario"] for row in report["demonstrations"]}
    assert scenarios == set(standin.SCENARIOS)
    assert report["worst_agreement"] >= 0.95
    assert sum(f.stat().st_size for f in root.rglob("*") if f.is_file()) < 10 * 2**20
    assert (root / "sandwich-video" / "s1-normal" / "video.avi").is_file()


def test_table_setting_is_also_written_in_the_tum_kitchen_format(tmp_path):
    from semrob.datasets import tum_kitchen
    folder = standin.generate("table-setting", tmp_path / "ts", seed=2)
    data = tum_kitchen.load_tum_kitchen(folder / "tum")
    assert data.poses.parts == ["BEC", "HAL", "HAR"] and not data.quirks
    raw = set(data.labels.raw["righthand"])
    assert {"Reaching", "TakingSomething", "TakingSomeThing"} <= raw
    assert set(data.labels.righthand) == {"Idle", "Reach", "Take", "PutSomethingSomewhere",
                                          "Release"}
    mocap = read_demonstration(folder)
    hand = mocap.streams[0].channels["right_hand"]
    np.testing.assert_allclose(np.nanmean(data.poses.part("HAR"), axis=0),
                               np.nanmean(hand, axis=0), atol=0.01)


def _assert_derivatives_match_np_gradient_per_run(rows: np.ndarray) -> None:
    from semrob.perception.detector import _derivative
    central, causal = _derivative(rows, 100.0, central=True), _derivative(rows, 100.0, False)
    for r, row in enumerate(rows):
        known = np.isfinite(row)
        assert np.array_equal(np.isnan(central[r]), ~known)
        padded = np.concatenate([[False], known, [False]])
        edges = np.flatnonzero(padded[1:] != padded[:-1])
        for start, stop in zip(edges[::2], edges[1::2]):
            run = row[start:stop]
            expected = np.gradient(run) * 100.0 if len(run) > 1 else np.zeros(1)
            assert np.array_equal(central[r, start:stop], expected)
            backward = np.concatenate([[0.0], np.diff(run) * 100.0])
            assert np.allclose(causal[r, start:stop], backward, rtol=0, atol=1e-9)
        assert np.array_equal(np.isnan(causal[r]), ~known)


def test_derivatives_split_at_unknown_samples_like_np_gradient_on_each_run():
    from semrob.perception.detector import _derivative, _objects_by_axis
    rng = np.random.default_rng(3)
    rows = rng.normal(size=(3, 40))
    rows[0, [5, 6, 12, 14, 39]] = np.nan  # runs of 7, 5, 1, 24 samples, then unknown
    rows[1, [0, 2, 3, 37]] = np.nan  # runs of 1, 33 and 2 samples
    _assert_derivatives_match_np_gradient_per_run(rows)
    # One signal is one row; one sample has no neighbour to differ from.
    single = _derivative(rows[1], 100.0, central=True)
    assert np.array_equal(single, _derivative(rows[1:2], 100.0, central=True)[0], equal_nan=True)
    assert np.array_equal(_derivative(np.array([[2.0], [np.nan]]), 100.0, central=True),
                          np.array([[0.0], [np.nan]]), equal_nan=True)
    # The transposing copy, block by block, is the plain transpose.
    objects = rng.normal(size=(20_000, 4, 3))
    assert np.array_equal(_objects_by_axis(objects), objects.transpose(1, 2, 0))


@pytest.mark.parametrize("seed", range(6))
def test_derivatives_match_np_gradient_under_any_pattern_of_unknown_samples(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 60))
    rows = rng.normal(size=(4, n))
    rows[rng.random(rows.shape) < rng.uniform(0.05, 0.6)] = np.nan
    rows[3, rng.integers(0, n)] = np.inf  # not finite is unknown too
    rows[2] = np.nan  # an object never seen
    _assert_derivatives_match_np_gradient_per_run(rows)


def _two_objects_in_one_hand(n: int = 900) -> Frames:
    # The hand holds a from frame 100; b joins it nearer at frame 300. The hand keeps a.
    t = np.arange(n) / 100.0
    hand = np.column_stack([0.2 * np.sin(t * 0.8), 0.1 * t, 0.1 + 0 * t])
    objects = np.tile(np.array([[0.4, 0.4, 0.0], [-0.4, 0.4, 0.0]]), (n, 1, 1))
    objects[100:, 0] = hand[100:] + [0.04, 0.0, 0.0]
    objects[300:, 1] = hand[300:] + [0.0, 0.02, 0.0]
    return Frames(t, hand, objects, ["a", "b"], np.array([False, False]), np.full(n, np.nan))


@pytest.mark.parametrize("block", [1, 2, 7, 100])
def test_classifying_block_by_block_gives_the_whole_recording_s_states(standin_sets, kb,
                                                                        monkeypatch, block):
    # The latches and holds carry over block edges; any block size gives the same states.
    from semrob.perception import detector
    demo = read_demonstration(standin_sets["sandwich"][0])
    recordings = [*pw.frames_of(demo, pw.tool_flags(kb, demo.objects)).values(),
                  _random_frames(block), _two_objects_in_one_hand()]
    for zero_phase in (True, False):
        whole = [AtomicPropertyDetector(zero_phase=zero_phase).detect(f) for f in recordings]
        monkeypatch.setattr(detector, "CLASSIFY_BLOCK", block)
        for frames, expected in zip(recordings, whole):
            np.testing.assert_array_equal(
                AtomicPropertyDetector(zero_phase=zero_phase).detect(frames).codes(),
                expected.codes())
        monkeypatch.undo()
    assert (whole[-1].in_hand[350:] == 0).all()  # a, held first, though b is nearer
