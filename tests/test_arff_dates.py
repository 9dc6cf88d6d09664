"""ARFF date attributes as Weka 3.6 reads them (java.text.SimpleDateFormat, non-lenient), and
C4.5 learning on them as J48 does: split points are milliseconds since the epoch.

Java runs with ``-Duser.timezone=UTC`` (semrob reads a date without a zone as UTC, Weka in the
JVM's zone) and an English locale (month and day names), so every comparison is well defined.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from semrob.datasets.arff import (ArffData, Attribute, format_arff, parse_arff, read_arff,
                                  to_arrays)
from semrob.datasets.java_dates import format_date, parse_date
from semrob.errors import DatasetError, ValidationError
from semrob.export.j48_text import to_j48_text
from semrob.learn import c45_arff as ca

from conftest import one_error_line, semrob_cli
from test_c45 import _params, _weka_cv_percent, _weka_predictions, _weka_tree

WEKA_JAR = Path("/usr/share/java/weka.jar")
JAVA_UTC = ["-Duser.timezone=UTC", "-Duser.language=en", "-Duser.country=US"]
DEFAULT = "yyyy-MM-dd'T'HH:mm:ss"


@pytest.fixture(scope="module")
def java():
    """Run a Weka class in a JVM whose default zone is UTC: (stdout, stderr, exit code)."""
    if not WEKA_JAR.is_file() or shutil.which("java") is None:
        pytest.fail("Weka is not installed: apt-get install weka (setup.sh installs it)")

    def run(cls: str, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["java", *JAVA_UTC, "-cp", str(WEKA_JAR), cls, *args],
                              capture_output=True, text=True, timeout=300)
    return run


@pytest.fixture(scope="module")
def weka(java):
    """J48 in that JVM: its standard output."""
    def run(*args: str) -> str:
        out = java("weka.classifiers.trees.J48", *args)
        assert out.returncode == 0, out.stderr
        return out.stdout
    return run


def _relation(attributes: list[str], rows: list[str]) -> str:
    return ("@relation dates\n" + "".join(f"@attribute {a}\n" for a in attributes) + "@data\n"
            + "".join(f"{row}\n" for row in rows))


def _quoted(text: str) -> str:
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"


# --- Java's values, found by running SimpleDateFormat as Weka sets it up -------------------------
# (pattern, text, milliseconds or None where Java refuses the text)
JAVA_SAYS = [
    (None, "2020-01-01T00:00:00", 1577836800000),
    (None, "2020-01-01T00:00:00Z junk", 1577836800000),  # text after the pattern is ignored
    (None, "2020- 1-1T0:0:0", 1577836800000),  # spaces before a number; any width
    (None, "2020-01-01T00:00:1E1", 1577836810000),  # DecimalFormat reads an exponent
    (None, "2020-01-01T-0:NaN:00", 1577836800000),  # -0 and NaN are 0 to Number.intValue
    (None, "\uff12\uff10\uff12\uff10-01-01T00:00:00", 1577836800000),  # fullwidth digits
    (None, "4294967297-01-01T00:00:00", -62135769600000),  # an int's wrap-around: year 1
    (None, "1582-10-04T00:00:00", -12219379200000),  # Julian, the day before the cutover
    (None, "1582-10-15T00:00:00", -12219292800000),  # Gregorian, the first day
    (None, "1500-02-29T00:00:00", -14825894400000),  # a Julian leap day
    (None, "2020-13-01T00:00:00", None),  # non-lenient: months 1-12
    (None, "2020-02-30T00:00:00", None),
    (None, "1900-02-29T00:00:00", None),
    (None, "1582-10-10T00:00:00", None),  # the ten days that never were
    (None, "0000-01-01T00:00:00", None),
    (None, "2020-01-01T24:00:00", None),
    (None, "2020-01-01T00:00:60", None),
    (None, "2020-01-01T00:00", None),  # the seconds are not optional
    (None, "2020-01-01", None),
    (None, "+2020-01-01T00:00:00", None),
    ("yyyyMMdd", "20200102", 1577923200000),
    ("yyyyMMdd", "2020012", 1577923200000),  # the last field of a run takes what is left
    ("HHmm", "123", 43380000),
    ("dd MMM yyyy", "01 jan 2020", 1577836800000),
    ("dd MMM yyyy", "01 SEPTEMBER 2020", 1598918400000),
    ("dd MMM yyyy", "01 Sept 2020", None),
    ("dd MMM yyyy", "01  Jan 2020", None),  # no space is skipped before a name
    ("EEE, dd MMM yyyy", "Wed, 01 Jan 2020", 1577836800000),
    ("EEE, dd MMM yyyy", "Thu, 01 Jan 2020", None),  # the weekday must agree
    ("yyyy-MM-dd hh:mm a", "2020-01-01 12:00 AM", 1577836800000),
    ("yyyy-MM-dd hh:mm a", "2020-01-01 12:00 pm", 1577880000000),
    ("yyyy-MM-dd hh:mm a", "2020-01-01 00:00 PM", None),  # h is 1-12
    ("yyyy-MM-dd HH:mm a", "2020-01-01 13:00 AM", None),  # H and a must agree
    ("yyyy-MM-dd kk:mm", "2020-01-01 24:00", 1577836800000),
    ("HH:mm:ss.SSS", "00:00:01.5", 1005),  # S counts milliseconds
    ("HH:mm:ss.SSS", "00:00:01.1000", None),
    ("dd/MM/yy", "01/01/20", 1577836800000),
    ("dd/MM/yy", "01/01/020", -61536240000000),  # three digits: the year 20
    ("yyyy-MM-dd HH:mm Z", "2020-01-01 00:00 +0100", 1577833200000),
    ("yyyy-MM-dd HH:mm Z", "2020-01-01 00:00 -0530", 1577856600000),
    ("yyyy-MM-dd HH:mm Z", "2020-01-01 00:00 GMT+1:00", 1577833200000),
    ("yyyy-MM-dd HH:mm Z", "2020-01-01 00:00 utc", 1577836800000),
    ("yyyy-MM-dd HH:mm Z", "2020-01-01 00:00 +01:00", None),
    ("yyyy-MM-dd HH:mm Z", "2020-01-01 00:00 +2300", None),  # offsets run -13h..+14h
    ("yyyy-MM-dd HH:mm Z", "2020-01-01 00:00 Z", None),
    ("yyyy-MM-dd HH:mm X", "2020-01-01 00:00 Z", 1577836800000),
    ("yyyy-MM-dd HH:mm X", "2020-01-01 00:00 +01", 1577833200000),
    ("yyyy-MM-dd HH:mm XXX", "2020-01-01 00:00 +01:30", 1577831400000),
    ("yyyy-MM-dd HH:mm XXX", "2020-01-01 00:00 +0130", None),
    ("yyyy''MM", "2020'01", 1577836800000),
    ("yyyy 'at' HH", "2020 at 03", 1577847600000),
    ("yyyy 'at' HH", "2020 AT 03", None),
]


@pytest.mark.parametrize("pattern, text, expected", JAVA_SAYS)
def test_a_date_reads_as_javas_simpledateformat_reads_it(pattern, text, expected):
    header = "date" if pattern is None else f"date {_quoted(pattern)}"
    content = _relation([f"d {header}"], [_quoted(text)])
    if expected is None:
        with pytest.raises(DatasetError) as error:
            parse_arff(content, name="f.arff")
        message = str(error.value)
        assert error.value.where == "f.arff:4:d" and "is not a date of the pattern" in message
        assert "\n" not in message
    else:
        assert parse_arff(content, name="f.arff").rows == [[float(expected)]]


def test_java_says_what_this_table_says(java, tmp_path):
    # The table above, checked against Weka's own reader: accepted values through one file
    # (AddExpression copies a date into a numeric attribute), refused ones one file each.
    by_pattern: dict[str | None, list[tuple[str, int]]] = {}
    for pattern, text, expected in JAVA_SAYS:
        header = "date" if pattern is None else f"date {_quoted(pattern)}"
        if expected is None:
            path = tmp_path / "refused.arff"
            path.write_text(_relation([f"a1 {header}"], [_quoted(text)]), encoding="utf-8")
            out = java("weka.filters.unsupervised.attribute.AddExpression", "-E", "a1", "-N",
                       "ms", "-i", str(path))
            assert "unparseable date" in out.stderr, (pattern, text)
            with pytest.raises(DatasetError, match="is not a date of the pattern"):
                read_arff(path)
        else:
            by_pattern.setdefault(pattern, []).append((text, expected))
    for pattern, cases in by_pattern.items():
        header = "date" if pattern is None else f"date {_quoted(pattern)}"
        path = tmp_path / "accepted.arff"
        path.write_text(_relation([f"a1 {header}"], [_quoted(t) for t, _ in cases]),
                        encoding="utf-8")
        out = java("weka.filters.unsupervised.attribute.AddExpression", "-E", "a1", "-N", "ms",
                   "-i", str(path))
        assert out.returncode == 0 and "Exception" not in out.stderr, out.stderr
        rows = out.stdout[out.stdout.index("@data"):].splitlines()[1:]
        assert [int(float(r.rsplit(",", 1)[1])) for r in rows if r] == [e for _, e in cases]
        assert read_arff(path).column("a1") == [float(e) for _, e in cases]


@pytest.mark.parametrize("pattern", [None, "dd MMM yyyy HH:mm:ss.SSS Z", "EEE, d MMMM yyyy h:mm a",
                                     "yyyyMMddHHmmss", "yyyy-MM-dd'T'HH:mm:ssXXX", "dd/MM/yy kk:mm",
                                     "yyyy.MM.dd 'at' K a"])
def test_the_writer_writes_dates_as_weka_writes_them(java, tmp_path, pattern):
    # Weka reads the file and writes it back: its text of each date is semrob's.
    rng = np.random.default_rng(5)
    values = [int(v) for v in rng.integers(-62135769600000, 253402300799999, 40)]
    if pattern == "dd/MM/yy kk:mm":  # two-digit years lie within a century of today
        values = [int(v) for v in rng.integers(0, 2 * 10 ** 12, 40)]
    texts = [format_date(v, pattern) for v in values]
    header = "date" if pattern is None else f"date {_quoted(pattern)}"
    path = tmp_path / "w.arff"
    path.write_text(_relation([f"a1 {header}"], [_quoted(t) for t in texts]), encoding="utf-8")
    out = java("weka.filters.unsupervised.attribute.AddExpression", "-E", "a1", "-N", "ms", "-i",
               str(path))
    assert out.returncode == 0 and "Exception" not in out.stderr, out.stderr
    rows = [r for r in out.stdout[out.stdout.index("@data"):].splitlines()[1:] if r]
    theirs = [re.fullmatch(r"'?(.*?)'?,([^,]+)", r).groups() for r in rows]
    assert [t.replace("\\'", "'") for t, _ in theirs] == texts
    ours = read_arff(path)
    assert ours.column("a1") == [float(ms) for _, ms in theirs]


def test_a_date_round_trips_through_the_writer_in_its_own_pattern():
    attributes = [Attribute("when", "date"), Attribute("day", "date", date_format="dd/MM/yyyy"),
                  Attribute("c", "nominal", ("a", "b"))]
    data = ArffData("r", attributes, [[1577836801000.0, 1577836800000.0, "a"],
                                      [None, -12219379200000.0, "b"]])
    text = format_arff(data)
    assert "2020-01-01T00:00:01,01/01/2020,a" in text and "?,04/10/1582,b" in text
    assert "@attribute day date dd/MM/yyyy" in text
    assert parse_arff(text) == data
    # A value the pattern cannot hold exactly is refused, never written rounded.
    for value, column in ((1577836800500.0, 0), (1577840400000.0, 1), (0.5, 0), (-7e13, 0)):
        row = [None, None, "a"]
        row[column] = value
        with pytest.raises(DatasetError, match="cannot be written exactly"):
            format_arff(ArffData("r", attributes, [row]))
    with pytest.raises(DatasetError, match="is not a date"):
        format_arff(ArffData("r", attributes, [["2020-01-01T00:00:01", None, "a"]]))
    assert format_date(0, "yyyy-MM-dd HH:mm Z X") == "1970-01-01 00:00 +0000 Z"
    assert parse_date("1970-01-01T00:00:00") == 0


def test_a_sparse_row_leaving_a_date_out_holds_the_epoch_as_in_weka(java, tmp_path):
    content = _relation(["a1 date", "c {x,y}"], ["{1 y}", "{0 2020-01-01T00:00:00}"])
    assert parse_arff(content).rows == [[0.0, "y"], [1577836800000.0, "x"]]
    path = tmp_path / "s.arff"
    path.write_text(content)
    out = java("weka.filters.unsupervised.attribute.AddExpression", "-E", "a1", "-N", "ms", "-i",
               str(path))
    assert out.returncode == 0 and "Exception" not in out.stderr, out.stderr
    # Weka writes a sparse row without its zeros: the date left out is 0 to it, and so the
    # copy (attribute 2) it made of it.
    rows = out.stdout[out.stdout.index("@data"):].split()[1:]
    assert rows == ["{1", "y}", "{0", "2020-01-01T00:00:00,2", "1577836800000}"]
    X, names = to_arrays(parse_arff(content))
    assert names == ["a1", "c"] and X[1, 0] == 1577836800000.0


@pytest.mark.parametrize("pattern, words", [
    ("yyyy-MM-ddT", ["'T' is not a date pattern letter"]),
    ("yyyy-MM-dd G", ["letter 'G'", "not supported"]),
    ("D/yyyy", ["letter 'D'", "not supported"]),
    ("HH:mm z", ["letter 'z'", "not supported"]),
    ("yyyy-MM-dd 'T", ["unterminated quote"]),
    ("XXXX", ["X takes 1 to 3 letters"]),
    ("EEE yyyy-MM", ["E without d"]),
])
def test_a_pattern_semrob_does_not_read_is_one_error_naming_attribute_and_line(tmp_path, pattern,
                                                                              words):
    content = _relation(["c {x,y}", f"stamp date {_quoted(pattern)}"], ["x,?"])
    with pytest.raises(DatasetError) as error:
        parse_arff(content, name="f.arff")
    assert error.value.where == "f.arff:3" and "'stamp'" in str(error.value)
    with pytest.raises(DatasetError, match="date attribute 'stamp'"):
        Attribute("stamp", "date", date_format=pattern)
    path = tmp_path / "p.arff"
    path.write_text(_relation([f"stamp date {_quoted(pattern)}", "c {x,y}"], ["?,x", "?,y"]))
    one_error_line(semrob_cli("c45", "train", str(path)), f"{path}:2", "'stamp'", *words)


def test_a_value_the_pattern_does_not_read_is_one_error_at_file_line_attribute(tmp_path):
    path = tmp_path / "v.arff"
    path.write_text(_relation(["n numeric", "when date 'dd/MM/yyyy'", "c {x,y}"],
                              ["1,01/01/2020,x", "2,31/02/2020,y"]))
    line = one_error_line(semrob_cli("c45", "train", str(path)), f"{path}:7:when", "'31/02/2020'",
                          "'dd/MM/yyyy'", "column 2", "is not a date")
    assert "31/02/2020" in line
    path.write_text(_relation(["when date", "c {x,y}"], ["2020-01-01,x"]))
    one_error_line(semrob_cli("c45", "train", str(path)), f"{path}:5:when", "(the default)",
                   "it ends where the pattern expects 'T'")


# --- J48 on dates ----------------------------------------------------------------------------
PATTERNS = [None, "yyyy-MM-dd", "dd/MM/yyyy HH:mm", "yyyyMMddHHmmss", "EEE, d MMM yyyy HH:mm:ss Z",
            "MMMM d yyyy h:mm:ss.SSS a", "yyyy-MM-dd'T'HH:mm:ssXXX"]


def _date_text(rng: np.random.Generator, ms: int, pattern: str | None) -> str:
    """``ms`` written in ``pattern``: in another zone where it has one, and with numbers left
    unpadded now and then (Java reads any width where fields are apart)."""
    if pattern is not None and pattern[-1] in "ZX" and rng.random() < 0.7:
        minutes = int(rng.integers(-26, 29)) * 30
        text = format_date(ms + minutes * 60_000, pattern)
        sign, hh, mm = "+" if minutes >= 0 else "-", abs(minutes) // 60, abs(minutes) % 60
        zone = f"{sign}{hh:02d}{mm:02d}" if pattern[-1] == "Z" else f"{sign}{hh:02d}:{mm:02d}"
        return text[:-5 if pattern[-1] == "Z" else -1] + zone
    text = format_date(ms, pattern)
    if pattern != "yyyyMMddHHmmss" and rng.random() < 0.3:
        zone = " +0000" if text.endswith(" +0000") else ""  # Z must keep its four digits
        text = re.sub(r"(?<![0-9])0(?=[0-9])", "", text[:len(text) - len(zone)]) + zone
    return text


def _date_relation(rng: np.random.Generator, n: int) -> tuple[list[str], list[str], str]:
    """A relation with date attributes (a mixed pool: recent days, ties, ms apart, years 1 to
    9999 across the Julian cutover), sometimes a numeric and a nominal one, missing values, and
    a class that depends on the first date and the second attribute, with noise."""
    k = int(rng.integers(1, 4))
    columns, attributes, values = [], [], []
    for j in range(k + int(rng.integers(0, 3))):
        if j < k or rng.random() < 0.4:
            pattern = PATTERNS[int(rng.integers(0, len(PATTERNS)))]
            scale = rng.choice(["days", "ties", "wide", "ms"])
            base = 1577836800000
            ms = {"days": lambda: base + rng.integers(0, 60, n) * 86_400_000
                  + rng.integers(0, 86_400, n) * 1000,
                  "ties": lambda: base + rng.integers(0, 5, n) * 3_600_000,
                  "wide": lambda: rng.integers(-62135769600000, 253402300799999, n),
                  "ms": lambda: base + rng.integers(0, 2_000, n)}[scale]()
            if pattern in ("yyyy-MM-dd", "dd/MM/yyyy HH:mm", None):
                unit = {"yyyy-MM-dd": 86_400_000, "dd/MM/yyyy HH:mm": 60_000, None: 1000}[pattern]
                ms = ms // unit * unit
            col = [_date_text(rng, int(v), pattern) for v in ms]
            header = "date" if pattern is None else f"date {_quoted(pattern)}"
            attributes.append(f"d{j} {header}")
            values.append(list(ms))
            col = [_quoted(t) for t in col]
        elif rng.random() < 0.5:
            col = [repr(float(v)) for v in rng.normal(0, 10, n)]
            attributes.append(f"x{j} numeric")
            values.append([float(v) for v in col])
        else:
            col = [f"v{v}" for v in rng.integers(0, 3, n)]
            attributes.append(f"v{j} {{v0,v1,v2}}")
            values.append(col)
        missing = rng.random(n) < rng.choice([0.0, 0.1, 0.3])
        columns.append(["?" if m else v for v, m in zip(col, missing)])
        values[-1] = [None if m else v for v, m in zip(values[-1], missing)]
    def side(column: list, i: int):  # a number above its column's median, or the value
        if isinstance(column[i], str) or column[i] is None:
            return column[i]
        known = sorted(v for v in column if v is not None)
        return column[i] > known[len(known) // 2]

    n_classes = int(rng.integers(2, 4))
    rule: dict[tuple, int] = {}
    labels = []
    for i in range(n):
        key = tuple(side(column, i) for column in values[:2])
        if key not in rule:
            rule[key] = len(rule) % n_classes  # keys apart get classes apart
        noisy = rng.random() < 0.15
        labels.append(f"c{int(rng.integers(0, n_classes)) if noisy else rule[key]}")
    rows = [",".join([*(c[i] for c in columns), labels[i]]) for i in range(n)]
    return attributes + [f"class {{{','.join(f'c{c}' for c in range(n_classes))}}}"], rows, \
        ",".join(f"c{c}" for c in range(n_classes))


@pytest.mark.parametrize("seed", range(10))
def test_random_date_relations_give_j48_s_tree_predictions_and_cv(weka, tmp_path, seed):
    rng = np.random.default_rng(1000 + seed)
    n = int(rng.integers(20, 300))
    attributes, rows, _ = _date_relation(rng, n + 40)
    train, test = tmp_path / "train.arff", tmp_path / "test.arff"
    train.write_text(_relation(attributes, rows[:n]), encoding="utf-8")
    test.write_text(_relation(attributes, rows[n:]), encoding="utf-8")
    options = [(), ("-U",), ("-C", "0.1", "-M", "5"), ("-M", "1")][seed % 4]
    data = ca.table(read_arff(train))
    assert all(kind in ("numeric", "nominal") for kind in data.kinds)
    model = ca.fit(data, **_params(options))
    ours = to_j48_text(model, data.values).strip()
    assert ours == _weka_tree(weka("-t", str(train), "-no-cv", *options))
    target = ca.table(read_arff(test), labelled=False)
    theirs = _weka_predictions(weka("-t", str(train), "-T", str(test), "-p", "0", *options))
    assert [data.classes[p] for p in model.predict(target.X)] == theirs
    cv = _weka_cv_percent(weka("-t", str(train), "-x", "10", "-s", "1", *options))
    assert abs(ca.cross_validate(data, 10, 1, **_params(options)) - cv) <= 0.00005  # 4 places


def test_a_date_split_prints_milliseconds_as_j48_prints_them(weka, tmp_path):
    # Blocks of ten days in 1970, 2020, 2400 and 2500: the split after 2400 lies past what a
    # Java long holds once scaled by 10^6, so J48 prints it through Double.toString.
    rows = [f"{year}-03-{day:02d}T12:00:00,{label}" for year, label in
            ((1970, "a"), (2020, "b"), (2400, "a"), (2500, "b")) for day in range(1, 11)]
    path = tmp_path / "split.arff"
    path.write_text(_relation(["d date", "c {a,b}"], rows))
    data = ca.table(read_arff(path))
    ours = to_j48_text(ca.fit(data), data.values).strip()
    assert ours == _weka_tree(weka("-t", str(path), "-no-cv"))
    assert "d <= 5918400000: a (10.0)" in ours and "d <= 1583841600000: b (10.0)" in ours
    assert "d <= 1.35754704E13: a (10.0)" in ours


def test_cli_trains_on_dates_as_j48_does(weka, tmp_path):
    rng = np.random.default_rng(77)
    attributes, rows, _ = _date_relation(rng, 120)
    path = tmp_path / "cli.arff"
    path.write_text(_relation(attributes, rows), encoding="utf-8")
    result = semrob_cli("c45", "train", str(path), "--test", str(path), "--predictions")
    assert result.returncode == 0 and result.stderr == "", result.stderr
    tree = result.stdout.split("\n\nNumber of Leaves")[0].strip()
    theirs = weka("-t", str(path), "-T", str(path))
    assert tree == _weka_tree(theirs).split("\n\nNumber of Leaves")[0].strip()
    assert re.search(r"d0 (<=|>) -?\d", tree), tree
    predictions = [line[len("predicted="):] for line in result.stdout.splitlines()
                   if line.startswith("predicted=")]
    assert predictions == _weka_predictions(weka("-t", str(path), "-T", str(path), "-p", "0"))
    cv = semrob_cli("c45", "cv", str(path), "--folds", "10", "--seed", "1")
    assert cv.returncode == 0, cv.stderr
    text = weka("-t", str(path), "-x", "10", "-s", "1")
    text = text[text.index("Stratified cross-validation"):]
    right, wrong = (int(re.search(rf"{w} Classified Instances\s+(\d+)", text).group(1))
                    for w in ("Correctly", "Incorrectly"))
    assert cv.stdout.strip().splitlines()[-1] == f"accuracy={100 * right / (right + wrong):.2f}"


def test_a_string_attribute_is_still_refused_by_c45():
    data = parse_arff(_relation(["s string", "c {x,y}"], ["a,x", "b,y"]))
    with pytest.raises(ValidationError, match="numeric, date and nominal"):
        ca.table(data)


def test_a_test_file_with_a_number_where_training_had_a_date_is_refused(tmp_path):
    train, test = tmp_path / "train.arff", tmp_path / "test.arff"
    rows = ["2020-01-0%dT00:00:00,%s" % (d, "ab"[d % 2]) for d in range(1, 9)]
    train.write_text("@relation r\n@attribute t date\n@attribute class {a,b}\n@data\n"
                     + "\n".join(rows) + "\n", encoding="utf-8")
    test.write_text("@relation r\n@attribute t numeric\n@attribute class {a,b}\n@data\n"
                    "1577836800000,a\n", encoding="utf-8")
    result = semrob_cli("c45", "train", str(train), "--test", str(test))
    assert result.returncode == 1 and result.stderr.count("\n") == 1
    assert "attribute 't' is date in training and numeric in the test file" in result.stderr
