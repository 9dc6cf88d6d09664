"""Weka's ARFF format, read and written, so semrob's C4.5 and Weka's J48 can share one file.

A file is a header (``@relation``, one ``@attribute`` per column, ``@data``) and then one row per
line, comma separated. Keywords and type names are case-insensitive; ``%`` starts a comment
anywhere outside quotes. Attribute types: ``numeric``/``real``/``integer`` (all read as float),
nominal ``{a, b, 'c d'}``, ``string`` and ``date [pattern]``. A date value is read as Weka reads
it, with Java's SimpleDateFormat (non-lenient; default pattern ``yyyy-MM-dd'T'HH:mm:ss``), into
milliseconds since 1970-01-01T00:00:00Z as a float, which is what a row holds; a date without a
zone is read as UTC (Weka uses the JVM's zone). :mod:`semrob.datasets.java_dates` says which
pattern letters are read (others are refused) and how closely Java is followed.
Names and values may be quoted with ``'`` or ``"``, with backslash escapes inside quotes
(``\\'``, ``\\"``, ``\\\\``, ``\\t``, ``\\n``, ``\\r``, ``\\%``, and Java's ``\\a \\b \\f \\v`` and
octal ``\\101``). ``?`` unquoted is a missing value (None); quoted ``'?'`` is the text ``?``.
A numeric value is read as Java's Double.valueOf reads it (``1d``, ``0x1p3``, ``Infinity``;
``NaN`` is a missing value, as in Weka).

Quirks of the format this reader follows as Weka does: whitespace separates values as well as
commas (``1 2 3`` is a row of three); sparse rows ``{0 1, 3 a}`` give ``index value`` pairs with
0-based indices in increasing order, and every attribute left out is 0 when numeric or the first
declared value when nominal (a date: 0, the epoch). A string attribute left out has no defined
value (Weka stores an index into a string table that the file does not show), so that is an error
here rather than a guess. A row may end with an instance weight in braces, as Weka writes it
(``1,a,{0.5}`` or ``{0 1, 1 a} {2}``); commas after the end of a row shift nothing and
are skipped, as Weka skips them, and so is a line of commas alone. A comma before a row's first
value or next to another is refused: Weka skips it too, which shifts the values after it. A weight must be a finite number of at least 0 (Weka also
takes negative weights, which have no meaning to a learner, and skips ones it cannot read).
Relational attributes are not supported and are refused with a clear error.

Every error is one :class:`~semrob.errors.DatasetError` whose ``where`` is ``file:line`` or
``file:line:attribute`` (lines are 1-based lines of the file). The writer quotes exactly when
needed and writes a date in its attribute's pattern (in UTC), refusing one the pattern cannot
hold exactly, so ``parse_arff(format_arff(d)) == d`` for every valid ``d``.
"""

from __future__ import annotations

import contextlib
import gc
import itertools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from semrob.datasets.files import read_text
from semrob.datasets.java_dates import (DatePatternError, DateValueError, compile_pattern,
                                        format_date, parse_date)
from semrob.errors import DatasetError

KINDS = ("numeric", "nominal", "string", "date")
_NUMERIC_TYPES = {"numeric", "real", "integer"}
# Weka reads a number with Java's Double.valueOf, so ARFF numbers are Java's: decimals with an
# optional type suffix (1d, 2.5f), hexadecimal floats (0x1p3), NaN and Infinity (exactly so),
# with what Java trims (every character up to the space) around them. Python's float() also
# takes "1_000", "inf" and digits of other scripts, which Weka refuses.
_JAVA_DECIMAL = re.compile(r"[+-]?(?:NaN|Infinity)|[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
                           r"[fFdD]?", re.ASCII)
_JAVA_HEX = re.compile(r"[+-]?0[xX](?:[0-9a-fA-F]+\.?|[0-9a-fA-F]*\.[0-9a-fA-F]+)[pP][+-]?\d+"
                       r"[fFdD]?", re.ASCII)
_JAVA_TRIMMED = "".join(map(chr, range(33)))


