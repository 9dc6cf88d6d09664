"""Weka ARFF: files modelled on Weka's examples, format quirks, every error, round trips."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from semrob.datasets.arff import (ArffData, Attribute, format_arff, parse_arff, quote, read_arff,
                                  to_arrays, to_xy, write_arff)
from semrob.errors import DatasetError

# Modelled on Weka's data/weather.nominal.arff.
WEATHER_NOMINAL = """\
@relation weather.symbolic

@attribute outlook {sunny, overcast, rainy}
@attribute temperature {hot, mild, cool}
@attribute humidity {high, normal}
@attribute windy {TRUE, FALSE}
@attribute play {yes, no}

@data
sunny,hot,high,FALSE,no
sunny,hot,high,TRUE,no
overcast,hot,high,FALSE,yes
rainy,mild,high,FALSE,yes
rainy,cool,normal,FALSE,yes
rainy,cool,normal,TRUE,no
overcast,cool,normal,TRUE,yes
sunny,mild,high,FALSE,no
sunny,cool,normal,FALSE,yes
rainy,mild,normal,FALSE,yes
sunny,mild,normal,TRUE,yes
overcast,mild,high,TRUE,yes
overcast,hot,normal,FALSE,yes
rainy,mild,high,TRUE,no
"""

# Modelled on Weka's data/iris.arff: a comment block, upper-case keywords, REAL, a quoted class.
IRIS = """\
% 1. Title: Iris Plants Database
%
% 2. Sources:
%      (a) Creator: R.A. Fisher
%
@RELATION iris

@ATTRIBUTE sepallength\tREAL
@ATTRIBUTE sepalwidth \tREAL
@ATTRIBUTE petallength \tREAL
@ATTRIBUTE petalwidth\tREAL
@ATTRIBUTE class \t{Iris-setosa,Iris-versicolor,Iris-virginica}

@DATA
5.1,3.5,1.4,0.2,Iris-setosa
4.9,3.0,1.4,0.2,Iris-setosa
7.0,3.2,4.7,1.4,Iris-versicolor
6.3,3.3,6.0,2.5,Iris-virginica
%
%
%
"""


def test_weather_nominal_reads_every_row_and_attribute():
    data = parse_arff(WEATHER_NOMINAL)
    assert data.relation == "weather.symbolic"
    assert data.names == ["outlook", "temperature", "humidity", "windy", "play"]
    assert all(a.kind == "nominal" for a in data.attributes)
    assert data.attribute("outlook").values == ("sunny", "overcast", "rainy")
    assert len(data.rows) == 14
    assert data.rows[2] == ["overcast", "hot", "high", "FALSE", "yes"]
    assert data.column("play").count("yes") == 9


def test_iris_from_a_file_gives_floats_and_the_class_as_codes(tmp_path):
    path = tmp_path / "iris.arff"
    path.write_text(IRIS, encoding="utf-8")
    data = read_arff(path)
    assert data.relation == "iris"
    assert [a.kind for a in data.attributes] == ["numeric"] * 4 + ["nominal"]
    assert data.rows[0] == [5.1, 3.5, 1.4, 0.2, "Iris-setosa"]
    assert all(isinstance(v, float) for v in data.rows[3][:4])
    X, y, names = to_xy(data)  # Weka's convention: the class is the last attribute
    assert names == ["sepallength", "sepalwidth", "petallength", "petalwidth"]
    assert X.shape == (4, 4) and X.dtype == np.float64
    assert y.tolist() == [0.0, 0.0, 1.0, 2.0]
    X_all, all_names = to_arrays(data)
    assert all_names[-1] == "class" and X_all[:, -1].tolist() == y.tolist()


def test_quotes_types_missing_values_comments_and_blank_lines():
    text = """
% a comment
@Relation 'my relation'   % trailing comment

@attribute 'my attr' numeric
@attribute "count" integer
@attribute colour {red, 'dark blue', "it's"}
@attribute note string
@attribute when date "yyyy-MM-dd HH:mm:ss"
@attribute 'per%cent' real

@data

