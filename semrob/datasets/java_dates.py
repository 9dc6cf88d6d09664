"""ARFF date values as Weka 3.6 reads them: java.text.SimpleDateFormat, non-lenient.

Weka's ``date [pattern]`` attribute parses each value with ``new SimpleDateFormat(pattern)``
(default ``yyyy-MM-dd'T'HH:mm:ss``) after ``setLenient(false)``, and stores
``Date.getTime()``: milliseconds since 1970-01-01T00:00:00Z, as a double. This module does the
same for the pattern letters that matter in practice, checked against Java 17's
SimpleDateFormat (the Java Debian's Weka 3.6.14 runs on), English names:

* ``y`` year (``yy``: a two-digit value lands within 80 years before and 20 after today, as
  Java's default century does), ``M`` / ``L`` month (1 or 2 letters a number, 3 or more a name,
  ``Jan`` or ``January``), ``d`` day, ``E`` day-of-week name (it must agree with the date, and
  needs ``d`` in the pattern), ``a`` AM/PM, ``H`` (0-23), ``k`` (1-24), ``K`` (0-11), ``h``
  (1-12) hours, ``m``, ``s``, ``S`` (milliseconds, a count: ``.5`` is 5 ms, as in Java),
  ``Z`` (``+hhmm``, ``GMT``, ``GMT+h:mm``, ``UTC``) and ``X`` / ``XX`` / ``XXX`` (``Z``,
  ``+hh``, ``+hhmm``, ``+hh:mm``) zone offsets; text in ``'...'`` and ``''`` for a quote. Any
  other character outside quotes stands for itself; any other letter is refused.

Java's rules, kept because Weka's values depend on them: non-lenient, so every field must be
in range and the date must exist (``2020-13-01`` and ``2020-02-30`` are refused), but text after
the pattern is ignored (``2020-01-01T00:00:00Z junk`` reads); spaces and tabs before a number or
zone are skipped, before a name or literal not; a number field takes as many digits as there
are (``2020-1-1``, ``2020-001-001``) unless the next field is a number too (``yyyyMMdd``), and is
read by java.text.DecimalFormat: any script's decimal digits, a leading ``-``, an exponent
(``1E1`` is 10), ``NaN`` (which becomes 0), and an int's wrap-around. Dates before 1582-10-15
are Julian, as Java's GregorianCalendar has them; the ten days after 1582-10-04 do not exist.

A value without a zone is read in UTC (Weka uses the JVM's default zone: run Java with
``-Duser.timezone=UTC`` to compare). Zone names other than GMT and UTC (``PST``, ``CET``), which
Java reads from its time-zone tables, are refused here.
"""

from __future__ import annotations

import time
import unicodedata
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

DEFAULT_PATTERN = "yyyy-MM-dd'T'HH:mm:ss"
SUPPORTED_LETTERS = "yMLdEaHkKhmsSZX"
_JAVA_LETTERS = set("GyMdkHmsSEDFwWahKzZYuXL")
_NUMERIC = set("ydHkKhmsS")  # and M / L with at most two letters
_MONTHS = ("January", "February", "March", "April", "May", "June", "July", "August",
           "September", "October", "November", "December")
_SHORT_MONTHS = tuple(m[:3] for m in _MONTHS)
_WEEKDAYS = ("Sunday", "Monday", "Tuesday", "Wednesday", "Thursday", "Friday", "Saturday")
_SHORT_WEEKDAYS = tuple(d[:3] for d in _WEEKDAYS)
_AMPM = ("AM", "PM")
_DAY = 86_400_000
_HOUR = 3_600_000
_EPOCH_JDN = 2_440_588  # the Julian day number of 1970-01-01
_CUTOVER_JDN = 2_299_161  # 1582-10-15 (Gregorian), the day after 1582-10-04 (Julian)
_LONG = 2 ** 63
# GregorianCalendar's ranges, which non-lenient parsing enforces on every field it sets.
_RANGES = {"year": (1, 292_278_994), "month": (0, 11), "day": (1, 31), "weekday": (1, 7),
           "ampm": (0, 1), "hour": (0, 11), "hour_of_day": (0, 23), "minute": (0, 59),
           "second": (0, 59), "millisecond": (0, 999), "zone": (-13 * _HOUR, 14 * _HOUR)}


class DatePatternError(ValueError):
    """A date pattern SimpleDateFormat refuses, or one with a letter semrob does not read."""