def java_double(text: str) -> float | None:
    """A number as Java's Double.valueOf reads it, or None where it refuses the text."""
    text = text.strip(_JAVA_TRIMMED)
    if _JAVA_DECIMAL.fullmatch(text):
        return float(text.rstrip("fFdD").replace("Infinity", "inf"))
    if _JAVA_HEX.fullmatch(text):
        try:
            return float.fromhex(text.rstrip("fFdD") if text[-1] in "fFdD" else text)
        except OverflowError:  # Java rounds past Double.MAX_VALUE to Infinity, as for 1e309
            return -math.inf if text.startswith("-") else math.inf
    return None
# Java's StreamTokenizer, which Weka reads quoted text with: these letters, octal escapes
# (\101 is A), and any other character standing for itself.
_ESCAPES = {"a": "\a", "b": "\b", "f": "\f", "n": "\n", "r": "\r", "t": "\t", "v": "\v"}
_OCTAL = re.compile(r"[0-3][0-7]{0,2}|[4-7][0-7]?")
_QUOTE_ESCAPES = {"\\": "\\\\", "'": "\\'", "\t": "\\t", "\n": "\\n", "\r": "\\r"}
_SPECIAL = set("'\"\\%,{}")


@dataclass(frozen=True)
class Attribute:
    """One ARFF column: its name, kind, nominal values and date format."""

    name: str
    kind: str  # one of KINDS
    values: tuple[str, ...] = ()  # the declared values of a nominal attribute, in order
    date_format: str | None = None  # the pattern written after ``date``, if any

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise DatasetError(f"attribute kind must be one of {', '.join(KINDS)}, "
                               f"not {self.kind!r}", where=f"attribute {self.name!r}")
        if self.kind == "nominal" and not self.values:
            raise DatasetError("a nominal attribute needs at least one value",
                               where=f"attribute {self.name!r}")
        if self.kind != "nominal" and self.values:
            raise DatasetError(f"only nominal attributes have values, not {self.kind}",
                               where=f"attribute {self.name!r}")
        if self.date_format is not None and self.kind != "date":
            raise DatasetError("only date attributes have a date format",
                               where=f"attribute {self.name!r}")
        if self.kind == "date":
            _check_date_pattern(self.name, self.date_format, f"attribute {self.name!r}")


def _check_date_pattern(name: str, pattern: str | None, where: str) -> None:
    try:
        compile_pattern(pattern)
    except DatePatternError as e:
        raise DatasetError(f"date attribute {name!r}: {e}", where=where) from None


@dataclass
class ArffData:
    """A relation: its name, its attributes, its rows (float, str or None per cell) and, when the
    file gives any, one instance weight per row (None: every row weighs 1)."""

    relation: str
    attributes: list[Attribute]
    rows: list[list] = field(default_factory=list)
    weights: list[float] | None = None

    @property
    def names(self) -> list[str]:
        """The attribute names, in column order."""
        return [a.name for a in self.attributes]

    def index_of(self, name: str) -> int:
        """The column index of the named attribute."""
        for i, attribute in enumerate(self.attributes):
            if attribute.name == name:
                return i
        raise DatasetError(f"no attribute {name!r}; the relation has: "
                           + ", ".join(repr(n) for n in self.names), where=self.relation)

    def attribute(self, name: str) -> Attribute:
        """The named attribute."""
        return self.attributes[self.index_of(name)]

    def column(self, name: str) -> list:
        """The values of the named attribute, one per row."""
        i = self.index_of(name)
        return [row[i] for row in self.rows]


# --- reading ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Token:
    text: str
    quoted: bool = False
    symbol: bool = False  # one of , { }

    def is_symbol(self, char: str) -> bool:
        return self.symbol and self.text == char


def _tokenise(line: str, where: str) -> list[_Token]:
    # Weka's tokenizer: characters up to ' ' are whitespace, ',' separates, '{' and '}' are
    # tokens of their own, '%' outside quotes starts a comment, and quotes may hold anything.
    tokens: list[_Token] = []
    word: list[str] = []
    i, n = 0, len(line)

    def end_word() -> None:
        if word:
            tokens.append(_Token("".join(word)))
            word.clear()

    while i < n:
        ch = line[i]
        if ch <= " ":
            end_word()
        elif ch in ",{}":
            end_word()
            tokens.append(_Token(ch, symbol=True))
        elif ch == "%":
            break
        elif ch in "'\"":
            end_word()
            text, i = _quoted(line, i, where)
            tokens.append(_Token(text, quoted=True))
            continue
        else:
            word.append(ch)
        i += 1
    end_word()
    return tokens