1.5, 3, 'dark blue', 'hello, world', '2024-01-02 03:04:05', ?
?,?,?,?,?,?
-2e3 7 "it's" 'a \\'quoted\\' \\\\ word' "2024-02-03 00:00:00" 0.25  % whitespace separates too
.5,1,red,'?','1970-01-01 00:00:01',1
"""
    data = parse_arff(text)
    assert data.relation == "my relation"
    assert data.names == ["my attr", "count", "colour", "note", "when", "per%cent"]
    assert [a.kind for a in data.attributes] == ["numeric", "numeric", "nominal", "string",
                                                 "date", "numeric"]
    assert data.attribute("colour").values == ("red", "dark blue", "it's")
    assert data.attribute("when").date_format == "yyyy-MM-dd HH:mm:ss"
    # A date is Weka's number: milliseconds since the epoch (UTC when the pattern has no zone).
    assert data.rows[0] == [1.5, 3.0, "dark blue", "hello, world", 1704164645000.0, None]
    assert data.rows[1] == [None] * 6
    assert data.rows[2] == [-2000.0, 7.0, "it's", "a 'quoted' \\ word", 1706918400000.0, 0.25]
    assert data.rows[3][3] == "?"  # quoted '?' is text, not a missing value
    X, names = to_arrays(data)
    assert names == ["my attr", "count", "colour", "when", "per%cent"]
    assert math.isnan(X[1, 0]) and math.isnan(X[1, 2]) and X[0, 2] == 1.0 and X[3, 3] == 1000.0


def test_sparse_rows_fill_left_out_values_as_weka_does():
    text = """@relation sparse
@attribute a numeric
@attribute b numeric
@attribute c {x, y, z}
@attribute d numeric
@data
{0 1, 3 2.5}
{1 ?, 2 z}
{}
"""
    data = parse_arff(text)
    assert data.rows == [[1.0, 0.0, "x", 2.5], [0.0, None, "z", 0.0], [0.0, 0.0, "x", 0.0]]


def test_instance_weights_are_read_after_dense_and_sparse_rows_as_weka_writes_them():
    text = """@relation weighted
