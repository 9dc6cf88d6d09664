"""semrob's C4.5 against Weka's own J48 (Debian's weka package), on Weka's example sets."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from semrob.datasets.arff import read_arff
from semrob.errors import ValidationError
from semrob.export.j48_text import double_to_string, to_j48_text
from semrob.learn import c45_arff as ca
from semrob.learn.c45 import add_errs, kept_by_scan, weka_quicksort, weka_split_point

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


def _params(options) -> dict:
    """semrob's fit parameters for J48's -U, -C and -M options."""
    params = {"unpruned": "-U" in options}
    if "-C" in options:
        params["confidence"] = float(options[options.index("-C") + 1])
    if "-M" in options:
        params["min_leaf"] = int(options[options.index("-M") + 1])
    return params


def _weka_tree(output: str) -> str:
    return output[output.index("J48 "):output.index("Time taken")].strip()


@pytest.mark.parametrize("name", ["weather.nominal", "contact-lenses", "vote", "soybean",
                                  "breast-cancer", "labor", "iris", "diabetes",
                                  "weather.numeric", "segment-challenge", "glass",
                                  "ionosphere"])
def test_the_tree_is_j48s_tree(weka, name):
    path = _example(name)
    data = ca.table(read_arff(path))
    ours = to_j48_text(ca.fit(data), data.values).strip()
    assert ours == _weka_tree(weka("-t", str(path), "-no-cv"))


@pytest.mark.parametrize("name, options", [("credit-g", ()), ("vote", ("-U",)),
                                           ("breast-cancer", ("-C", "0.1")),
                                           ("diabetes", ("-M", "10")),
                                           ("soybean", ("-C", "0.5", "-M", "1"))])
def test_options_give_j48s_tree_too(weka, name, options):
    path = _example(name)
    data = ca.table(read_arff(path))
    ours = to_j48_text(ca.fit(data, **_params(options)), data.values).strip()
    assert ours == _weka_tree(weka("-t", str(path), "-no-cv", *options))


@pytest.mark.parametrize("rows, header", [
    # Java's Double.valueOf: a type suffix, hexadecimal, trimmed quoted text, NaN (missing).
    (["1d,yes", "2.0f,yes", "0x1.8p1,no", "' 4 ',no", "NaN,yes"], "{yes,no}"),
    # Weka's scan starts from -Double.MAX_VALUE: this split printed through Double.toString
    # (and used to raise OverflowError); values beyond a Java long once scaled print so too.
    (["-Infinity,yes", "-Infinity,yes", "3,no", "4,no"], "{yes,no}"),
    (["1e20,yes", "2e20,yes", "3e20,no", "4e20,no"], "{yes,no}"),
    # StreamTokenizer's escapes in quotes: octal, and the letters Java knows.
    (["1,'\\101'", "2,'\\101'", "3,'\\bx'", "4,'\\bx'"], "{'\\101','\\bx'}"),
])
def test_numbers_and_escapes_read_as_wekas_reader_reads_them(weka, tmp_path, rows, header):
    path = tmp_path / "r.arff"
    path.write_text(f"@relation r\n@attribute a numeric\n@attribute c {header}\n@data\n"
                    + "\n".join(rows) + "\n", encoding="utf-8")
    ours = semrob_cli("c45", "train", str(path), "--test", str(path), "--predictions")
    assert ours.returncode == 0 and ours.stderr == "", ours.stderr
    theirs = weka("-t", str(path), "-T", str(path))
    tree = ours.stdout.split("\n\nNumber of Leaves")[0].strip()
    assert tree == _weka_tree(theirs).split("\n\nNumber of Leaves")[0].strip()
    predictions = [line[len("predicted="):] for line in ours.stdout.splitlines()
                   if line.startswith("predicted=")]
    assert predictions == _weka_predictions(weka("-t", str(path), "-T", str(path), "-p", "0"))


@pytest.mark.parametrize("value", ["inf", "INFINITY", "\u0661", "\uff13", "1_000", "NaNd"])
def test_numbers_weka_refuses_are_refused(tmp_path, value):
    path = tmp_path / "r.arff"
    path.write_text(f"@relation r\n@attribute a numeric\n@attribute c {{y,n}}\n@data\n"
                    f"{value},y\n1,n\n", encoding="utf-8")
    result = semrob_cli("c45", "train", str(path))
    assert result.returncode == 1 and "is not a number" in result.stderr, result.stderr
    path.write_text("@relation r\n@attribute a numeric\n@attribute c {y,n}\n@data\n"
                    "{\u00b2 n}\n1,y\n", encoding="utf-8")
    result = semrob_cli("c45", "train", str(path))
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr


def test_a_tree_deeper_than_pythons_stack_limit_is_grown_as_j48_grows_it(weka, tmp_path):
    # A chain: row k has k ones, then zeros, and the class alternates, so every attribute
    # splits one row off and the unpruned tree is as deep as there are attributes.
    import sys
    width = 120
    path = tmp_path / "chain.arff"
    path.write_text("@relation chain\n" + "".join(f"@attribute a{j} {{0,1}}\n"
                                                  for j in range(width))
                    + "@attribute class {p,q}\n@data\n"
                    + "".join(",".join(["1"] * k + ["0"] * (width - k)) + f",{'pq'[k % 2]}\n"
                              for k in range(width + 1)))
    data = ca.table(read_arff(path))
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(250)  # stands in for a deeper chain under the default 1,000
    try:
        model = ca.fit(data, unpruned=True, min_leaf=1)
        ours = to_j48_text(model, data.values).strip()
        assert (model.predict(data.X) == data.y).all()
    finally:
        sys.setrecursionlimit(limit)
    assert ours == _weka_tree(weka("-t", str(path), "-no-cv", "-U", "-M", "1"))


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
    ours = ca.cross_validate(ca.table(read_arff(path)), 10, seed)
    text = weka("-t", str(path), "-x", "10", "-s", str(seed))
    cv = text[text.index("Stratified cross-validation"):]
    theirs = float(re.search(r"Correctly Classified Instances\s+[\d.]+\s+([\d.]+)", cv).group(1))
    assert abs(ours - theirs) <= 0.5, (ours, theirs)


def test_a_numeric_split_lands_on_the_training_value_wekas_row_order_picks():
    # Values closer than 1e-6 apart: Weka keeps the first it meets, not the largest.
    assert weka_split_point(np.array([0.833335, 0.8333355, 0.2]), 0.8333358) == 0.833335
    assert weka_split_point(np.array([0.8333355, 0.833335, 0.2]), 0.8333358) == 0.8333355
    assert weka_split_point(np.array([0.1, 0.5, 0.3]), 0.4) == 0.3
    # Weka starts from -Double.MAX_VALUE, never from -Infinity.
    assert weka_split_point(np.array([0.1, 0.5, 0.3]), 0.0) == -sys.float_info.max
    assert weka_split_point(np.array([-np.inf, 0.5]), 0.0) == -sys.float_info.max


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


def test_a_test_header_declaring_values_in_another_order_is_read_by_name(tmp_path):
    train = tmp_path / "train.arff"
    train.write_text("@relation r\n@attribute c {a,b,c}\n@attribute class {p,q,r}\n@data\n"
                     "a,p\na,p\nb,q\nb,q\nc,r\nc,r\n")
    for header, rows, expected in (
            ("@attribute c {c,b,a}\n@attribute class {p,q,r}", "a,p\nb,q\nc,r\n", "pqr"),
            ("@attribute c {c}\n@attribute class {r,p}", "c,r\n", "r")):
        test = tmp_path / "test.arff"
        test.write_text(f"@relation r\n{header}\n@data\n{rows}")
        result = semrob_cli("c45", "train", str(train), "--test", str(test), "--predictions")
        assert result.returncode == 0, result.stderr
        lines = result.stdout.strip().splitlines()
        # Coded by position, {c,b,a} tested a as c: predictions r, q, p and 33.33%.
        assert [line[len("predicted="):] for line in lines if line.startswith("predicted=")
                ] == list(expected)
        assert lines[-1] == "accuracy=100.00"
    test.write_text("@relation r\n@attribute c {a,b,c}\n@attribute class {p,q,s}\n@data\n"
                    "a,p\n")
    result = semrob_cli("c45", "train", str(train), "--test", str(test))
    assert result.returncode == 1 and "the class 'class' has value 's'" in result.stderr


# --- found by fuzzing against J48 (6,000 random data sets): each case is one Weka rule ---------
def _arff(attributes: list[str], rows: list[str], classes: str) -> str:
    head = "".join(f"@attribute {a}\n" for a in attributes)
    return (f"@relation fuzz\n\n{head}@attribute class {{{classes}}}\n\n@data\n"
            + "\n".join(rows) + "\n")


def _weka_predictions(output: str) -> list[str]:
    # `-p 0` rows: "inst#  actual  predicted  error  prediction", classes as "k:label".
    return [m.group(1) for m in (re.match(r"\s*\d+\s+\S+\s+\d+:(\S+)", line)
                                 for line in output.splitlines()) if m]


SMOREQ_CASES = {
    # Two training values less than 1e-6 apart: Weka's split point is the first, and the
    # other (above it by 1e-6) still goes left, as the split counted it.
    "recursion": (["a1 numeric"], ["62.73975381522008,c2", "62.740752083734655,c3",
                                   "62.73975466529179,c0"], "c0,c1,c2,c3", ("-C", "0.5", "-M", "1")),
    "structure": (["a1 numeric"], ["-60.268687022483775,c1", "-60.26857281568833,c0",
                                   "-60.270134848974514,c0", "-60.268683466884184,c0",
                                   "-60.26869097029384,c1", "-60.26839968417167,c0",
                                   "-60.268692742380665,c1", "-60.26864630673968,c0",
                                   "-60.26864582774253,c1"], "c0,c1", ("-U",)),
}


@pytest.mark.parametrize("case", sorted(SMOREQ_CASES))
def test_a_value_within_1e6_above_the_split_point_goes_left_as_in_j48(weka, tmp_path, case):
    attributes, rows, classes, options = SMOREQ_CASES[case]
    path = tmp_path / "train.arff"
    path.write_text(_arff(attributes, rows, classes))
    data = ca.table(read_arff(path))
    ours = to_j48_text(ca.fit(data, **_params(options)), data.values).strip()
    assert ours == _weka_tree(weka("-t", str(path), "-no-cv", *options))


def test_printed_predictions_are_classify_instance_s_and_the_accuracy_evaluation_s(weka, tmp_path):
    # A missing value splits the weight 0.6/0.4 and the two classes tie, but for the last bit:
    # J48's classifyInstance (which `-p` prints) keeps the first within 1e-6, while Weka's
    # Evaluation scores the strictly larger. semrob prints and scores as Weka does.
    train, test = tmp_path / "train.arff", tmp_path / "test.arff"
    train.write_text(_arff(["a7 {v0,v1,v2,v3,v4}"], ["v1,c0", "v3,c1", "v1,c0", "v1,c2", "v3,c2"],
                           "c0,c1,c2,c3"))
    test.write_text(_arff(["a7 {v0,v1,v2,v3,v4}"], ["?,c0"], "c0,c1,c2,c3"))
    theirs = _weka_predictions(weka("-t", str(train), "-T", str(test), "-U", "-p", "0"))
    evaluation = weka("-t", str(train), "-T", str(test), "-U")
    on_test = evaluation[evaluation.index("Error on test data"):]
    correct = float(re.search(r"Correctly Classified Instances\s+[\d.]+\s+([\d.]+)", on_test).group(1))
    result = semrob_cli("c45", "train", str(train), "--test", str(test), "-U", "--predictions")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert [line.split("=", 1)[1] for line in lines if line.startswith("predicted=")] == theirs
    assert theirs == ["c0"] and lines[-1] == f"accuracy={correct:.2f}" == "accuracy=0.00"
    data, target = ca.table(read_arff(train)), ca.table(read_arff(test))
    assert [data.classes[p] for p in ca.fit(data, unpruned=True).predict(target.X)] == theirs


def test_a_test_file_without_class_values_is_classified_as_weka_does(weka, tmp_path):
    train, test = tmp_path / "train.arff", tmp_path / "unlabelled.arff"
    train.write_text(_arff(["a numeric", "b {x,y}"],
                           [f"{i % 7},{'xy'[i % 2]},{'pq'[(i % 7 > 3) ^ (i % 2)]}" for i in range(40)],
                           "p,q"))
    test.write_text(_arff(["a numeric", "b {x,y}"], ["1,x,?", "5,y,?", "?,x,?", "6,?,?"], "p,q"))
    theirs = _weka_predictions(weka("-t", str(train), "-T", str(test), "-p", "0"))
    result = semrob_cli("c45", "train", str(train), "--test", str(test), "--predictions")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert [line.split("=", 1)[1] for line in lines if line.startswith("predicted=")] == theirs
    assert len(theirs) == 4 and lines[-1] == "accuracy=nan" and "no accuracy" in lines[-2]


def _random_relation(rng: np.random.Generator, n: int) -> tuple[list[str], list[str], str]:
    """Attributes, rows and classes of a random relation: nominal and numeric attributes (ties,
    near-ties, missing values), a class that depends on the first two, and label noise."""
    kinds = rng.choice(["nominal", "integer", "real", "near"], size=int(rng.integers(1, 6)))
    columns, attributes = [], []
    for j, kind in enumerate(kinds):
        if kind == "nominal":
            k = int(rng.integers(2, 6))
            col = [f"v{v}" for v in rng.integers(0, k, n)]
            attributes.append(f"a{j} {{{','.join(f'v{v}' for v in range(k))}}}")
        else:
            values = {"integer": lambda: rng.integers(-3, 8, n).astype(float),
                      "real": lambda: rng.normal(0, 10, n),
                      "near": lambda: 5 + rng.normal(0, 1e-6, n)}[kind]()
            col = [repr(float(v)) for v in values]
            attributes.append(f"a{j} numeric")
        missing = rng.random(n) < rng.choice([0.0, 0.05, 0.2])
        columns.append(["?" if m else v for v, m in zip(col, missing)])
    n_classes = int(rng.integers(2, 5))
    rule: dict[tuple[str, ...], int] = {}
    labels = []
    for i in range(n):
        key = tuple(c[i] for c in columns[:2])
        if key not in rule:
            rule[key] = int(rng.integers(0, n_classes))
        noisy = rng.random() < 0.15
        labels.append(f"c{int(rng.integers(0, n_classes)) if noisy else rule[key]}")
    rows = [",".join([*(c[i] for c in columns), labels[i]]) for i in range(n)]
    return attributes, rows, ",".join(f"c{c}" for c in range(n_classes))


@pytest.mark.parametrize("seed", range(8))
def test_random_relations_give_j48_s_tree_and_predictions(weka, tmp_path, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(8, 400))
    attributes, rows, classes = _random_relation(rng, n + 60)
    train, test = tmp_path / "train.arff", tmp_path / "test.arff"
    train.write_text(_arff(attributes, rows[:n], classes))
    test.write_text(_arff(attributes, rows[n:], classes))
    options = [(), ("-U",), ("-C", "0.1", "-M", "5")][seed % 3]
    data = ca.table(read_arff(train))
    model = ca.fit(data, **_params(options))
    # Weights summed in Weka's order: the leaf weights print as J48's, to the last digit.
    assert to_j48_text(model, data.values).strip() == _weka_tree(weka("-t", str(train), "-no-cv",
                                                                 *options))
    target = ca.table(read_arff(test), labelled=False)
    theirs = _weka_predictions(weka("-t", str(train), "-T", str(test), "-p", "0", *options))
    assert [data.classes[p] for p in model.predict(target.X)] == theirs


def _big_values(rng: np.random.Generator, n: int) -> list[float]:
    """Values past a Java long once scaled by 10^6, of the kinds where JDK 17's Double.toString
    is not repr: integers from 2^53, halves and quarters past 2^43, short decimals, powers of 2."""
    kinds = [lambda: float(int(rng.integers(2 ** 56, 2 ** 63 - 2 ** 20))),
             lambda: float(int(rng.integers(2 ** 53, 2 ** 56))),
             lambda: float(rng.integers(2 ** 43, 2 ** 52)) + float(rng.choice([0.25, 0.5, 0.75])),
             lambda: float(f"{round(float(rng.uniform(1, 10)), int(rng.integers(0, 4)))!r}"
                           f"e{int(rng.integers(19, 25))}"),
             lambda: 2.0 ** int(rng.integers(44, 120))]
    values: set[float] = set()
    while len(values) < n:
        values.add(kinds[int(rng.integers(len(kinds)))]())
    return sorted(values)


@pytest.mark.parametrize("seed", range(4))
def test_split_points_past_a_java_long_print_as_j48_prints_them(weka, tmp_path, seed):
    # Eight classes in blocks of six along x: seven split points, each a training value.
    rng = np.random.default_rng(seed)
    rows = [f"{v!r},c{i // 6}" for i, v in enumerate(_big_values(rng, 48))]
    rng.shuffle(rows)
    path = tmp_path / "big.arff"
    path.write_text(_arff(["x numeric"], rows, ",".join(f"c{c}" for c in range(8))))
    data = ca.table(read_arff(path))
    theirs = _weka_tree(weka("-t", str(path), "-no-cv", "-U"))
    assert theirs.count(" <= ") == 7
    assert to_j48_text(ca.fit(data, unpruned=True), data.values).strip() == theirs


def _weka_cv_percent(output: str) -> float:
    cv = output[output.index("Stratified cross-validation"):]
    return float(re.search(r"Correctly Classified Instances\s+[\d.]+\s+([\d.]+)", cv).group(1))


def test_each_fold_trains_on_the_rows_in_weka_s_order(weka, tmp_path):
    # The two c0 values lie 6e-7 apart: J48's split point is the first it meets, so training
    # on the rows in file order (not trainCV's shuffled order) moves the split and a test row.
    path = tmp_path / "cv.arff"
    path.write_text(_arff(["a0 numeric"], [
        "7.578860692652905e-05,c1", "-4.935678782006686e-05,c1", "6.945354426982909e-05,c1",
        "0.00011248851867165346,c1", "6.305580667536579e-05,c1", "-6.570688734390026e-05,c0",
        "-6.630957191839996e-05,c0", "-6.490879870881787e-05,c0"], "c0,c1"))
    theirs = _weka_cv_percent(weka("-t", str(path), "-x", "8", "-s", "75", "-C", "0.1"))
    ours = ca.cross_validate(ca.table(read_arff(path)), 8, 75, confidence=0.1)
    assert f"{ours:.2f}" == f"{theirs:.2f}" == "87.50"


def test_a_fold_with_no_class_value_to_learn_from_classifies_nothing(weka, tmp_path):
    path = tmp_path / "cv.arff"
    path.write_text(_arff(["a3 numeric"], ["67.42632200771388,c0", "69.2371964424849,?"],
                          "c0,c1,c2,c3"))
    theirs = _weka_cv_percent(weka("-t", str(path), "-x", "2", "-s", "38", "-U"))
    result = semrob_cli("c45", "cv", str(path), "--folds", "2", "--seed", "38", "-U")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == f"accuracy={theirs:.2f}" == "accuracy=0.00"


@pytest.mark.parametrize("seed", range(6))
def test_random_relations_cross_validate_as_j48_does(weka, tmp_path, seed):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(10, 300))
    attributes, rows, classes = _random_relation(rng, n)
    path = tmp_path / "cv.arff"
    path.write_text(_arff(attributes, rows, classes))
    folds, weka_seed = int(rng.integers(2, 11)), int(rng.integers(0, 100))
    theirs = _weka_cv_percent(weka("-t", str(path), "-x", str(folds), "-s", str(weka_seed)))
    ours = ca.cross_validate(ca.table(read_arff(path)), folds, weka_seed)
    assert f"{ours:.2f}" == f"{theirs:.2f}"


# --- instance weights ({w} after a row), as J48 and Weka's Evaluation weigh them ---------------
def _weighted(rng: np.random.Generator, rows: list[str]) -> list[str]:
    """The rows with random instance weights (whole, fractional or 0) on about 90% of them."""
    draw = [lambda: float(rng.integers(0, 4)), lambda: float(rng.uniform(0, 3)),
            lambda: float(rng.choice([0.25, 0.5, 1, 2])),
            lambda: float(rng.exponential(1.0)) if rng.random() < 0.9 else 0.0][
        int(rng.integers(0, 4))]
    return [row + (f",{{{draw()!r}}}" if rng.random() < 0.9 else "") for row in rows]


def _weka_test_percent(output: str) -> float:
    on_test = output[output.index("Error on test data"):]
    return float(re.search(r"Correctly Classified Instances\s+[\d.]+\s+([\d.]+)",
                           on_test).group(1))


# 112, 341 and 783 printed a leaf weight 0.01 apart and 468 scored a last-bit tie the other
# way, while semrob summed weights in its own order.
@pytest.mark.parametrize("seed", [*range(6), 112, 341, 468, 783])
def test_weighted_relations_give_j48_s_tree_predictions_and_weighted_accuracy(weka, tmp_path,
                                                                              seed):
    rng = np.random.default_rng(2000 + seed)
    n = int(rng.integers(8, 300))
    attributes, rows, classes = _random_relation(rng, n + 60)
    rows = _weighted(rng, rows)
    train, test = tmp_path / "train.arff", tmp_path / "test.arff"
    train.write_text(_arff(attributes, rows[:n], classes))
    test.write_text(_arff(attributes, rows[n:], classes))
    options = [(), ("-U",), ("-C", "0.1", "-M", "5"), ("-M", "1")][seed % 4]
    data = ca.table(read_arff(train))
    assert not (data.weights == 1).all()
    model = ca.fit(data, **_params(options))
    evaluation = weka("-t", str(train), "-T", str(test), *options)
    assert to_j48_text(model, data.values).strip() == _weka_tree(evaluation)
    target = ca.aligned(data, ca.table(read_arff(test), labelled=False))
    theirs = _weka_predictions(weka("-t", str(train), "-T", str(test), "-p", "0", *options))
    assert [data.classes[p] for p in model.predict(target.X)] == theirs
    ours = ca.percent_correct(target, model.predict_proba(target.X))
    assert abs(ours - _weka_test_percent(evaluation)) <= 0.00005  # Weka prints 4 places
    folds, weka_seed = int(rng.integers(2, 11)), int(rng.integers(0, 100))
    cv = _weka_cv_percent(weka("-t", str(train), "-x", str(folds), "-s", str(weka_seed),
                               *options))
    assert abs(ca.cross_validate(data, folds, weka_seed, **_params(options)) - cv) <= 0.00005


def test_weka_quicksort_puts_equal_keys_where_weka_does():
    # Weka 3.6.14's Utils.sortWithNoMissingValues on these keys (run through Java): not stable,
    # and J48 sums a node's weights in this order.
    keys = np.array([3, 1, 2, 1, 3, 0, 2, 1, 1, 0, 3, 2, 1], dtype=float)
    assert weka_quicksort(keys).tolist() == [5, 9, 8, 12, 3, 1, 7, 6, 2, 11, 4, 10, 0]
    assert weka_quicksort(np.array([])).tolist() == []
    assert weka_quicksort(np.array([2.0])).tolist() == [0]


def test_weka_quicksort_orders_missing_and_infinite_keys_as_weka_does():
    # 60 keys in 11 values, with -1.5, Double.MAX_VALUE (J48's key for a missing value) and
    # +Infinity tied in groups; the order Weka 3.6.14 gives them, recorded through Java.
    values = [float((i * 37) % 11) for i in range(45)] + [sys.float_info.max] * 9 + [
        np.inf] * 2 + [-1.5] * 4
    keys = np.array([values[(i * 17) % 60] for i in range(60)])
    assert weka_quicksort(keys).tolist() == [
        7, 21, 14, 28, 52, 43, 26, 9, 0, 39, 22, 48, 5, 18, 27, 44, 1, 40, 23, 6, 57, 2, 19, 36,
        53, 58, 41, 15, 32, 11, 20, 37, 54, 50, 59, 33, 16, 29, 12, 46, 55, 34, 8, 25, 51, 4, 13,
        47, 30, 31, 56, 3, 38, 17, 10, 24, 45, 49, 42, 35]


def test_wekas_quicksort_runs_where_numba_has_no_folder_to_cache_in():
    # A read-only install with no home: numba finds no cache folder and refuses cache=True at
    # import; the sort compiles for the process instead (numba's locators emptied to get there).
    code = ("import numba.core.caching as c; c.CacheImpl._locator_classes = []\n"
            "import numpy as np\nfrom semrob.learn import _c45_compiled\n"
            "order = np.arange(13)\n_c45_compiled.weka_quicksort_in_place(np.array("
            "[3, 1, 2, 1, 3, 0, 2, 1, 1, 0, 3, 2, 1.0]), order)\nprint(order.tolist())")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[5, 9, 8, 12, 3, 1, 7, 6, 2, 11, 4, 10, 0]"


def test_the_loops_give_the_same_numbers_interpreted_and_compiled():
    # One source (_c45_loops), run by the interpreter on small nodes and compiled by numba on
    # large ones: the same floating-point operations, so the same bits.
    from semrob.learn import _c45_compiled, _c45_loops
    rng = np.random.default_rng(45)
    for _ in range(300):
        n, n_classes = int(rng.integers(2, 400)), int(rng.integers(2, 6))
        values = np.sort(np.round(rng.normal(0, 1, n), int(rng.integers(0, 3))))
        classes = rng.integers(0, n_classes, n)
        weights = rng.choice([1.0, 0.5, 1 / 3, 2.75, 1e-7], n) * rng.random(n)
        per_class = np.bincount(classes, weights=weights, minlength=n_classes)
        known = float(np.cumsum(weights)[-1])
        args = (float(known * (1 + rng.random())), float(rng.random() * 2),
                float(rng.choice([0.1, 2.0, 25.0])))
        compiled = _c45_compiled.numeric_split_scan(values, classes, weights, per_class, known,
                                                    *args)
        interpreted = _c45_loops.numeric_split_scan(values.tolist(), classes.tolist(),
                                                    weights.tolist(), per_class.tolist(), known,
                                                    *args)
        assert (compiled[0], float(compiled[1]).hex(), compiled[2]) == (
            interpreted[0], float(interpreted[1]).hex(), interpreted[2])
        keys = np.round(rng.normal(0, 1, n), int(rng.integers(0, 2)))
        order, index = np.arange(n), list(range(n))
        _c45_compiled.weka_quicksort_in_place(keys.copy(), order)
        _c45_loops.weka_quicksort_in_place(keys.tolist(), index)
        assert order.tolist() == index


def test_a_tree_is_the_same_whichever_loops_grow_it(monkeypatch, tmp_path):
    from semrob.learn import c45
    rng = np.random.default_rng(7)
    rows = [",".join("?" if rng.random() < 0.2 else f"{rng.normal():.1f}" for _ in range(3))
            + f",{'ab'[int(rng.integers(0, 2))]},{{{rng.choice([0.5, 1, 2.25])}}}"
            for _ in range(600)]
    path = tmp_path / "mixed.arff"
    path.write_text(_arff(["x numeric", "y numeric", "z numeric"], rows, "a,b"))
    data = ca.table(read_arff(path))
    grown = {}
    for name, start in (("interpreted", 10 ** 9), ("compiled", 0)):
        monkeypatch.setattr(c45, "COMPILED_FROM", start)
        monkeypatch.setattr(c45, "_compiled_loops", None)
        model = ca.fit(data)
        grown[name] = (to_j48_text(model, data.values),
                       [float(p).hex() for p in model.predict_proba(data.X).ravel()])
    assert grown["interpreted"] == grown["compiled"]
    assert grown["interpreted"][0].count(":") > 3  # a tree with splits, not one leaf


def test_wekas_running_best_scan_keeps_only_a_value_more_than_eps_above():
    # Utils.gr from the start value: 0.5000005 is not kept over 0.5; 0.5000012 is.
    assert kept_by_scan(np.array([0.5, 0.5000005, 0.5000012]), 0.0) == 2
    assert kept_by_scan(np.array([0.5, 0.5000005, 0.3]), 0.0) == 0
    assert kept_by_scan(np.array([1e-7, 0.0]), 0.0) == -1
    assert kept_by_scan(np.array([]), 0.0) == -1
    # A lower value after a higher one is never kept, whatever came between.
    assert kept_by_scan(np.array([0.2, 0.9, 0.4, 0.95]), 0.0) == 3
    # A NaN (a gain from weights past Double.MAX_VALUE) is passed over, as the scan does.
    assert kept_by_scan(np.array([5e-7, 1.0000005, np.nan, 0.0, np.inf]), 0.0) == 4
    assert kept_by_scan(np.array([np.nan, 0.5]), 0.0) == 1
    assert kept_by_scan(np.array([np.nan]), 0.0) == -1


def test_weka_quicksort_refuses_nan_keys():
    with pytest.raises(ValidationError, match="sorts no NaN"):
        weka_quicksort(np.array([1.0, np.nan, 1.0]))


def test_infinity_sorted_after_a_missing_value_drops_out_as_in_j48(weka, tmp_path):
    # Weka sorts a missing value as Double.MAX_VALUE and reads up to the first one: +Infinity,
    # sorted after it, is neither known nor missing, so its weight leaves the split's counts.
    path = tmp_path / "both.arff"
    path.write_text(_arff(["a numeric"], ["1,yes", "8,no", "Infinity,no", "1,yes", "9,no",
                                          "?,yes"], "yes,no"))
    data = ca.table(read_arff(path))
    ours = to_j48_text(ca.fit(data), data.values).strip()
    assert ours == _weka_tree(weka("-t", str(path), "-no-cv"))
    assert "a <= 1: yes (2.5)\na > 1: no (2.5/0.5)" in ours


def test_cli_weighs_the_tree_and_both_accuracies_as_weka_does(weka, tmp_path):
    path = tmp_path / "weighted.arff"
    path.write_text(_arff(["a {x,y}", "b numeric"],
                          ["x,1,p,{3}", "y,2,q,{0.5}", "x,3,q", "y,4,p,{2}", "{0 y, 1 5, 2 q},{4}",
                           "x,6,p", "y,7,q", "x,8,p"], "p,q"))
    evaluation = weka("-t", str(path), "-M", "1", "-x", "3")
    train = semrob_cli("c45", "train", str(path), "-M", "1")
    assert train.returncode == 0, train.stderr
    lines = train.stdout.strip().splitlines()
    assert "\n".join(lines[:-2]).strip() == _weka_tree(evaluation)
    assert "b <= 4: p (2.5/0.5)" in train.stdout  # the weights, not the row counts
    on_training = evaluation[evaluation.index("Error on training data"):]
    weka_training = float(re.search(r"Correctly Classified Instances\s+[\d.]+\s+([\d.]+)",
                                    on_training).group(1))
    assert lines[-1] == "accuracy=88.89" == f"accuracy={weka_training:.2f}"
    cv = semrob_cli("c45", "cv", str(path), "-M", "1", "--folds", "3")
    assert cv.returncode == 0, cv.stderr
    assert cv.stdout.strip().splitlines() == [
        "folds=3 seed=1 rows=8 weight=13.5", f"accuracy={_weka_cv_percent(evaluation):.2f}"]
    assert cv.stdout.strip().endswith("accuracy=44.44")


def test_the_accuracy_is_weka_s_pct_correct_to_the_last_bit(weka, tmp_path):
    # 23 right of 640: Weka's 100 * 23 / 640 is 3.59375 exactly and prints 3.5938, where
    # 100 * (23 / 640) is 3.5937499999999996 and would print 3.5937.
    train, test = tmp_path / "train.arff", tmp_path / "test.arff"
    train.write_text(_arff(["x numeric"], ["0,a", "1,a", "10,b", "11,b"], "a,b"))
    test.write_text(_arff(["x numeric"], ["0,a"] * 23 + ["0,b"] * 617, "a,b"))
    data = ca.table(read_arff(train))
    target = ca.aligned(data, ca.table(read_arff(test)))
    ours = ca.percent_correct(target, ca.fit(data, min_leaf=1).predict_proba(target.X))
    evaluation = weka("-t", str(train), "-T", str(test), "-M", "1")
    assert ours == 3.59375
    assert double_to_string(ours, 4) == "3.5938" == f"{_weka_test_percent(evaluation):.4f}"


def test_leaf_weights_print_as_java_prints_them(weka, tmp_path):
    # From 10^7 on Java's Double.toString writes 1.0000003E7; past a Java long, Math.round in
    # Weka's roundDouble stops at Long.MAX_VALUE.
    for rows, leaf in [(["1,a,{1e7}", "2,a", "3,b", "4,b"], ": a (1.0000003E7/2.0)"),
                       (["1,a,{1e17}", "2,b"], ": a (9.223372036854776E16)")]:
        path = tmp_path / "big.arff"
        path.write_text(_arff(["x numeric"], rows, "a,b"))
        data = ca.table(read_arff(path))
        ours = to_j48_text(ca.fit(data), data.values).strip()
        assert ours == _weka_tree(weka("-t", str(path), "-no-cv")) and leaf in ours


def test_weights_whose_sum_overflows_give_j48s_tree_and_one_clear_line(weka, tmp_path):
    # Two weights of 1e308 sum to Infinity, as in Java: J48 prints Math.round's Long.MAX_VALUE
    # for the leaf, and no accuracy can be had; nothing is printed but that.
    path = tmp_path / "huge.arff"
    path.write_text(_arff(["x numeric"], ["1,a,{1e308}", "2,a,{1e308}", "3,b,{1}"], "a,b"))
    data = ca.table(read_arff(path))
    ours = to_j48_text(ca.fit(data), data.values).strip()
    assert ours == _weka_tree(weka("-t", str(path), "-no-cv"))
    assert ": a (9.223372036854776E16)" in ours
    result = semrob_cli("c45", "train", str(path))
    assert result.returncode == 0 and result.stderr == "", result.stderr
    # Weka's Evaluation: every probability is NaN, so no row is classified (0 %).
    assert result.stdout.strip().splitlines()[-2:] == [
        "(the training weights sum to more than a float holds: the class probabilities are "
        "NaN, and such rows are unclassified, as in Weka)", "accuracy=0.00"]
    cv = semrob_cli("c45", "cv", str(path), "--folds", "2")
    assert cv.returncode == 0 and cv.stderr == "" and "weight=inf" in cv.stdout, cv.stderr


def test_whole_weights_past_2_to_the_53_are_summed_in_weka_s_order(weka, tmp_path):
    train, test = tmp_path / "train.arff", tmp_path / "test.arff"
    train.write_text(_arff(["x numeric"], ["2,a", "3,a", "1,a,{9007199254740992}", "1,b", "10,b",
                                           "11,b", "12,b"], "a,b"))
    test.write_text(_arff(["x numeric"], ["1,a"], "a,b"))
    data = ca.table(read_arff(train))
    ours = to_j48_text(ca.fit(data, min_leaf=1), data.values).strip()
    assert ours == _weka_tree(weka("-t", str(train), "-no-cv", "-M", "1"))
    assert "(9.007199254740996E15/2.0)" in ours


def test_a_unary_class_is_refused_as_j48_refuses_it(tmp_path):
    path = tmp_path / "unary.arff"
    path.write_text(_arff(["x numeric"], ["1,a", "2,a", "3,a"], "a"))
    result = semrob_cli("c45", "train", str(path))
    assert result.returncode == 1 and result.stderr.count("\n") == 1
    assert "declares one value" in result.stderr and "unary class" in result.stderr


def test_rows_of_weight_0_leave_no_accuracy_but_are_still_classified(tmp_path):
    train, test = tmp_path / "train.arff", tmp_path / "test.arff"
    train.write_text(_arff(["a {x,y}"], ["x,p", "x,p", "y,q", "y,q"], "p,q"))
    test.write_text(_arff(["a {x,y}"], ["x,p,{0}", "y,p,{0}"], "p,q"))
    result = semrob_cli("c45", "train", str(train), "--test", str(test), "--predictions")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert lines[-4:] == [
        "predicted=p", "predicted=q",
        "(every test row with a class value has weight 0: there is no accuracy)", "accuracy=nan"]


def test_a_hex_number_past_double_max_reads_as_infinity_as_in_java(weka, tmp_path):
    path = tmp_path / "hex.arff"
    path.write_text(_arff(["a numeric"], ["0x1p1024,c0", "-0x1.fffffffffffff8p1023,c1", "1,c1"],
                          "c0,c1"))
    data = ca.table(read_arff(path))
    assert list(data.X[:, 0]) == [np.inf, -np.inf, 1.0]
    assert (to_j48_text(ca.fit(data), data.values).strip()
            == _weka_tree(weka("-t", str(path), "-no-cv")))


def test_rows_whose_probabilities_are_nan_are_unclassified_as_in_weka(weka, tmp_path):
    # Two weights of 1e308 sum to infinity: every leaf probability is NaN. Weka's Evaluation
    # takes a class only for a probability above 0, so each row counts wrong; semrob took
    # the first class and scored 60%.
    train, test = tmp_path / "train.arff", tmp_path / "test.arff"
    train.write_text(_arff(["a numeric"], ["1,c0,{1e308}", "2,c0,{1e308}", "3,c1", "4,c1",
                                           "5,c1", "6,c1"], "c0,c1"))
    test.write_text(_arff(["a numeric"], ["1,c0", "2,c1", "3,c0", "4,c1", "5,c0"], "c0,c1"))
    theirs = _weka_test_percent(weka("-t", str(train), "-T", str(test)))
    result = semrob_cli("c45", "train", str(train), "--test", str(test))
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == f"accuracy={theirs:.2f}" == "accuracy=0.00"