def _quoted(line: str, start: int, where: str) -> tuple[str, int]:
    quote = line[start]
    out: list[str] = []
    i = start + 1
    while i < len(line):
        ch = line[i]
        if ch == "\\" and i + 1 < len(line):
            octal = _OCTAL.match(line, i + 1)
            if octal:
                out.append(chr(int(octal.group(), 8)))
                i = octal.end()
                continue
            nxt = line[i + 1]
            out.append(_ESCAPES.get(nxt, nxt))
            i += 2
            continue
        if ch == quote:
            return "".join(out), i + 1
        out.append(ch)
        i += 1
    raise DatasetError(f"unterminated {quote} quote", where=where)


def read_arff(path: Path | str) -> ArffData:
    """Read an ARFF file."""
    path = Path(path)
    text = read_text(path)
    return parse_arff(text, name=str(path))


def parse_arff(text: str, name: str = "<string>") -> ArffData:
    """Parse ARFF text; ``name`` is the file name errors report."""
    relation: str | None = None
    attributes: list[Attribute] = []
    declared_at: dict[str, int] = {}
    in_data = False
    # split("\n"), not splitlines(): a quoted value may hold \x0b, \x1c or \u2028.
    lines = text.replace("\r\n", "\n").split("\n")
    for lineno, line in enumerate(lines, 1):
        where = f"{name}:{lineno}"
        tokens = _tokenise(line, where)
        if not tokens:
            continue
        keyword = tokens[0].text.lower() if not tokens[0].quoted else ""
        if keyword == "@relation":
            if relation is not None:
                raise DatasetError("a second @relation", where=where)
            if len(tokens) != 2 or tokens[1].symbol:
                raise DatasetError("@relation takes one name (quote it if it has spaces)",
                                   where=where)
            relation = tokens[1].text
        elif keyword == "@attribute":
            if relation is None:
                raise DatasetError("@attribute before @relation", where=where)
            attribute = _parse_attribute(tokens[1:], where)
            if attribute.name in declared_at:
                raise DatasetError(f"duplicate attribute name {attribute.name!r} (first declared "
                                   f"at line {declared_at[attribute.name]})", where=where)
            declared_at[attribute.name] = lineno
            attributes.append(attribute)
        elif keyword == "@data":
            if relation is None:
                raise DatasetError("@data before @relation", where=where)
            if not attributes:
                raise DatasetError("@data before any @attribute", where=where)
            if len(tokens) > 1:
                raise DatasetError("@data must stand on its own line", where=where)
            in_data = True
            break
        elif attributes and not tokens[0].text.startswith("@"):
            raise DatasetError(f"missing @data before the first row (found {tokens[0].text!r} "
                               "where @attribute or @data was expected)", where=where)
        else:
            raise DatasetError(f"expected @relation, @attribute or @data, not "
                               f"{tokens[0].text!r}", where=where)
    if relation is None:
        raise DatasetError("no @relation: not an ARFF file", where=name)
    if not in_data:
        raise DatasetError("missing @data section", where=name)
    with _no_cycle_collection():
        try:
            rows, weights = _read_data(lines, lineno, attributes, name, by_column=True)
        except DatasetError:  # the first error in the file is the line-by-line reading's to say
            rows, weights = _read_data(lines, lineno, attributes, name, by_column=False)
    return ArffData(relation=relation, attributes=attributes, rows=rows, weights=weights)


