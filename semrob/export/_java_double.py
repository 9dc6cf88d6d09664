"""Java 17's ``Double.toString``, the text J48 prints for big split points and leaf weights.

Weka's ``Utils.doubleToString`` falls back to ``"" + value`` once a value, scaled by its
decimal places, passes a Java long (a split point of about 9.2e12 at J48's 6 places), and the
leaf weights go through ``Double.toString`` directly. Debian 12's Weka runs on OpenJDK 17, whose
``Double.toString`` is not the shortest round-trip text that ``repr`` gives (JDK-4511638, mended
only in JDK 19). This module reproduces what that JDK prints, as measured against it; it is not
a port of its code. What was observed (a test compares it with the JVM setup.sh installs):

- An integral value below 2^63 prints its exact integer digits; from a binary exponent of 56
  on, its last ⌊(e − 54)·log10 2⌋ digits are dropped, rounding half up. So 2^57 + 32 prints
  ``1.44115188075855904E17``, all 18 digits, where ``repr`` has 16.
- Any other value prints the shortest correctly rounded decimal (ties to even) lying strictly
  within half an ulp of it: a decimal exactly half an ulp away, which ``repr`` may take since
  it reads back by ties-to-even, is refused. A power of two gets a quarter of an ulp on both
  sides (half the gap below it), so 2^-24 prints all 17 digits of ``5.9604644775390625E-8``.
- Left unreproduced, as J48 never prints such values in practice: on 2^84 ≤ |v| < 2^85,
  Java 17 truncates a 17th digit that should round up when the dropped part passes about
  0.95 of a unit (2.7% of random values there); for two short decimals in 10^5 between 2^85 and 2^88 it
  takes one exactly half an ulp away (``1.024E26``); and the 31 smallest subnormals (below
  1.6e-322) print with a second digit (``4.9E-324``). Over 10^6 random values of every
  magnitude, these were the only differences.
"""

from __future__ import annotations

import math
from decimal import Decimal
from fractions import Fraction

_LONG_LIMIT = 2.0 ** 63


def java_double_to_string(value: float) -> str:
    """The text OpenJDK 17's ``Double.toString(value)`` gives."""
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "Infinity" if value > 0 else "-Infinity"
    if value == 0:
        return "-0.0" if math.copysign(1.0, value) < 0 else "0.0"
    sign = "-" if value < 0 else ""
    digits, point = _digits(abs(value))
    return sign + _layout(digits, point, abs(value))


def _digits(value: float) -> tuple[str, int]:
    """Significant digits and the decimal point's place: value = 0.digits × 10^point."""
    if value < _LONG_LIMIT and value == int(value):
        return _integral_digits(value)
    exact = Fraction(value)
    reach = Fraction(math.ulp(value)) / (4 if math.frexp(value)[0] == 0.5 else 2)
    # repr is the shortest text that reads back; Java agrees unless it lies on reach's edge.
    shortest = Decimal(repr(value))
    _, shortest_digits, exponent = shortest.as_tuple()
    count = len(shortest_digits)
    if abs(Fraction(shortest) - exact) < reach:
        return _significant(int(shortest.scaleb(-exponent)), count + exponent)
    point = count + exponent
    for count in range(count + 1, 18):
        whole = _rounded(exact / Fraction(10) ** (point - count))
        if abs(whole * Fraction(10) ** (point - count) - exact) < reach:
            return _significant(whole, point - count + len(str(whole)))
    raise AssertionError(f"no 17-digit decimal within reach of {value!r}")


def _integral_digits(value: float) -> tuple[str, int]:
    """Java's exact-integer path, with low digits dropped from a binary exponent of 56."""
    integer = int(value)
    dropped_bits = math.frexp(value)[1] - 1 - 54
    dropped = len(str(2 ** dropped_bits)) - 1 if dropped_bits > 1 else 0
    if dropped:
        integer, rest = divmod(integer, 10 ** dropped)
        integer += rest >= 10 ** dropped // 2
    return _significant(integer, len(str(integer)) + dropped)


def _rounded(scaled: Fraction) -> int:
    """scaled rounded to an integer, ties to even."""
    whole = math.floor(scaled)
    rest = scaled - whole
    return whole + (rest > Fraction(1, 2) or (rest == Fraction(1, 2) and whole % 2 == 1))


def _significant(integer: int, point: int) -> tuple[str, int]:
    """An integer's digits without trailing zeros, with the point place given."""
    return str(integer).rstrip("0") or "0", point


def _layout(digits: str, point: int, magnitude: float) -> str:
    """Java's layout: plain from 10^-3 to below 10^7, else d.dddE<n>; a digit after the point."""
    if 1e-3 <= magnitude < 1e7:
        if point <= 0:
            return "0." + "0" * -point + digits
        whole = digits[:point].ljust(point, "0")
        return whole + "." + (digits[point:] or "0")
    return f"{digits[0]}.{digits[1:] or '0'}E{point - 1}"
