"""Video tracking on real rendered MJPG files: accuracy, identities, bad files, configs, palette."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from semrob.errors import DatasetError
from semrob.perception.video import (
    DEFAULT_SKIN, PALETTE, SKIN_BGR, ColourRange, RenderEntity, VideoConfig, VideoTracks,
    load_video_config, pixels_to_metres, render_video, track_video,
)

N, FPS, W, H = 90, 30.0, 640, 480
ORANGE_R, BOX_R, HAND_R = 18, 30, 26
GRIP = np.array([0.0, -48.0])  # carried orange's centre from the hand's: the hand hides its rim


def _segment(a, b, n):
    """n points from a to b, inclusive."""
    return np.linspace(a, b, n)


def _scene() -> dict[str, tuple[str, np.ndarray, int]]:
    """Name -> (class, (N, 2) true centres, radius) of the test scene."""
    t = np.arange(N)
    left = np.c_[110 + 40 * np.sin(2 * np.pi * t / N), 330 + 30 * np.cos(2 * np.pi * t / N)]
    right = np.vstack([_segment((330, 420), (260, 268), 20), _segment((260, 268), (400, 298), 40),
                       _segment((400, 298), (330, 430), 30)])
    orange_1 = np.vstack([np.tile((260, 220), (20, 1)), right[20:60] + GRIP,
                          np.tile(right[59] + GRIP, (30, 1))])
    # Leaves on the right, stays out, comes back lower down than it left.
    orange_2 = np.vstack([_segment((540, 120), (700, 120), 25), np.tile((700, 120), (25, 1)),
                          _segment((700, 200), (560, 200), 25), np.tile((560, 200), (15, 1))])
    box = np.tile((470, 360), (N, 1)).astype(float)
    return {"left_hand": ("hand", left, HAND_R), "right_hand": ("hand", right, HAND_R),
            "orange_1": ("orange", orange_1, ORANGE_R), "orange_2": ("orange", orange_2, ORANGE_R),
            "box_1": ("box", box, BOX_R)}


def _config(**kw) -> VideoConfig:
    return VideoConfig(objects={"orange": PALETTE["yellow"][0], "box": PALETTE["blue"][0]},
                       counts={"orange": 2}, **kw)


def _entities(scene) -> list[RenderEntity]:
    colours = {"orange": PALETTE["yellow"][1], "box": PALETTE["blue"][1], "hand": SKIN_BGR}
    return [RenderEntity(name, "hand" if cls == "hand" else "object", colours[cls], r, xy)
            for name, (cls, xy, r) in scene.items()]


@pytest.fixture(scope="module")
def scene_video(tmp_path_factory):
    scene = _scene()
    path = render_video(tmp_path_factory.mktemp("video") / "scene.avi", entities=_entities(scene),
                        size=(W, H), fps=FPS)
    return path, scene


@pytest.fixture(scope="module")
def scene_tracks(scene_video) -> VideoTracks:
    return track_video(scene_video[0], _config())


def _inside(xy: np.ndarray, r: int) -> np.ndarray:
    """Frames where a disc of radius r at xy lies wholly inside the frame."""
    return ((xy[:, 0] - r >= 0) & (xy[:, 0] + r <= W - 2)
            & (xy[:, 1] - r >= 0) & (xy[:, 1] + r <= H - 2))


def test_names_classes_and_timeline(scene_tracks):
    assert scene_tracks.classes == {"orange_1": "orange", "orange_2": "orange", "box_1": "box",
                                    "left_hand": "hand", "right_hand": "hand"}
    assert scene_tracks.n_frames == N and scene_tracks.fps == pytest.approx(FPS)
    assert scene_tracks.size == (W, H)
    np.testing.assert_allclose(scene_tracks.times, np.arange(N) / FPS)
    assert all(xy.shape == (N, 2) for xy in scene_tracks.positions.values())


@pytest.mark.parametrize("name", ["left_hand", "right_hand", "orange_1", "orange_2", "box_1"])
def test_centroids_follow_truth(scene_tracks, scene_video, name):
    _, truth, r = scene_video[1][name]
    got = scene_tracks.positions[name]
    full = _inside(truth, r)
    err = np.linalg.norm(got[full] - truth[full], axis=1)  # NaN (missed) counts as a failure
    assert np.mean(err <= 4.0) >= 0.95, (name, np.nanmax(err), np.isnan(err).sum())


def test_object_out_of_frame_is_unseen_then_found_again(scene_tracks, scene_video):
    truth = scene_video[1]["orange_2"][1]
    out = truth[:, 0] - ORANGE_R >= W + 1
    seen = scene_tracks.seen("orange_2")
    assert out.sum() >= 20 and not seen[out].any()
    back = np.flatnonzero(out)[-1] + 1
    assert seen[back + 3:].all()  # found again once back, at another height than it left


def test_identities_never_swap(scene_tracks, scene_video):
    scene = scene_video[1]
    for name, xy in scene_tracks.positions.items():
        cls = scene_tracks.classes[name]
        rivals = [n for n, (c, _, _) in scene.items() if c == cls]
        for i in np.flatnonzero(~np.isnan(xy[:, 0])):
            nearest = min(rivals, key=lambda n: np.linalg.norm(scene[n][1][i] - xy[i]))
            assert nearest == name, (name, i)


def test_carried_object_keeps_its_name_under_the_hand(scene_tracks, scene_video):
    truth = scene_video[1]["orange_1"][1]
    carried = slice(20, 60)
    got = scene_tracks.positions["orange_1"][carried]
    assert not np.isnan(got).any()
    assert np.linalg.norm(got - truth[carried], axis=1).max() <= 4.0
    # The hand that holds it stays the right hand the whole way.
    hand = scene_tracks.positions["right_hand"][carried]
    assert np.linalg.norm(hand - scene_video[1]["right_hand"][1][carried], axis=1).max() <= 4.0


def test_progress_is_called_per_frame(scene_video):
    calls = []
    track_video(scene_video[0], _config(), progress=calls.append)
    assert calls == list(range(1, N + 1))


def test_full_resolution_agrees(scene_video, scene_tracks):
    full = track_video(scene_video[0], _config(downscale=1))
    for name, xy in full.positions.items():
        assert np.mean(full.seen(name) == scene_tracks.seen(name)) > 0.95
        both = full.seen(name) & scene_tracks.seen(name)
        assert np.linalg.norm(xy[both] - scene_tracks.positions[name][both], axis=1).max() < 3.0


def test_hands_that_touch_and_part_keep_their_names(tmp_path):
    # Overlapping for 10 frames (one skin blob), then back where they came from.
    go = np.r_[np.linspace(0, 1, 20), np.ones(10), np.linspace(1, 0, 20)]
    left = np.c_[200 + 100 * go, np.full(go.size, 240.0)]
    right = np.c_[440 - 100 * go, 250 + 10 * go]
    path = render_video(tmp_path / "touch.avi", entities=[
        RenderEntity("l", "hand", SKIN_BGR, HAND_R, left),
        RenderEntity("r", "hand", SKIN_BGR, HAND_R, right)])
    tracks = track_video(path, VideoConfig(objects={"cup": PALETTE["green"][0]}))
    apart = np.abs(left[:, 0] - right[:, 0]) > 2 * HAND_R + 4
    assert apart[:10].all() and apart[-10:].all() and not apart[20:30].any()
    for name, truth in (("left_hand", left), ("right_hand", right)):
        err = np.linalg.norm(tracks.positions[name][apart] - truth[apart], axis=1)
        assert (err < 3.0).all(), name
    assert not tracks.seen("cup_1").any()


def test_one_hand_is_the_right_hand(tmp_path):
    xy = np.c_[np.linspace(100, 300, 10), np.full(10, 200.0)]
    path = render_video(tmp_path / "one.avi", entities=[
        RenderEntity("h", "hand", SKIN_BGR, HAND_R, xy),
        RenderEntity("b", "object", PALETTE["green"][1], 20, np.tile((500, 300.0), (10, 1)))])
    tracks = track_video(path, VideoConfig(objects={"cup": PALETTE["green"][0]}, hands=1))
    assert set(tracks.positions) == {"right_hand", "cup_1"}
    np.testing.assert_allclose(tracks.positions["right_hand"], xy, atol=2.0)


def test_unseen_tracks_are_all_nan_and_invisible_frames_are_gaps(tmp_path):
    xy = np.tile((320, 240.0), (12, 1))
    visible = np.arange(12) % 4 != 1
    path = render_video(tmp_path / "gaps.avi", entities=[
        RenderEntity("b", "object", PALETTE["red"][1], 20, xy, visible)])
    tracks = track_video(path, VideoConfig(objects={"ball": PALETTE["red"][0]},
                                           counts={"ball": 2}, hands=2))
    np.testing.assert_array_equal(tracks.seen("ball_1"), visible)
    for name in ("ball_2", "left_hand", "right_hand"):
        assert not tracks.seen(name).any()


# --- bad files -------------------------------------------------------------------------------
def test_missing_file(tmp_path):
    path = tmp_path / "nope.avi"
    with pytest.raises(DatasetError, match="nope.avi"):
        track_video(path, _config())


def test_empty_file(tmp_path):
    path = tmp_path / "empty.avi"
    path.write_bytes(b"")
    with pytest.raises(DatasetError, match="empty.avi"):
        track_video(path, _config())


def test_corrupt_file(tmp_path):
    path = tmp_path / "corrupt.avi"
    path.write_bytes(np.random.default_rng(0).integers(0, 256, 50_000, dtype=np.uint8).tobytes())
    with pytest.raises(DatasetError, match="corrupt.avi") as info:
        track_video(path, _config())
    assert info.value.where == str(path)


def test_render_rejects_mismatched_lengths(tmp_path):
    with pytest.raises(DatasetError, match="frames"):
        render_video(tmp_path / "x.avi", entities=[
            RenderEntity("a", "object", (0, 0, 255), 5, np.zeros((3, 2))),
            RenderEntity("b", "object", (0, 0, 255), 5, np.zeros((4, 2)))])


def test_render_unwritable_place(tmp_path):
    with pytest.raises(DatasetError, match="no_dir"):
        render_video(tmp_path / "no_dir" / "x.avi",
                     entities=[RenderEntity("a", "object", (0, 0, 255), 5, np.zeros((3, 2)))])


# --- configs ---------------------------------------------------------------------------------
def test_config_json_round_trip(tmp_path):
    config = _config(max_jump=50.0, downscale=1)
    path = tmp_path / "video.json"
    path.write_text(json.dumps(config.to_json()))
    back = load_video_config(path)
    assert back == config and back.count("box") == 1 and back.count("orange") == 2


@pytest.mark.parametrize("change, key", [
    ({"colour": 1}, "colour"),
    ({"hands": 3}, "hands"),
    ({"counts": {"apple": 1}}, "counts.apple"),
    ({"objects": {"orange": {"lower": [10, 0, 0]}}}, "objects.orange"),
    ({"objects": {"orange": {"lower": [200, 0, 0], "upper": [10, 255, 255]}}}, "objects.orange"),
    ({"skin": {"lower": [0, 0, 0], "upper": "high"}}, "skin"),
    ({"max_jump": -1}, "max_jump"),
    ({"objects": {}, "counts": {}, "hands": 0}, "nothing to track"),
])
def test_config_bad_key_names_key_and_file(tmp_path, change, key):
    data = {**_config().to_json(), **change}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(DatasetError, match=key) as info:
        load_video_config(path)
    assert info.value.where == str(path)


def test_config_missing_objects_and_bad_files(tmp_path):
    path = tmp_path / "cfg.json"
    path.write_text(json.dumps({"hands": 2}))
    with pytest.raises(DatasetError, match="objects") as info:
        load_video_config(path)
    assert info.value.where == str(path)
    path.write_text("{\n  not json")
    with pytest.raises(DatasetError, match="not JSON") as info:
        load_video_config(path)
    assert info.value.where == f"{path}:2"
    with pytest.raises(DatasetError, match="missing.json"):
        load_video_config(tmp_path / "missing.json")


# --- colours ---------------------------------------------------------------------------------
def test_hue_wrap_around():
    red = ColourRange((170, 100, 100), (8, 255, 255))
    hsv = np.array([[[175, 200, 200], [3, 200, 200], [90, 200, 200], [12, 200, 200]]], np.uint8)
    assert red.wraps
    assert red.mask(hsv)[0].tolist() == [255, 255, 0, 0]


def _opened_blobs(mask: np.ndarray) -> list[tuple[int, np.ndarray]]:
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    _, _, stats, centroids = cv2.connectedComponentsWithStats(mask)
    return [(int(a), c) for a, c in zip(stats[1:, cv2.CC_STAT_AREA], centroids[1:]) if a >= 30]


def test_palette_and_skin_separate_after_mjpg(tmp_path):
    # Each colour alone, and each touching a hand, on the default background, through MJPG.
    entities, where = [], {}
    for i, (name, (_, bgr)) in enumerate(PALETTE.items()):
        x = 60.0 + 95 * i
        where[name] = [(x, 120.0), (x, 330.0)]
        entities += [RenderEntity(name, "object", bgr, 22, np.tile((x, 120.0), (2, 1))),
                     RenderEntity(name + "+", "object", bgr, 22, np.tile((x, 330.0), (2, 1))),
                     RenderEntity(f"hand{i}", "hand", SKIN_BGR, 26, np.tile((x, 380.0), (2, 1)))]
    path = render_video(tmp_path / "palette.avi", entities=entities)
    capture = cv2.VideoCapture(str(path))
    ok, frame = capture.read()
    capture.release()
    assert ok
    hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
    for name, (colour, _) in PALETTE.items():
        blobs = _opened_blobs(colour.mask(hsv))
        assert len(blobs) == 2, (name, blobs)  # its two discs, nothing of any other colour
        for area, centre in blobs:
            assert min(np.linalg.norm(centre - np.array(w)) for w in where[name]) < 3.0
            assert area > 0.85 * np.pi * 22 ** 2 * (0.8 if centre[1] > 200 else 1.0)
    hands = _opened_blobs(DEFAULT_SKIN.mask(hsv))
    assert len(hands) == len(PALETTE)
    assert all(abs(c[1] - 380.0) < 2.0 for _, c in hands)
    background = np.full((1, 1, 3), 235, np.uint8)
    bg_hsv = cv2.cvtColor(background, cv2.COLOR_BGR2HSV)
    assert not any(c.mask(bg_hsv).any() for c, _ in PALETTE.values())
    assert not DEFAULT_SKIN.mask(bg_hsv).any()


def test_pixels_to_metres():
    xy = np.array([[0.0, 479.0], [100.0, 0.0], [np.nan, np.nan]])
    tracks = VideoTracks(fps=30.0, times=np.arange(3) / 30, positions={"a": xy},
                         classes={"a": "cup"}, size=(640, 480))
    m = pixels_to_metres(tracks, 0.002)["a"]
    np.testing.assert_allclose(m[:2], [[0.0, 0.0, 0.0], [0.2, 0.958, 0.0]])
    assert np.isnan(m[2]).all()
    raw = pixels_to_metres(tracks, 0.002, flip_y=False)["a"]
    np.testing.assert_allclose(raw[1], [0.2, 0.0, 0.0])


def test_a_corrupt_video_through_the_cli_is_one_line_without_ffmpegs_own(tmp_path):
    from conftest import one_error_line, semrob_cli
    video = tmp_path / "corrupt.mp4"  # an MP4 header without its index: FFmpeg says so itself
    video.write_bytes(b"\x00\x00\x00\x18ftypmp42\x00\x00\x00\x00mp42isom" + bytes(4000))
    video.with_suffix(".json").write_text(json.dumps(_config().to_json()))
    result = semrob_cli("perceive", str(video), "--out", str(tmp_path / "states.csv"))
    one_error_line(result, "corrupt.mp4", "cannot open the video")
    assert not (tmp_path / "states.csv").exists()