@contextlib.contextmanager
def _no_cycle_collection():
    """Python's cycle collector paused: rows are lists of numbers and strings, which make no
    cycles, and a million of them set it off so often that it took half the reading time."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def _read_data(lines: list[str], data_at: int, attributes: list[Attribute], name: str, *,
               by_column: bool) -> tuple[list[list], list[float] | None]:
    """The rows after the ``@data`` line (line ``data_at``), and their weights, or None when no
    row gives one.

    ``by_column`` reads a plain row's values (``_PLAIN_ROW``) a column at a time, after every
    line is read: fastest, but an error in it may not be the file's first, so a caller that
    meets one reads again line by line, which stops at the first."""
    if by_column:
        rows = _bare_rows(lines[data_at:], data_at, attributes, name)
        if rows is not None:
            return rows, None
    rows: list[list | None] = []
    weights: list[float] = []
    weighted = False
    plain: list[list[str]] = []  # by column: the words of each plain row, whose place ...
    plain_at: list[int] = []  # ... in ``rows`` is kept for its values
    plain_lineno: list[int] = []
    for lineno in range(data_at + 1, len(lines) + 1):
        line = lines[lineno - 1]
        if _PLAIN_ROW.fullmatch(line):
            words = _PLAIN_WORD.findall(line)
            if len(words) == len(attributes):
                if by_column:
                    plain.append(words)
                    plain_at.append(len(rows))
                    plain_lineno.append(lineno)
                    rows.append(None)
                else:
                    rows.append([_cell(word, False, attribute, i, name, lineno)
                                 for i, (word, attribute) in enumerate(zip(words, attributes))])
                weights.append(1.0)
                continue
        where = f"{name}:{lineno}"
        tokens = _tokenise(line, where)
        if all(t.is_symbol(",") for t in tokens):  # a line of commas alone is blank to Weka
            continue
        tokens, weight = _weight(tokens, where)
        rows.append(_parse_row(tokens, attributes, name, lineno))
        weights.append(1.0 if weight is None else weight)
        weighted = weighted or weight is not None
    if plain:
        columns = [_column([words[i] for words in plain], attribute, i, name, plain_lineno)
                   for i, attribute in enumerate(attributes)]
        for at, values in zip(plain_at, zip(*columns)):
            rows[at] = list(values)
    return rows, weights if weighted else None


# A data section that only commas and line ends separate, with no quotes, comments, braces or
# empty values: split at once, each line's words are what the tokeniser would give.
_NOT_BARE = re.compile(r"[\x00-\x09\x0b-\x20'\"%{}]")


def _bare_rows(lines: list[str], data_at: int, attributes: list[Attribute],
               name: str) -> list[list] | None:
    """The rows of a data section in which ``_NOT_BARE`` finds nothing, no value is empty and
    every line holds one value per attribute, read a column at a time; else None."""
    while lines and not lines[-1]:  # the file's last line end, and blank lines after it
        lines = lines[:-1]
    block = "\n".join(lines)
    if (_NOT_BARE.search(block) or ",," in block or ",\n" in block or "\n," in block
            or block.startswith(",") or block.endswith(",")):
        return None
    filled = list(filter(None, lines))
    if not filled:
        return []
    if set(map(str.count, filled, itertools.repeat(","))) - {len(attributes) - 1}:
        return None
    linenos: Sequence[int] = (range(data_at + 1, data_at + 1 + len(lines)) if len(filled) ==
                              len(lines) else [data_at + 1 + i for i, l in enumerate(lines) if l])
    words = ",".join(filled).split(",")
    n = len(attributes)
    columns = [_column(words[i::n], attribute, i, name, linenos)
               for i, attribute in enumerate(attributes)]
    return list(map(list, zip(*columns)))


# What a plain number is written with: Python's float() then reads exactly what Java's
# Double.valueOf reads, to the same double (no "_", "inf", "nan", other scripts' digits or
# spaces, which float() alone would take).
_NOT_PLAIN_NUMBER = re.compile(r"[^0-9+\-.eE?\n]")


def _column(texts: list[str], attribute: Attribute, index: int, name: str,
            linenos: Sequence[int]) -> list:
    """The values of one column's unquoted words, read at once where they are all plain."""
    if attribute.kind == "numeric" and not _NOT_PLAIN_NUMBER.search("\n".join(texts)):
        try:
            return [None if text == "?" else float(text) for text in texts]
        except ValueError:
            pass  # read one by one below, to name the word that is not a number
    elif attribute.kind in ("nominal", "string"):
        found = set(texts)
        if attribute.kind == "string" or found <= {*attribute.values, "?"}:
            return [None if text == "?" else text for text in texts] if "?" in found else texts
    return [_cell(text, False, attribute, index, name, lineno)
            for text, lineno in zip(texts, linenos)]


