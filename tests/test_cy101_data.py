"""The CY101 loader on the real files and on broken copies of them."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from semrob.datasets import cy101
from semrob.errors import DatasetError


@pytest.fixture(scope="module")
def real(cy101_dir):
    return cy101.load(cy101_dir)


def test_real_files_give_every_context_object_and_property(real):
    assert len(real.contexts) == 48
    assert len(real.objects) == 100 and "no_object" not in real.objects
    assert len(real.category_names) == 20
    assert all(len(real.objects_of(c)) == 5 for c in real.category_names)
    assert real.categories["bigstuffedanimal_pink_dog"] == "bigstuffedanimal"
    assert set(real.weights) == set(real.objects) == set(real.heights)
    assert real.weights["egg_wood"] == pytest.approx(3.8)
    assert "squishy" in real.words["ball_basket"]
    for name, ctx in real.contexts.items():
        assert np.isfinite(ctx.features).all(), name
        keys = list(zip(ctx.objects, ctx.trials))
        assert keys == sorted(keys), name  # rows sorted on reading
        assert len(set(keys)) == len(keys), name
    assert real.contexts["look_color"].width == 512
    assert real.contexts["grasp_fingers"].width == 6


def test_every_quirk_of_the_real_files_is_reported_with_file_and_row(real):
    by_kind = {}
    for q in real.quirks:
        by_kind.setdefault(q.kind, []).append(q)
    nan = [q for q in by_kind["NaN values"] if q.file.endswith("hold_vibro.txt")]
    assert nan and nan[0].row is not None and "smallstuffedanimal_otter_t3" in nan[0].detail
    wide = by_kind["wrong width"]
    assert any(q.file.endswith("hold_haptics.txt") and q.row == 402 for q in wide)
    assert any("basket_cylinder" in q.detail and "t5" in q.detail for q in by_kind["missing trial"])
    assert len([q for q in by_kind["pseudo-object"] if "_t" in q.detail]) >= 50
    assert any("timber_pentagon_t1" in q.detail for q in by_kind["unsorted rows"])
    # Excluded rows are really gone, and nothing was filled in their place.
    hold_haptics = real.contexts["hold_haptics"]
    assert ("smallstuffedanimal_otter", 3) not in set(zip(hold_haptics.objects, hold_haptics.trials))
    assert "no_object" not in set(real.contexts["crush_haptics"].objects)
    assert all(q.excluded is False for q in by_kind["unsorted rows"] + by_kind["missing trial"])
    assert str(nan[0]).startswith("sensorimotor_features/hold_vibro.txt:")


def test_interactions_align_contexts_and_leave_unobserved_rows_nan(real):
    rows = cy101.interactions(real)
    assert len(rows.objects) == 500
    i = rows.row_of()[("smallstuffedanimal_otter", 3)]
    assert np.isnan(rows.X["hold_haptics"][i]).all()
    assert np.isfinite(rows.X["lift_slow_haptics"][i]).all()


def _copy(cy101_dir: Path, tmp_path: Path, contexts=("lift_slow_haptics", "shake_audio")) -> Path:
    root = tmp_path / "cy101"
    (root / cy101.FEATURES_DIR).mkdir(parents=True)
    for name in (cy101.OBJECTS_FILE, cy101.LABELS_FILE, cy101.PROPERTIES_FILE):
        shutil.copy(cy101_dir / name, root / name)
    for c in contexts:
        shutil.copy(cy101_dir / cy101.FEATURES_DIR / f"{c}.txt",
                    root / cy101.FEATURES_DIR / f"{c}.txt")
    return root


def test_broken_rows_are_reported_and_excluded_never_filled(cy101_dir, tmp_path):
    root = _copy(cy101_dir, tmp_path)
    path = root / cy101.FEATURES_DIR / "shake_audio.txt"
    lines = path.read_text().splitlines()
    first_key = lines[0].split(",")[0]
    lines.append(lines[0])  # duplicate key
    lines.append("ball_blue_t9," + ",".join(["abc"] * 100))  # not a number
    lines.append("ball_blue_t8," + ",".join(["nan"] * 100))  # NaN
    lines.append("ball_blue_t7,1,2,3")  # wrong width
    lines.append("mystery_object_t1," + ",".join(["1"] * 100))  # unknown object
    lines.append("badkey," + ",".join(["1"] * 100))  # no _t<trial>
    path.write_text("\n".join(lines) + "\n")
    data = cy101.load(root)
    kinds = {(q.kind, q.row) for q in data.quirks if q.file.endswith("shake_audio.txt")}
    n = len(lines)
    assert ("duplicate key", n - 5) in kinds
    assert ("not a number", n - 4) in kinds
    assert ("NaN values", n - 3) in kinds
    assert ("wrong width", n - 2) in kinds
    assert ("unknown object", n - 1) in kinds
    assert ("bad key", n) in kinds
    ctx = data.contexts["shake_audio"]
    keys = list(zip(ctx.objects, ctx.trials))
    assert keys.count(cy101.split_key(first_key)) == 1
    assert not {("ball_blue", 7), ("ball_blue", 8), ("ball_blue", 9)} & set(keys)


def test_missing_or_empty_inputs_fail_with_one_clear_line(cy101_dir, tmp_path):
    with pytest.raises(DatasetError, match="no such data folder"):
        cy101.load(tmp_path / "nowhere")
    root = _copy(cy101_dir, tmp_path)
    (root / cy101.OBJECTS_FILE).unlink()
    with pytest.raises(DatasetError, match=r"objects\.txt: missing file"):
        cy101.load(root)
    root2 = _copy(cy101_dir, tmp_path / "b", contexts=())
    with pytest.raises(DatasetError, match="no <behaviour>_<modality>.txt"):
        cy101.load(root2)
    root3 = _copy(cy101_dir, tmp_path / "c", contexts=("shake_audio",))
    (root3 / cy101.FEATURES_DIR / "shake_audio.txt").write_text("")
    with pytest.raises(DatasetError, match="no usable feature rows"):
        cy101.load(root3)


def test_unknown_behaviour_or_modality_names_what_exists(cy101_dir):
    with pytest.raises(DatasetError, match="unknown behaviour 'juggle'.*lift_slow"):
        cy101.load(cy101_dir, behaviours=["juggle"])
    with pytest.raises(DatasetError, match="unknown modality 'smell'"):
        cy101.load(cy101_dir, modalities=["smell"])
    data = cy101.load(cy101_dir, behaviours=["lift_slow", "shake"], modalities=["haptics"])
    assert sorted(data.contexts) == ["lift_slow_haptics", "shake_haptics"]


def test_weights_that_are_not_positive_and_objects_without_any_are_quirks(cy101_dir, tmp_path):
    root = _copy(cy101_dir, tmp_path)
    path = root / cy101.PROPERTIES_FILE
    lines = path.read_text().splitlines()
    first = next(i for i, line in enumerate(lines[1:], 1) if line.split("\t")[0] != "no_object")
    cells = lines[first].split("\t")
    dropped = next(line for line in lines[first + 1:] if line.split("\t")[0] != "no_object")
    lines[first] = "\t".join([cells[0]] + ["-3" if c.strip() else c for c in cells[1:]])
    lines.remove(dropped)
    path.write_text("\n".join(lines) + "\n")
    data = cy101.load(root)
    kinds = {(q.kind, q.row) for q in data.quirks if q.file == cy101.PROPERTIES_FILE}
    assert ("not positive", first + 1) in kinds
    missing = [q.detail for q in data.quirks if q.kind == "no properties"]
    # Reported once: the object whose row was refused is not reported again as missing.
    assert dropped.split("\t")[0].strip() in missing and cells[0].strip() not in missing
