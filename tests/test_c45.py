"""semrob's C4.5 against Weka's own J48 (Debian's weka package), on Weka's example sets."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from semrob.datasets.arff import read_arff
from semrob.learn import c45_arff as ca
from semrob.learn.c45 import add_errs, weka_split_point

from conftest import semrob_cli

WEKA_JAR = Path("/usr/share/java/weka.jar")
EXAMPLES = Path("/usr/share/doc/weka/examples")


@pytest.fixture(scope="module")
def weka():
    if not WEKA_JAR.is_file() or shutil.which("java") is None:
        pytest.fail("Weka is not installed: apt-get install weka (setup.sh installs it)")

    def run(*args: str) -> str:
        out = subprocess.run(["java", "-cp", str(WEKA_JAR), "weka.classifiers.trees.J48",
                              *args], capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        return out.stdout
    return run


def _example(name: str) -> Path:
    path = EXAMPLES / f"{name}.arff"
    if not path.is_file():
        pytest.fail(f"Weka example missing: {path}")
    return path


def _weka_tree(output: str) -> str:
    return output[output.index("J48 "):output.index("Time taken")].strip()


@pytest.mark.parametrize("name", ["weather.nominal", "contact-lenses", "vote", "soybean",
                                  "breast-cancer", "labor", "iris", "diabetes",
                                  "weather.numeric", "segment-challenge", "glass",
                                  "ionosphere"])
def test_the_tree_is_j48s_tree(weka, name):
    path = _example(name)
    data = ca.table(read_arff(path))
    ours = ca.fit(data).to_text(data.values).strip()
    assert ours == _weka_tree(weka("-t", str(path), "-no-cv"))


@pytest.mark.parametrize("name, options", [("credit-g", ()), ("vote", ("-U",)),
                                           ("breast-cancer", ("-C", "0.1")),
                                           ("diabetes", ("-M", "10")),
                                           ("soybean", ("-C", "0.5", "-M", "1"))])
def test_options_give_j48s_tree_too(weka, name, options):
    path = _example(name)
    data = ca.table(read_arff(path))
    params = {"unpruned": "-U" in options}
    if "-C" in options:
        params["confidence"] = float(options[options.index("-C") + 1])
    if "-M" in options:
        params["min_leaf"] = int(options[options.index("-M") + 1])
    ours = ca.fit(data, **params).to_text(data.values).strip()
    assert ours == _weka_tree(weka("-t", str(path), "-no-cv", *options))


def test_per_instance_predictions_agree_with_j48_on_segment(weka):
    train, test = _example("segment-challenge"), _example("segment-test")
    data, target = ca.table(read_arff(train)), ca.table(read_arff(test))
    ours = ca.fit(data).predict(target.X)
    lines = weka("-t", str(train), "-T", str(test), "-p", "0").splitlines()
    theirs = [int(m.group(1)) - 1 for m in (re.match(r"\s*\d+\s+\S+\s+(\d+):", line)
                                            for line in lines) if m]
    assert len(theirs) == len(ours) == len(target.y)
    assert np.mean(np.array(theirs) == ours) >= 0.995


@pytest.mark.parametrize("name, seed", [("iris", 1), ("diabetes", 1), ("vote", 1),
                                        ("labor", 7), ("breast-cancer", 3),
                                        ("weather.nominal", 1), ("contact-lenses", 1),
                                        ("soybean", 1), ("credit-g", 1)])
def test_cross_validation_uses_wekas_folds(weka, name, seed):
    path = _example(name)
    ours = 100 * ca.cross_validate(ca.table(read_arff(path)), 10, seed)
    text = weka("-t", str(path), "-x", "10", "-s", str(seed))
    cv = text[text.index("Stratified cross-validation"):]
    theirs = float(re.search(r"Correctly Classified Instances\s+\d+\s+([\d.]+)", cv).group(1))
    assert abs(ours - theirs) <= 0.5, (ours, theirs)


def test_a_numeric_split_lands_on_the_training_value_wekas_row_order_picks():
    # Values closer than 1e-6 apart: Weka keeps the first it meets, not the largest.
    assert weka_split_point(np.array([0.833335, 0.8333355, 0.2]), 0.8333358) == 0.833335
    assert weka_split_point(np.array([0.8333355, 0.833335, 0.2]), 0.8333358) == 0.8333355
    assert weka_split_point(np.array([0.1, 0.5, 0.3]), 0.4) == 0.3
    assert weka_split_point(np.array([0.1, 0.5, 0.3]), 0.0) == -math.inf


def test_pessimistic_error_matches_c45s_table():
    # Quinlan (1993), chapter 4: U_25%(0, 6) = 0.206, U_25%(0, 9) = 0.143, U_25%(0, 1) = 0.750.
    assert add_errs(6, 0, 0.25) / 6 == pytest.approx(0.206, abs=5e-4)
    assert add_errs(9, 0, 0.25) / 9 == pytest.approx(0.143, abs=5e-4)
    assert add_errs(1, 0, 0.25) == pytest.approx(0.75)
    assert add_errs(2, 1.6, 0.25) == pytest.approx(0.4)  # the continuity-corrected high end
    assert add_errs(10, 0.5, 0.25) > add_errs(10, 0, 0.25)  # interpolated between 0 and 1


def test_cli_train_prints_tree_predictions_and_accuracy_last(tmp_path):
    train, test = _example("segment-challenge"), _example("segment-test")
    result = semrob_cli("c45", "train", str(train), "--test", str(test), "--predictions")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert lines[0] == "J48 pruned tree" and lines[-1].startswith("accuracy=")
    assert sum(line.startswith("predicted=") for line in lines) == 810
    cv = semrob_cli("c45", "cv", str(_example("iris")), "--folds", "10", "--seed", "1")
    assert cv.returncode == 0 and cv.stdout.strip().splitlines()[-1] == "accuracy=96.00"
    # Without --test the accuracy is on the training data, and the line before says so.
    own = semrob_cli("c45", "train", str(_example("iris"))).stdout.strip().splitlines()
    assert own[-1].startswith("accuracy=") and "on the training data" in own[-2]


@pytest.mark.parametrize("content, message", [
    ("@relation r\n@attribute a {x,y}\n@attribute c {p,q}\n@data\nx,p\nz,q\n", "'z'"),
    ("@relation r\n@attribute a numeric\n@attribute c numeric\n@data\n1,2\n",
     "class attribute 'c' must be nominal"),
    ("@relation r\n@attribute a numeric\n@attribute c {p,q}\n@data\n", "data section is empty"),
    ("@relation r\n@attribute a numeric\n@attribute c {p,q\n@data\n1,p\n", "r.arff"),
    ("@relation r\n@attribute a {x,y}\n@attribute c {p,q}\n@data\nx,?\ny,?\n",
     "r.arff: no instance has a value of the class attribute 'c'"),
])
def test_cli_bad_arff_is_one_line_and_exit_1(tmp_path, content, message):
    path = tmp_path / "r.arff"
    path.write_text(content)
    result = semrob_cli("c45", "train", str(path))
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr


def test_cli_refuses_a_test_value_training_never_declared(tmp_path):
    train = tmp_path / "train.arff"
    test = tmp_path / "test.arff"
    train.write_text("@relation r\n@attribute a {x,y}\n@attribute c {p,q}\n@data\n"
                     + "x,p\ny,q\n" * 5)
    test.write_text("@relation r\n@attribute a {x,y,w}\n@attribute c {p,q}\n@data\nw,p\n")
    result = semrob_cli("c45", "train", str(train), "--test", str(test))
    assert result.returncode == 1 and "value 'w'" in result.stderr