# A row as most files write it: values that need no quotes, comma separated, no comment, no
# braces. Such a row's words are exactly what the tokeniser would give, so it is read without
# it (five times faster); any other line, and any row with the wrong number of values, goes
# through the tokeniser, which says what is wrong.
_PLAIN_ROW = re.compile(r"[\x00-\x20]*[^\x00-\x20,'\"%{}]+"
                        r"(?:[\x00-\x20]*,[\x00-\x20]*[^\x00-\x20,'\"%{}]+)*[\x00-\x20]*")
_PLAIN_WORD = re.compile(r"[^\x00-\x20,]+")


def _weight(tokens: list[_Token], where: str) -> tuple[list[_Token], float | None]:
    """A row's tokens without its trailing ``{weight}`` (and the commas before it), and the
    weight, or None when the row has none; commas after a closing brace are dropped."""
    # Commas after a closing brace (of a weight or a sparse row) end nothing: Weka's reader
    # takes a comma as white space there, as it does after a row's last value.
    end = len(tokens)
    while end > 1 and tokens[end - 1].is_symbol(","):
        end -= 1
    if end < len(tokens) and tokens[end - 1].is_symbol("}"):
        tokens = tokens[:end]
    if len(tokens) < 4 or not tokens[-1].is_symbol("}") or not tokens[-3].is_symbol("{"):
        return tokens, None
    value = tokens[-2]
    if value.symbol:
        return tokens, None
    rest = tokens[:-3]
    sparse = rest[0].is_symbol("{")
    # The commas before the weight: a dense row's last ones are its own to judge (one shifts
    # nothing, more may leave a value out); after a sparse row's brace they are white space.
    while rest[-1].is_symbol(",") and len(rest) > 1:
        rest = rest[:-1]
        if not sparse:
            break
    if not sparse and any(t.symbol and t.text in "{}" for t in rest):
        return tokens, None  # not a weight: the row's own error says what is wrong
    if sparse and not rest[-1].is_symbol("}"):
        return tokens, None
    number = java_double(value.text)
    if number is None:
        raise DatasetError(f"instance weight {value.text!r} is not a number", where=where)
    if not math.isfinite(number) or number < 0:
        raise DatasetError(f"instance weight {value.text!r} must be a finite number of at least "
                           "0", where=where)
    return rest, number


def _parse_attribute(tokens: list[_Token], where: str) -> Attribute:
    if not tokens or tokens[0].symbol:
        raise DatasetError("@attribute needs a name", where=where)
    name = tokens[0].text
    rest = tokens[1:]
    if not rest:
        raise DatasetError(f"attribute {name!r} has no type", where=where)
    if rest[0].is_symbol("{"):
        return Attribute(name, "nominal", _parse_nominal(name, rest, where))
    kind = rest[0].text.lower() if not rest[0].quoted and not rest[0].symbol else rest[0].text
    if kind in _NUMERIC_TYPES or kind == "string":
        if len(rest) > 1:
            raise DatasetError(f"unexpected {rest[1].text!r} after the type of attribute "
                               f"{name!r}", where=where)
        return Attribute(name, "string" if kind == "string" else "numeric")
    if kind == "date":
        if len(rest) > 2 or (len(rest) == 2 and rest[1].symbol):
            raise DatasetError(f"date attribute {name!r} takes at most one format (quote it)",
                               where=where)
        pattern = rest[1].text if len(rest) == 2 else None
        _check_date_pattern(name, pattern, where)  # here first, to name the line
        return Attribute(name, "date", date_format=pattern)
    if kind == "relational":
        raise DatasetError(f"relational attribute {name!r} is not supported", where=where)
    raise DatasetError(f"unknown type {rest[0].text!r} for attribute {name!r} (expected numeric, "
                       "real, integer, string, date or {nominal values})", where=where)


def _parse_nominal(name: str, tokens: list[_Token], where: str) -> tuple[str, ...]:
    if not tokens[-1].is_symbol("}"):
        raise DatasetError(f"nominal values of attribute {name!r} must end with '}}'",
                           where=where)
    values: list[str] = []
    expect_value = True
    for token in tokens[1:-1]:
        if token.is_symbol(","):
            if expect_value:
                raise DatasetError(f"empty nominal value in attribute {name!r}", where=where)
            expect_value = True
        elif token.symbol:
            raise DatasetError(f"unexpected {token.text!r} in the values of attribute {name!r}",
                               where=where)
        else:
            if token.text in values:
                raise DatasetError(f"nominal value {token.text!r} declared twice in attribute "
                                   f"{name!r}", where=where)
            values.append(token.text)
            expect_value = False
    if not values:
        raise DatasetError(f"nominal attribute {name!r} declares no values", where=where)
    if expect_value:
        raise DatasetError(f"empty nominal value in attribute {name!r}", where=where)
    return tuple(values)