@attribute x numeric
@attribute c {a, b}
@data
1,a,{3}
2,b {0.5}
3,a
{0 4, 1 b} {2}
{1 b},{0}
5,'b', { 1e1 }
"""
    data = parse_arff(text)
    assert data.rows == [[1.0, "a"], [2.0, "b"], [3.0, "a"], [4.0, "b"], [0.0, "b"], [5.0, "b"]]
    assert data.weights == [3.0, 0.5, 1.0, 2.0, 0.0, 10.0]
    assert parse_arff(HEAD + "1,a\n").weights is None  # no weight written: every row weighs 1
    assert parse_arff(format_arff(data)) == data
    assert format_arff(data).endswith("\n1,a,{3}\n2,b,{0.5}\n3,a,{1}\n4,b,{2}\n0,b,{0}\n5,b,{10}\n")
    attributes = [Attribute("x", "numeric")]
    for weights, words in [([1.0, 2.0], "2 instance weights for 1 rows"),
                           ([-1.0], "not a finite number of at least 0"),
                           ([math.inf], "not a finite number"), (["2"], "not a finite number")]:
        with pytest.raises(DatasetError, match=words):
            format_arff(ArffData("r", attributes, [[1.0]], weights))


def _error(text: str) -> DatasetError:
    with pytest.raises(DatasetError) as err:
        parse_arff(text, name="bad.arff")
    return err.value


HEAD = "@relation r\n@attribute x numeric\n@attribute c {a, b}\n@data\n"


@pytest.mark.parametrize("text, where, words", [
    ("@relation r\n@attribute x float\n@data\n", "bad.arff:2", "unknown type 'float'"),
    ("@relation r\n@attribute x relational\n@data\n", "bad.arff:2", "not supported"),
    (HEAD + "1,a\n2,c\n", "bad.arff:6:c", "'c' is not one of the values {a, b} (column 2"),
    (HEAD + "1,a\n2\n", "bad.arff:6", "1 values, but the header declares 2"),
    (HEAD + "1,a,b\n", "bad.arff:5", "3 values, but the header declares 2"),
    (HEAD + "1,a\nabc,b\n", "bad.arff:6:x", "'abc' is not a number (column 1, attribute 'x')"),
    (HEAD + "1_000,a\n", "bad.arff:5:x", "not a number"),
    (HEAD + "nan,a\n", "bad.arff:5:x", "not a number"),
    ("@relation r\n@attribute x numeric\n1\n", "bad.arff:3", "missing @data"),
    ("@relation r\n@attribute x numeric\n", "bad.arff", "missing @data"),
    ("@relation r\n@attribute x numeric\n@attribute y real\n@attribute x integer\n@data\n",
     "bad.arff:4", "duplicate attribute name 'x' (first declared at line 2)"),
    ("@attribute x numeric\n@data\n", "bad.arff:1", "before @relation"),
    ("@relation r\n@data\n", "bad.arff:2", "before any @attribute"),
    ("% only a comment\n", "bad.arff", "no @relation"),
    (HEAD + "1,,a\n", "bad.arff:5", "empty value"),
    (HEAD + ",1,a\n", "bad.arff:5", "empty value"),
    (HEAD + "1,\n2,a\n", "bad.arff:5", "ends with a comma"),
    (HEAD + "1,'a\n", "bad.arff:5", "unterminated"),
    (HEAD + "1,a,{x}\n", "bad.arff:5", "instance weight 'x' is not a number"),
    (HEAD + "1,a,{-1}\n", "bad.arff:5", "instance weight '-1' must be a finite number of at least 0"),
    (HEAD + "1,a,{Infinity}\n", "bad.arff:5", "must be a finite number"),
    (HEAD + "1,a,{NaN}\n", "bad.arff:5", "must be a finite number"),
    (HEAD + "1,{2},a\n", "bad.arff:5", "unexpected '{' in a row"),
    (HEAD + "1,a,{2} {3}\n", "bad.arff:5", "unexpected '{' in a row"),
    (HEAD + "{0 1, 1 a} x\n", "bad.arff:5", "unexpected 'x' after a sparse row"),
    (HEAD + "{0 1, 2 a}\n", "bad.arff:5", "past the last attribute"),
    (HEAD + "{1 a, 0 1}\n", "bad.arff:5", "must increase"),
    (HEAD + "{0 1, 1}\n", "bad.arff:5", "not '<index> <value>'"),
    (HEAD + "{1 c}\n", "bad.arff:5:c", "not one of the values"),
    ("@relation r\n@attribute s string\n@data\n{}\n", "bad.arff:4:s", "undefined"),
    ("@relation r\n@attribute c {a, a}\n@data\n", "bad.arff:2", "declared twice"),
    ("@relation r\n@attribute c {a, b\n@data\n", "bad.arff:2", "must end with '}'"),
    ("@relation r\n@attribute c {}\n@data\n", "bad.arff:2", "declares no values"),
    ("@relation r\n@attribute x\n@data\n", "bad.arff:2", "has no type"),
    ("@relation r\n@relation s\n", "bad.arff:2", "a second @relation"),
    ("@relation r s\n", "bad.arff:1", "one name"),
    ("@relation r\nhello\n", "bad.arff:2", "expected @relation, @attribute or @data"),
])
def test_bad_input_gives_one_error_naming_the_file_and_line(text, where, words):
    error = _error(text)
    assert error.where == where
    assert words in error.message
    assert str(error).startswith("bad.arff")


def test_read_arff_names_the_real_path(tmp_path):
    path = tmp_path / "broken.arff"
    path.write_text(HEAD + "1,zz\n", encoding="utf-8")
    with pytest.raises(DatasetError) as err:
        read_arff(path)
    assert err.value.where == f"{path}:5:c"
    with pytest.raises(DatasetError, match="missing file"):
        read_arff(tmp_path / "absent.arff")
    (tmp_path / "latin1.arff").write_bytes(b"@relation caf\xe9\n")
    with pytest.raises(DatasetError, match="not UTF-8"):
        read_arff(tmp_path / "latin1.arff")


def test_write_then_read_gives_the_same_relation(tmp_path):
    data = parse_arff(WEATHER_NOMINAL)
    path = tmp_path / "weather.arff"
    write_arff(data, path)
    assert read_arff(path) == data
    text = path.read_text(encoding="utf-8")
    assert "@attribute outlook {sunny,overcast,rainy}" in text
    assert "\nsunny,hot,high,FALSE,no\n" in text
    iris = parse_arff(IRIS)
    write_arff(iris, path)
    assert read_arff(path) == iris


def test_writer_quotes_exactly_what_needs_it_and_refuses_bad_rows():
    assert quote("plain") == "plain"
    assert quote("Iris-setosa") == "Iris-setosa"
    assert quote("my attr") == "'my attr'"
    assert quote("") == "''" and quote("?") == "'?'"
    assert quote("it's") == "'it\\'s'" and quote("50%") == "'50%'"
    assert quote("a,b") == "'a,b'" and quote("{x}") == "'{x}'"
    attributes = [Attribute("x", "numeric"), Attribute("c", "nominal", ("a", "b"))]
    assert format_arff(ArffData("r", attributes, [[3.0, "a"], [0.1, None]])).endswith(
        "@data\n3,a\n0.1,?\n")
    for rows, words in [([[1.0]], "1 values for 2 attributes"),
                        ([["1", "a"]], "not a number"),
                        ([[math.nan, "a"]], "NaN"),
                        ([[1.0, "z"]], "not a value of nominal attribute 'c'")]:
        with pytest.raises(DatasetError, match=words):
            format_arff(ArffData("r", attributes, rows))
    with pytest.raises(DatasetError, match="duplicate attribute name"):
        format_arff(ArffData("r", [Attribute("x", "numeric")] * 2, []))
    with pytest.raises(DatasetError, match="kind must be one of"):
        Attribute("x", "integer")
    with pytest.raises(DatasetError, match="has no numeric form"):
        to_arrays(ArffData("r", [Attribute("s", "string")], [["a"]]), ["s"])
    with pytest.raises(DatasetError, match="no attribute 'zz'"):
        to_arrays(ArffData("r", attributes, []), ["zz"])


# --- property: read(write(x)) == x for small relations with awkward names and values ----------

AWKWARD = st.text(alphabet=st.sampled_from(list("aZ09 _-.'\"\\%,{}?@\t\n\rTé\x0b\u2028")),
                  max_size=6)


# Date patterns, each with the unit it holds exactly (a date is milliseconds since the epoch).
DATE_PATTERNS = {None: 1000, "yyyy-MM-dd": 86_400_000, "dd MMM yyyy HH:mm:ss.SSS Z": 1,
                 "EEE, d MMMM yyyy h:mm a": 60_000, "yyyyMMddHHmmss": 1000,
                 "MM/dd/yyyy 'at' HH 'o''clock'": 3_600_000}
FIRST_MS, LAST_MS = -62135769600000, 253402300799999  # 0001-01-01 (Julian) to 9999-12-31


@st.composite
def relations(draw) -> ArffData:
    names = draw(st.lists(AWKWARD, min_size=1, max_size=5, unique=True))
    attributes = []
    for name in names:
        kind = draw(st.sampled_from(["numeric", "nominal", "string", "date"]))
        if kind == "nominal":
            values = tuple(draw(st.lists(AWKWARD, min_size=1, max_size=4, unique=True)))
            attributes.append(Attribute(name, kind, values))
        elif kind == "date":
            attributes.append(Attribute(name, kind,
                                        date_format=draw(st.sampled_from(list(DATE_PATTERNS)))))
        else:
            attributes.append(Attribute(name, kind))
    cell = {
        "numeric": st.floats(allow_nan=False, allow_infinity=False),
        "string": AWKWARD,
    }
    rows = []
    for _ in range(draw(st.integers(0, 4))):
        row = []
        for attribute in attributes:
            unit = DATE_PATTERNS.get(attribute.date_format, 1)
            value = (st.sampled_from(attribute.values) if attribute.kind == "nominal"
                     else st.integers(-(-FIRST_MS // unit), LAST_MS // unit).map(
                         lambda k, unit=unit: float(k * unit)) if attribute.kind == "date"
                     else cell[attribute.kind])
            row.append(draw(st.none() | value))
        rows.append(row)
    weights = draw(st.none() | st.lists(st.floats(0, 1e300), min_size=len(rows),
                                         max_size=len(rows))) if rows else None
    return ArffData(draw(AWKWARD), attributes, rows, weights)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(relations())
def test_property_write_then_read_round_trips_exactly(data):
    assert parse_arff(format_arff(data)) == data


def test_file_round_trip_with_awkward_names(tmp_path):
    data = ArffData("a relation, with 'quotes'",
                    [Attribute("my attr", "numeric"),
                     Attribute("{odd}", "nominal", ("", "?", "c d")),
                     Attribute("50% \\ done", "string")],
                    [[-0.0, "?", "line\nbreak"], [1e300, "", None], [None, "c d", "%"]])
    path = tmp_path / "awkward.arff"
    write_arff(data, path)
    back = read_arff(path)
    assert back == data
    assert math.copysign(1.0, back.rows[0][0]) == -1.0


# A row of plain values is read without the tokeniser; a comment after it sends the same row
# through the tokeniser, so the two readings can be compared on any line.
_HEADER = "@relation r\n@attribute n numeric\n@attribute c {a,b,'c d'}\n@attribute s string\n@data\n"
_PLAIN_LINES = ["1,a,x", " 1 ,\tb , x ", "?,?,?", "1d,a,1d", "0x1p3,b,Infinity", "NaN,a,-",
                "-Infinity,b,\\q", "1e309,a,é", "1,a", "1,a,x,", "1,a,x,y", "1 2,a,x", ",1,a,x",
                "1,,a", "x,a,x", "1,z,x", "1_0,a,x", "inf,a,x", "\x0b1,a,x\x1f", "1,a,x\x00"]


def _read_both(line: str):
    def read(text):
        try:
            return parse_arff(text).rows
        except DatasetError as e:
            return str(e)
    return read(_HEADER + line + "\n"), read(_HEADER + line + " %\n")


@pytest.mark.parametrize("line", _PLAIN_LINES)
def test_a_plain_row_reads_as_the_tokeniser_reads_it(line):
    plain, tokenised = _read_both(line)
    assert plain == tokenised


@settings(max_examples=400, deadline=None)
@given(st.lists(st.sampled_from(["1", "-2.5e3", "?", "a", "b", "x", ",", " ", "\t", "\x01", "d",
                                 "0x1p3", "NaN", "Infinity", "\\", "é"]), max_size=12))
def test_property_any_line_without_quotes_or_braces_reads_as_the_tokeniser_reads_it(parts):
    plain, tokenised = _read_both("".join(parts))
    assert plain == tokenised


@settings(max_examples=300, deadline=None)
@given(st.lists(st.lists(st.sampled_from(["1", "2.5", "?", "a", "b", "x", "", "1d", "inf",
                                          "Infinity", "1_0", "é", " ", "0x1p3"]),
                         min_size=1, max_size=4), max_size=8))
def test_property_a_data_section_reads_alike_at_once_line_by_line_and_tokenised(rows):
    # Read at once (only commas and line ends), then with a comment line that makes it read
    # line by line, then every line through the tokeniser: the same rows, or the same error.
    lines = [",".join(row) for row in rows]

    def read(text):
        try:
            return parse_arff(_HEADER + text).rows
        except DatasetError as e:
            return str(e)
    at_once = read("".join(line + "\n" for line in lines))
    assert at_once == read("".join(line + "\n" for line in lines) + "% end\n")
    assert at_once == read("".join(line + " %\n" for line in lines))


def test_commas_after_a_rows_end_or_alone_are_skipped_as_weka_skips_them(tmp_path):
    import shutil
    import subprocess
    rows = ["1,a,{2}, ,", "{0 1,1 b},,", "{0 3,1 b} {3},,", "4,b,,", "5,a,", "6,b,{0.5},",
            "{0 7,1 b},,{2}", ",,", " , ", "8,a,,{4}", ","]
    path = tmp_path / "commas.arff"
    path.write_text(HEAD + "".join(f"{row}\n" for row in rows), encoding="utf-8")
    if shutil.which("java") is None or not Path("/usr/share/java/weka.jar").is_file():
        pytest.fail("Weka is not installed: apt-get install weka (setup.sh installs it)")
    # Weka's own reading of the file, written back out by its identity filter.
    done = subprocess.run(["java", "-cp", "/usr/share/java/weka.jar", "weka.filters.AllFilter",
                           "-i", str(path)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    weka = parse_arff(done.stdout)
    mine = read_arff(path)
    assert mine.rows == weka.rows == [[1.0, "a"], [1.0, "b"], [3.0, "b"], [4.0, "b"],
                                      [5.0, "a"], [6.0, "b"], [7.0, "b"], [8.0, "a"]]
    assert mine.weights == weka.weights == [2.0, 1.0, 3.0, 1.0, 1.0, 0.5, 2.0, 4.0]
