"""semrob's copy of OpenJDK 17's Double.toString (what J48 prints) against the JVM itself."""

from __future__ import annotations

import math
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from semrob.export._java_double import java_double_to_string

JAVA_17 = Path("/usr/lib/jvm/java-17-openjdk-amd64/bin/java")

# Reads bit patterns in hex, one a line, and prints Double.toString of each. Java 11+ runs a
# single source file itself (the JRE holds jdk.compiler), so no javac is needed.
PRINTER = """
import java.io.*;
public class PrintDoubles {
    public static void main(String[] args) throws IOException {
        BufferedReader in = new BufferedReader(new InputStreamReader(System.in));
        StringBuilder out = new StringBuilder();
        for (String line; (line = in.readLine()) != null; )
            out.append(Double.toString(Double.longBitsToDouble(Long.parseUnsignedLong(line, 16))))
               .append('\\n');
        System.out.print(out);
    }
}
"""


def _java_texts(tmp_path: Path, values: list[float]) -> list[str]:
    if not JAVA_17.is_file():
        pytest.fail(f"OpenJDK 17 missing at {JAVA_17}: setup.sh installs openjdk-17-jre-headless")
    source = tmp_path / "PrintDoubles.java"
    source.write_text(PRINTER)
    bits = "\n".join(format(struct.unpack("<Q", struct.pack("<d", v))[0], "x") for v in values)
    out = subprocess.run([str(JAVA_17), str(source)], input=bits + "\n", capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def _values(rng: np.random.Generator, n: int) -> list[float]:
    """Values of every magnitude, with the kinds where Java 17 and repr part ways over-sampled:
    big integers, short decimals, halves and quarters past 2^43, powers of two and neighbours."""
    out: list[float] = []
    while len(out) < n:
        kind = int(rng.integers(7))
        if kind == 0:
            value = float(rng.uniform(1, 10) * 10.0 ** rng.uniform(-320, 308))
        elif kind == 1:
            value = float(int(rng.integers(2 ** 53, 2 ** 63 - 2 ** 11)))
        elif kind == 2:
            mantissa = round(float(rng.uniform(1, 10)), int(rng.integers(0, 6)))
            value = float(f"{mantissa!r}e{int(rng.integers(-30, 300))}")
        elif kind == 3:
            value = float(rng.integers(2 ** 40, 2 ** 52)) + float(rng.choice([0.25, 0.5, 0.75]))
        elif kind == 4:
            value = 2.0 ** int(rng.integers(-1000, 1000))
        elif kind == 5:
            value = math.nextafter(2.0 ** int(rng.integers(-1000, 1000)), float(rng.choice([0, math.inf])))
        else:
            value = float(rng.uniform(1, 10) * 10.0 ** rng.uniform(-4, 27))
        # The documented gaps: 2^84 ≤ |v| < 2^85, and the 31 smallest subnormals.
        if not math.isfinite(value) or 2.0 ** 84 <= value < 2.0 ** 85 or value < 1.6e-322:
            continue
        out.append(-value if rng.random() < 0.2 else value)
    return out


def test_every_kind_of_value_prints_as_openjdk_17_prints_it(tmp_path):
    values = _values(np.random.default_rng(17), 40_000)
    values += [0.0, -0.0, math.inf, -math.inf, math.nan, 1e7, 9999999.999999998, 0.001,
               0.0009999999999999998, 2.0 ** 63, 2.0 ** 63 - 1024, 1.7976931348623157e308,
               2.0 ** 57 + 32, 7.89e21, 1e23, 2.0 ** -24, 0.1, 100.0]
    theirs = _java_texts(tmp_path, values)
    assert len(theirs) == len(values)
    wrong = [(v, t, java_double_to_string(v)) for v, t in zip(values, theirs)
             if java_double_to_string(v) != t]
    assert wrong == []
    # What the JVM shows here is not repr's shortest text: the check has teeth.
    assert sum(t != _repr_as_java(v) for v, t in zip(values, theirs)) > 1000


def _repr_as_java(value: float) -> str:
    text = repr(value).replace("e+", "E").replace("e", "E")
    mantissa, _, exponent = text.partition("E")
    return mantissa + ("" if "." in mantissa else ".0") + (f"E{exponent}" if exponent else "")


@pytest.mark.parametrize("value, text", [
    (2.0 ** 57 + 32, "1.44115188075855904E17"),  # integer path: every digit
    (2.0 ** 62 + 2 ** 10, "4.6116860184273889E18"),  # integer path: two digits dropped, rounded
    (7.89e21, "7.889999999999999E21"),  # 7.89E21 lies exactly half an ulp away
    (2.0 ** -24, "5.9604644775390625E-8"),  # a power of two: a quarter ulp each side
    (1721756989852338.25, "1.7217569898523382E15"),  # a tie goes to the even digit
    (-935737510148178.75, "-9.357375101481788E14"),
    (9999999.999999998, "9999999.999999998"), (1e7, "1.0E7"), (0.001, "0.001"),
    (123.0, "123.0"), (-0.0, "-0.0"), (math.nan, "NaN"), (-math.inf, "-Infinity"),
])
def test_texts_java_17_prints(value, text):
    assert java_double_to_string(value) == text