def _parse_row(tokens: list[_Token], attributes: list[Attribute], name: str,
               lineno: int) -> list:
    where = f"{name}:{lineno}"
    if tokens[0].is_symbol("{"):
        return _parse_sparse_row(tokens, attributes, name, lineno)
    if any(t.is_symbol("{") for t in tokens):
        raise DatasetError("unexpected '{' in a row (an instance weight is one number in braces "
                           "at the end of the row)", where=where)
    if any(t.is_symbol("}") for t in tokens):
        raise DatasetError("unexpected '}' in a row", where=where)
    # Commas after the last value shift nothing (Weka's reader skips them, as it skips any
    # comma); after fewer values Weka would read on into the next line, so they are refused.
    end = len(tokens)
    while end > 1 and tokens[end - 1].is_symbol(","):
        end -= 1
    trailing = end < len(tokens)
    cells: list[_Token] = []
    expect_value = True
    for token in tokens[:end]:
        if token.is_symbol(","):
            if expect_value:
                raise DatasetError(f"empty value after {len(cells)} values (write ? for a "
                                   "missing value)", where=where)
            expect_value = True
        else:
            cells.append(token)
            expect_value = False
    if trailing and len(cells) != len(attributes):
        raise DatasetError("the row ends with a comma", where=where)
    if len(cells) != len(attributes):
        raise DatasetError(f"{len(cells)} values, but the header declares {len(attributes)} "
                           "attributes", where=where)
    return [_value(cell, attribute, i, name, lineno)
            for i, (cell, attribute) in enumerate(zip(cells, attributes))]


def _parse_sparse_row(tokens: list[_Token], attributes: list[Attribute], name: str,
                      lineno: int) -> list:
    where = f"{name}:{lineno}"
    try:
        close = next(i for i, t in enumerate(tokens) if t.is_symbol("}"))
    except StopIteration:
        raise DatasetError("sparse row has no closing '}'", where=where) from None
    if close != len(tokens) - 1:
        raise DatasetError(f"unexpected {tokens[close + 1].text!r} after a sparse row (an "
                           "instance weight is one number in braces at the end of the row)",
                           where=where)
    given: dict[int, _Token] = {}
    entries: list[list[_Token]] = [[]]
    for token in tokens[1:close]:
        if token.is_symbol(","):
            entries.append([])
        elif token.symbol:
            raise DatasetError(f"unexpected {token.text!r} in a sparse row", where=where)
        else:
            entries[-1].append(token)
    if entries == [[]]:
        entries = []
    last = -1
    for entry in entries:
        if len(entry) != 2 or entry[0].quoted or not entry[0].text.isdecimal():
            shown = " ".join(t.text for t in entry)
            raise DatasetError(f"sparse entry {shown!r} is not '<index> <value>'", where=where)
        index = int(entry[0].text)
        if index >= len(attributes):
            raise DatasetError(f"sparse index {index} is past the last attribute "
                               f"({len(attributes) - 1})", where=where)
        if index <= last:
            raise DatasetError(f"sparse indices must increase ({index} after {last})",
                               where=where)
        last = index
        given[index] = entry[1]
    row: list = []
    for i, attribute in enumerate(attributes):
        if i in given:
            row.append(_value(given[i], attribute, i, name, lineno))
        elif attribute.kind in ("numeric", "date"):  # a date's 0 is the epoch, as in Weka
            row.append(0.0)
        elif attribute.kind == "nominal":
            row.append(attribute.values[0])
        else:
            raise DatasetError(f"sparse row leaves out {attribute.kind} attribute "
                               f"{attribute.name!r}, whose value is then undefined",
                               where=f"{where}:{attribute.name}")
    return row


def _value(token: _Token, attribute: Attribute, index: int, name: str, lineno: int):
    return _cell(token.text, token.quoted, attribute, index, name, lineno)