class DateValueError(ValueError):
    """A value the pattern does not read (the message says why)."""


@dataclass(frozen=True)
class _Field:
    letter: str
    count: int

    @property
    def numeric(self) -> bool:
        return self.letter in _NUMERIC or (self.letter in "ML" and self.count <= 2)


@lru_cache(maxsize=256)
def compile_pattern(pattern: str | None) -> tuple[_Field | str, ...]:
    """The pattern as SimpleDateFormat compiles it: fields and literal text, in order."""
    pattern = DEFAULT_PATTERN if pattern is None else pattern
    out: list[_Field | str] = []
    literal: list[str] = []
    i, n = 0, len(pattern)
    while i < n:
        ch = pattern[i]
        if ch == "'":
            if i + 1 < n and pattern[i + 1] == "'":  # '' is a quote, in quotes or out
                literal.append("'")
                i += 2
                continue
            end = i + 1
            while True:
                if end >= n:
                    raise DatePatternError(f"unterminated quote in date pattern {pattern!r}")
                if pattern[end] == "'":
                    if end + 1 < n and pattern[end + 1] == "'":
                        literal.append("'")
                        end += 2
                        continue
                    break
                literal.append(pattern[end])
                end += 1
            i = end + 1
            continue
        if ("a" <= ch <= "z") or ("A" <= ch <= "Z"):
            if ch not in _JAVA_LETTERS:
                raise DatePatternError(f"{ch!r} is not a date pattern letter in {pattern!r} "
                                       "(quote literal text, as in 'T')")
            if ch not in SUPPORTED_LETTERS:
                raise DatePatternError(f"date pattern letter {ch!r} in {pattern!r} is not "
                                       f"supported (semrob reads {' '.join(SUPPORTED_LETTERS)})")
            count = 1
            while i + count < n and pattern[i + count] == ch:
                count += 1
            if ch == "X" and count > 3:
                raise DatePatternError(f"{'X' * count} is not a zone in date pattern {pattern!r} "
                                       "(X takes 1 to 3 letters)")
            if literal:
                out.append("".join(literal))
                literal.clear()
            out.append(_Field(ch, count))
            i += count
            continue
        literal.append(ch)
        i += 1
    if literal:
        out.append("".join(literal))
    letters = {f.letter for f in out if isinstance(f, _Field)}
    if "E" in letters and "d" not in letters:
        # Without a day of the month Java resolves the date from the weekday (the first such
        # day of the month), which semrob does not follow.
        raise DatePatternError(f"date pattern {pattern!r} has E without d, which semrob does "
                               "not support")
    return tuple(out)


# --- calendar arithmetic: Java's GregorianCalendar, Julian before the cutover -------------------

def _jdn(year: int, month: int, day: int, julian: bool) -> int:
    a = (14 - month) // 12
    y = year + 4800 - a
    m = month + 12 * a - 3
    days = day + (153 * m + 2) // 5 + 365 * y + y // 4
    return days - 32083 if julian else days - y // 100 + y // 400 - 32045