def _cell(text: str, quoted: bool, attribute: Attribute, index: int, name: str, lineno: int):
    """The value a cell's text gives in the column of ``attribute`` (its ``index``)."""
    if text == "?" and not quoted:
        return None
    if attribute.kind == "numeric":
        number = java_double(text)
        if number is None:
            raise _cell_error(f"{text!r} is not a number", attribute, index, name, lineno)
        return None if math.isnan(number) else number  # Weka's missing value is NaN
    if attribute.kind == "date":
        try:
            return float(parse_date(text, attribute.date_format))
        except DateValueError as e:
            raise _cell_error(f"{text!r} is not a date of the pattern "
                              f"{_pattern_shown(attribute)}", attribute, index, name, lineno,
                              f": {e}") from None
    if attribute.kind == "nominal" and text not in attribute.values:
        raise _cell_error(f"{text!r} is not one of the values "
                          f"{{{', '.join(attribute.values)}}}", attribute, index, name, lineno)
    return text


def _cell_error(what: str, attribute: Attribute, index: int, name: str, lineno: int,
                why: str = "") -> DatasetError:
    return DatasetError(f"{what} (column {index + 1}, attribute {attribute.name!r}){why}",
                        where=f"{name}:{lineno}:{attribute.name}")


def _pattern_shown(attribute: Attribute) -> str:
    pattern = attribute.date_format
    return "yyyy-MM-dd'T'HH:mm:ss (the default)" if pattern is None else repr(pattern)


# --- writing ---------------------------------------------------------------------------------

def quote(text: str) -> str:
    """``text`` as an ARFF token: quoted (with escapes) exactly when it would not read back."""
    if text and text != "?" and not any(ch <= " " or ch in _SPECIAL for ch in text):
        return text
    return "'" + "".join(_QUOTE_ESCAPES.get(ch, ch) for ch in text) + "'"


def _format_number(value: float) -> str:
    if value.is_integer() and abs(value) < 2 ** 53 and math.copysign(1.0, value) > 0:
        return str(int(value))  # "3", as Weka writes it, not "3.0"
    if math.isinf(value):
        return "Infinity" if value > 0 else "-Infinity"  # as Java reads it back
    return repr(value)  # shortest text that reads back to the same float


def format_arff(data: ArffData) -> str:
    """The ARFF text of a relation (rows checked against the attributes)."""
    names = [a.name for a in data.attributes]
    if not names:
        raise DatasetError("a relation needs at least one attribute", where=data.relation)
    if len(set(names)) != len(names):
        duplicate = next(n for n in names if names.count(n) > 1)
        raise DatasetError(f"duplicate attribute name {duplicate!r}", where=data.relation)
    lines = [f"@relation {quote(data.relation)}", ""]
    for attribute in data.attributes:
        if attribute.kind == "nominal":
            kind = "{" + ",".join(quote(v) for v in attribute.values) + "}"
        elif attribute.kind == "date" and attribute.date_format is not None:
            kind = f"date {quote(attribute.date_format)}"
        else:
            kind = attribute.kind
        lines.append(f"@attribute {quote(attribute.name)} {kind}")
    lines += ["", "@data"]
    if data.weights is not None and len(data.weights) != len(data.rows):
        raise DatasetError(f"{len(data.weights)} instance weights for {len(data.rows)} rows",
                           where=data.relation)
    for r, row in enumerate(data.rows):
        if len(row) != len(data.attributes):
            raise DatasetError(f"{len(row)} values for {len(data.attributes)} attributes",
                               where=f"{data.relation} row {r}")
        line = ",".join(_format_value(v, a, f"{data.relation} row {r}")
                        for v, a in zip(row, data.attributes))
        if data.weights is not None:
            line += ",{" + _format_weight(data.weights[r], f"{data.relation} row {r}") + "}"
        lines.append(line)
    return "\n".join(lines) + "\n"


def _is_number(value) -> bool:
    """A Python or numpy number, and not a bool (which Python counts as an int)."""
    return not isinstance(value, bool) and isinstance(value, (int, float, np.integer,
                                                              np.floating))


def _format_weight(weight, where: str) -> str:
    if not _is_number(weight) or not math.isfinite(weight) or weight < 0:
        raise DatasetError(f"instance weight {weight!r} is not a finite number of at least 0",
                           where=where)
    return _format_number(float(weight))


def _format_value(value, attribute: Attribute, where: str) -> str:
    if value is None:
        return "?"
    if attribute.kind == "numeric":
        if not _is_number(value):
            raise DatasetError(f"{value!r} is not a number (attribute {attribute.name!r})",
                               where=where)
        value = float(value)
        if math.isnan(value):
            raise DatasetError(f"NaN in numeric attribute {attribute.name!r}; use None for a "
                               "missing value", where=where)
        return _format_number(value)
    if attribute.kind == "date":
        return quote(_format_date_value(value, attribute, where))
    if not isinstance(value, str):
        raise DatasetError(f"{value!r} is not text (attribute {attribute.name!r})", where=where)
    if attribute.kind == "nominal" and value not in attribute.values:
        raise DatasetError(f"{value!r} is not a value of nominal attribute {attribute.name!r}",
                           where=where)
    return quote(value)


def _format_date_value(value, attribute: Attribute, where: str) -> str:
    if not _is_number(value):
        raise DatasetError(f"{value!r} is not a date, milliseconds since the epoch (attribute "
                           f"{attribute.name!r})", where=where)
    value = float(value)
    text = None
    if value.is_integer():
        try:
            text = format_date(int(value), attribute.date_format)
            exact = parse_date(text, attribute.date_format) == value
        except DateValueError:
            exact = False
    if text is None or not exact:
        raise DatasetError(f"date {value!r} ms cannot be written exactly in the pattern "
                           f"{_pattern_shown(attribute)} of attribute {attribute.name!r}",
                           where=where)
    return text


def write_arff(data: ArffData, path: Path | str) -> None:
    """Write a relation as an ARFF file (UTF-8, ``\\n`` line ends)."""
    text = format_arff(data)
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)


# --- arrays ----------------------------------------------------------------------------------

def to_arrays(data: ArffData, attributes: Sequence[str] | None = None
              ) -> tuple[np.ndarray, list[str]]:
    """Rows as a float matrix: numeric and date (ms) as is, nominal as the value's index, NaN
    where missing.

    ``attributes`` selects columns by name (default: every numeric, date and nominal attribute;
    string attributes have no float form and are refused when named). Weka's convention is
    that the class is the last attribute, ``class_index=-1``; :func:`to_xy` splits it off.
    """
    if attributes is None:
        chosen = [a.name for a in data.attributes if a.kind in ("numeric", "date", "nominal")]
    else:
        chosen = list(attributes)
    indices = [data.index_of(n) for n in chosen]
    X = np.empty((len(data.rows), len(indices)))
    for j, i in enumerate(indices):
        attribute = data.attributes[i]
        if attribute.kind not in ("numeric", "date", "nominal"):
            raise DatasetError(f"{attribute.kind} attribute {attribute.name!r} has no numeric "
                               "form", where=data.relation)
        X[:, j] = column_codes(data, i)
    return X, chosen


def column_codes(data: ArffData, i: int) -> np.ndarray:
    """Column ``i`` as floats: a number or date as it is, a nominal value as its index, NaN
    where missing."""
    attribute, rows = data.attributes[i], data.rows
    if attribute.kind != "nominal":
        return np.array([math.nan if row[i] is None else row[i] for row in rows],
                        dtype=np.float64)
    codes = {v: float(k) for k, v in enumerate(attribute.values)}
    codes[None] = math.nan
    try:
        return np.array([codes[row[i]] for row in rows], dtype=np.float64)
    except KeyError:
        r = next(r for r, row in enumerate(rows) if row[i] not in codes)
        raise DatasetError(f"{rows[r][i]!r} is not a value of nominal attribute "
                           f"{attribute.name!r}", where=f"{data.relation} row {r}") from None


def to_xy(data: ArffData, class_index: int = -1) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Features, class codes and feature names; the class is ``class_index`` (Weka: the last)."""
    if not -len(data.attributes) <= class_index < len(data.attributes):
        raise DatasetError(f"class index {class_index} is out of range for "
                           f"{len(data.attributes)} attributes", where=data.relation)
    target = data.attributes[class_index]
    features = [a.name for a in data.attributes
                if a is not target and a.kind in ("numeric", "date", "nominal")]
    X, names = to_arrays(data, features)
    y, _ = to_arrays(data, [target.name])
    return X, y[:, 0], names