def _civil(jdn: int) -> tuple[int, int, int]:
    f = jdn + 1401
    if jdn >= _CUTOVER_JDN:
        f += (((4 * jdn + 274277) // 146097) * 3) // 4 - 38
    e = 4 * f + 3
    h = 5 * ((e % 1461) // 4) + 2
    day = (h % 153) // 5 + 1
    month = (h // 153 + 2) % 12 + 1
    return e // 1461 - 4716 + (12 + 2 - month) // 12, month, day


def _fields_of(local_ms: int) -> dict[str, int]:
    days, in_day = divmod(local_ms, _DAY)
    jdn = days + _EPOCH_JDN
    year, month, day = _civil(jdn)
    hour_of_day = in_day // _HOUR
    return {"year": year, "month": month - 1, "day": day, "weekday": (jdn + 1) % 7 + 1,
            "hour_of_day": hour_of_day, "hour": hour_of_day % 12, "ampm": hour_of_day // 12,
            "minute": in_day // 60_000 % 60, "second": in_day // 1000 % 60,
            "millisecond": in_day % 1000}


def _century_start() -> tuple[int, int]:
    """SimpleDateFormat's default century start: now, 80 years back (year and ms)."""
    now = int(time.time() * 1000)
    f = _fields_of(now)
    year, month, day = f["year"] - 80, f["month"] + 1, f["day"]
    if month == 2 and day == 29 and not (year % 4 == 0 and (year % 100 != 0 or year % 400 == 0)):
        day = 28  # Calendar.add pins the day to the month's end
    ms = (_jdn(year, month, day, year < 1582) - _EPOCH_JDN) * _DAY + now % _DAY
    return year, ms


def _establish(set_fields: dict[str, int], stamps: dict[str, int]) -> int:
    """GregorianCalendar.getTime for the fields parsed, non-lenient (ValueError if refused)."""
    for name, value in set_fields.items():
        low, high = _RANGES[name]
        if not low <= value <= high:
            raise DateValueError(f"{_LABEL[name]} {value} is out of range")
    year = set_fields.get("year", 1970)
    month = set_fields.get("month", 0) + 1
    day = set_fields.get("day", 1)
    unset = -1
    hour_of_day_stamp = stamps.get("hour_of_day", unset)
    hour_stamp = (max(stamps["hour"], stamps["ampm"]) if "hour" in stamps and "ampm" in stamps
                  else unset)
    best = max(hour_stamp, hour_of_day_stamp)
    if best == unset:
        best = max(stamps.get("hour", unset), stamps.get("ampm", unset))
    if best != unset and best == hour_of_day_stamp:
        hours = set_fields["hour_of_day"]
    else:
        hours = set_fields.get("hour", 0) + 12 * set_fields.get("ampm", 0)
    in_day = ((hours * 60 + set_fields.get("minute", 0)) * 60
              + set_fields.get("second", 0)) * 1000 + set_fields.get("millisecond", 0)
    gregorian, julian = _jdn(year, month, day, False), _jdn(year, month, day, True)
    if year > 1582 or gregorian >= _CUTOVER_JDN:
        jdn = gregorian
    elif julian < _CUTOVER_JDN:
        jdn = julian
    else:
        raise DateValueError(f"{year}-{month:02d}-{day:02d} does not exist (the Gregorian "
                             "calendar begins on 1582-10-15)")
    local = (jdn - _EPOCH_JDN) * _DAY + in_day
    ms = local - set_fields.get("zone", 0)
    if not -_LONG <= ms < _LONG:
        raise DateValueError("the date is beyond what a Java long holds")
    back = _fields_of(local)
    for name, value in set_fields.items():
        if name != "zone" and back[name] != value:
            if name == "day" or (name == "month" and "day" in set_fields):
                raise DateValueError(f"{year}-{month:02d}-{day:02d} is not a date")
            raise DateValueError(f"{_LABEL[name]} {_shown(name, value)} does not agree with "
                                 f"the rest of the date ({_shown(name, back[name])})")
    return ms


_LABEL = {"year": "year", "month": "month", "day": "day", "weekday": "day of the week",
          "ampm": "AM/PM", "hour": "hour (K/h)", "hour_of_day": "hour", "minute": "minute",
          "second": "second", "millisecond": "millisecond", "zone": "zone offset (ms)"}


def _shown(name: str, value: int) -> str:
    if name == "weekday":
        return _WEEKDAYS[value - 1]
    if name == "ampm":
        return _AMPM[value]
    return str(value + 1 if name == "month" else value)


# --- parsing -------------------------------------------------------------------------------

def _int32(value: int) -> int:
    return (value + 2 ** 31) % 2 ** 32 - 2 ** 31


def _digit(ch: str) -> int:
    return unicodedata.decimal(ch, -1)


def _digits(text: str, i: int) -> int:
    while i < len(text) and _digit(text[i]) >= 0:
        i += 1
    return i


def _java_number(text: str, i: int) -> tuple[int, int] | None:
    """DecimalFormat.parse, integers only, then Number.intValue(): (value, end) or None."""
    if text.startswith("NaN", i):
        return 0, i + 3  # Double.NaN, whose intValue is 0
    negative = text.startswith("-", i)
    start = i + negative
    end = _digits(text, start)
    if end == start:
        return None  # no digits (Java's infinity sign ends here too: no int holds it)
    mantissa = int("".join(str(_digit(ch)) for ch in text[start:end]))
    exponent = 0
    if text.startswith("E", end):
        e_start = end + 1 + text.startswith("-", end + 1)
        e_end = _digits(text, e_start)
        if e_end > e_start:
            e_value = int("".join(str(_digit(ch)) for ch in text[e_start:e_end]))
            if e_value < _LONG:  # DigitList.fitsIntoLong, then Java's (int) cast
                exponent = _int32(-e_value if text[end + 1] == "-" else e_value)
                end = e_end
    if mantissa == 0:
        return 0, end  # Long 0, or Double -0.0: intValue 0 either way
    if exponent == 0 and mantissa < _LONG:
        return _int32(-mantissa if negative else mantissa), end  # a Long: intValue wraps
    if exponent > 400:
        return (-2 ** 31 if negative else 2 ** 31 - 1), end
    value = Fraction(-mantissa if negative else mantissa) * Fraction(10) ** exponent
    if value.denominator == 1 and -_LONG <= value < _LONG:
        return _int32(int(value)), end  # a Long: intValue wraps
    if abs(value) >= 2 ** 31:  # a Double: intValue saturates
        return (-2 ** 31 if value < 0 else 2 ** 31 - 1), end
    return int(float(value)), end  # a Double, truncated toward zero


def _match_name(text: str, i: int, names: tuple[str, ...]) -> tuple[int, int] | None:
    """DateFormatSymbols names, case-insensitive, the longest match: (index, end) or None."""
    best = None
    for k, name in enumerate(names):
        piece = text[i:i + len(name)]
        if len(piece) == len(name) and all(
                a == b or a.upper() == b.upper() or a.lower() == b.lower()
                for a, b in zip(piece, name)) and (best is None or len(name) > len(names[best])):
            best = k
    return None if best is None else (best, i + len(names[best]))


def _numeric_zone(text: str, i: int, sign: int, count: int, colon: bool
                  ) -> tuple[int, int] | None:
    """SimpleDateFormat.subParseNumericZone: (offset ms, end) or None."""
    def digit(k: int) -> int:
        return ord(text[k]) - 48 if k < len(text) and "0" <= text[k] <= "9" else -1

    if digit(i) < 0:
        return None
    hours, i = digit(i), i + 1
    if digit(i) >= 0:
        hours, i = hours * 10 + digit(i), i + 1
    elif count > 0 or not colon:
        return None
    if hours > 23:
        return None
    minutes = 0
    if count != 1:
        if colon:
            if i >= len(text) or text[i] != ":":
                return None
            i += 1
        if digit(i) < 0 or digit(i + 1) < 0:
            return None
        minutes = digit(i) * 10 + digit(i + 1)
        i += 2
        if minutes > 59:
            return None
    return sign * (hours * 60 + minutes) * 60_000, i


class _Fields(dict):
    """Calendar fields as parsed, remembering which the last field set."""

    def __init__(self) -> None:
        super().__init__()
        self.assigned: list[str] = []

    def __setitem__(self, name: str, value: int) -> None:
        super().__setitem__(name, value)
        self.assigned.append(name)


def _sub_parse(text: str, start: int, f: _Field, obey_count: bool, fields: dict[str, int],
               ambiguous: list[bool]) -> int | None:
    """SimpleDateFormat.subParse for one field: the index after it, or None."""
    i = start
    while i < len(text) and text[i] in " \t":
        i += 1
    if i >= len(text):
        return None
    actual = i
    if f.numeric:
        if obey_count and start + f.count > len(text):
            return None
        number = _java_number(text[:start + f.count] if obey_count else text, actual)
        if number is None:
            return None
        value, end = number
        letter = f.letter
        if letter == "y":
            if (f.count <= 2 and end - actual == 2 and _digit(text[actual]) >= 0
                    and _digit(text[actual + 1]) >= 0):
                century_year = _century_start()[0]
                ambiguous[0] = value == century_year % 100
                value += century_year // 100 * 100 + (100 if value < century_year % 100 else 0)
            fields["year"] = value
        elif letter in "ML":
            fields["month"] = value - 1
        elif letter == "k":
            if not 1 <= value <= 24:
                return None
            fields["hour_of_day"] = 0 if value == 24 else value
        elif letter == "h":
            if not 1 <= value <= 12:
                return None
            fields["hour"] = 0 if value == 12 else value
        else:
            fields[{"d": "day", "H": "hour_of_day", "K": "hour", "m": "minute", "s": "second",
                    "S": "millisecond"}[letter]] = value
        return end
    if f.letter in "ML":
        # Names are matched where the field starts, before any space is skipped, as Java does.
        found = _match_name(text, start, _MONTHS) or _match_name(text, start, _SHORT_MONTHS)
        if found is None:
            return None
        fields["month"] = found[0]
        return found[1]
    if f.letter == "E":
        found = _match_name(text, start, _WEEKDAYS) or _match_name(text, start, _SHORT_WEEKDAYS)
        if found is None:
            return None
        fields["weekday"] = found[0] + 1
        return found[1]
    if f.letter == "a":
        found = _match_name(text, start, _AMPM)
        if found is None:
            return None
        fields["ampm"] = found[0]
        return found[1]
    ch = text[actual]
    if f.letter == "X":
        if ch == "Z":
            fields["zone"] = 0
            return actual + 1
        if ch not in "+-":
            return None
        zone = _numeric_zone(text, actual + 1, 1 if ch == "+" else -1, f.count, f.count == 3)
    elif ch in "+-":  # Z: RFC 822, +hhmm
        zone = _numeric_zone(text, actual + 1, 1 if ch == "+" else -1, 0, False)
    elif ch in "Gg" and text[start:start + 3].upper() == "GMT":
        i = start + 3
        if i < len(text) and text[i] in "+-":
            zone = _numeric_zone(text, i + 1, 1 if text[i] == "+" else -1, 0, True)
        else:
            zone = 0, i
    elif text[actual:actual + 3].upper() in ("GMT", "UTC"):
        zone = 0, actual + 3  # Java's zone-name table has both; semrob reads no other name
    else:
        return None
    if zone is None:
        return None
    fields["zone"] = zone[0]
    return zone[1]


def parse_date(text: str, pattern: str | None = None) -> int:
    """``text`` read as Weka reads a date of ``pattern``: ms since the epoch (UTC if no zone).

    Raises DatePatternError for a pattern semrob does not read, DateValueError for a value the
    pattern does not read.
    """
    compiled = compile_pattern(pattern)
    fields = _Fields()
    stamps: dict[str, int] = {}
    ambiguous = [False]
    i = 0
    for k, part in enumerate(compiled):
        if isinstance(part, str):
            if not text.startswith(part, i):
                raise DateValueError(_mismatch(text, i, f"{part!r}"))
            i += len(part)
            continue
        following = compiled[k + 1] if k + 1 < len(compiled) else None
        obey = isinstance(following, _Field) and following.numeric
        end = _sub_parse(text, i, part, obey, fields, ambiguous)
        if end is None:
            raise DateValueError(_mismatch(text, i, part.letter * part.count))
        for name in fields.assigned:
            stamps[name] = k  # the latest field set wins where two resolve the hour
        fields.assigned.clear()
        i = end
    if i == 0:
        raise DateValueError("nothing in it matches the pattern")
    ms = _establish(fields, stamps)
    if ambiguous[0] and ms < _century_start()[1]:
        fields["year"] += 100
        ms = _establish(fields, stamps)
    return ms


def _mismatch(text: str, i: int, expected: str) -> str:
    if i >= len(text):
        return f"it ends where the pattern expects {expected}"
    return f"at character {i + 1} the pattern expects {expected}"


# --- formatting ----------------------------------------------------------------------------

def format_date(ms: int, pattern: str | None = None) -> str:
    """``ms`` written in ``pattern`` as SimpleDateFormat writes it, in UTC (years 1 and on)."""
    compiled = compile_pattern(pattern)
    f = _fields_of(ms)
    if f["year"] < 1:
        raise DateValueError(f"{ms} ms is before year 1, which a pattern without G cannot "
                             "write")
    out: list[str] = []
    for part in compiled:
        if isinstance(part, str):
            out.append(part)
            continue
        letter, count = part.letter, part.count
        if letter == "y":
            out.append(f"{f['year'] % 100:02d}" if count == 2 else f"{f['year']:0{count}d}")
        elif letter in "ML":
            out.append(_MONTHS[f["month"]] if count >= 4 else _SHORT_MONTHS[f["month"]]
                       if count == 3 else f"{f['month'] + 1:0{count}d}")
        elif letter == "E":
            out.append(_WEEKDAYS[f["weekday"] - 1] if count >= 4
                       else _SHORT_WEEKDAYS[f["weekday"] - 1])
        elif letter == "a":
            out.append(_AMPM[f["ampm"]])
        elif letter == "Z":
            out.append("+0000")
        elif letter == "X":
            out.append("Z")
        else:
            value = {"d": f["day"], "H": f["hour_of_day"], "k": f["hour_of_day"] or 24,
                     "K": f["hour"], "h": f["hour"] or 12, "m": f["minute"], "s": f["second"],
                     "S": f["millisecond"]}[letter]
            out.append(f"{value:0{count}d}")
    return "".join(out)
