"""Prolog text from Python values: the one place semrob quotes atoms and strings.

Everything semrob sends to Prolog that holds a user's value (an IRI, a name, a literal) goes
through ``atom``/``string``/``term`` here, so no value can close a quote and inject a goal. The
round trip (Python text → quoted atom → Prolog's reader → the same text) is property-tested.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from semrob.errors import InvalidNameError

_ESCAPES = {"\\": "\\\\", "\n": "\\n", "\t": "\\t", "\r": "\\r", "\a": "\\a", "\b": "\\b",
            "\f": "\\f", "\v": "\\v", "\0": "\\x0\\"}


# Anything that needs a backslash in a quoted atom or string; most names have none of it.
# Text beyond ASCII is escaped too (\u00e4 for ä), so a file semrob writes reads the same
# whatever the locale of the swipl that loads it (under LANG=C, UTF-8 bytes are misread).
_NEEDS_ESCAPE = re.compile(r"[\\'\"\x00-\x1f\x7f-\U0010ffff]")


def _escape(text: str, quote: str) -> str:
    if _NEEDS_ESCAPE.search(text) is None:
        return text
    out = []
    for ch in text:
        if ch == quote:
            out.append("\\" + quote)
        elif ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif 0xD800 <= ord(ch) <= 0xDFFF:
            raise InvalidNameError(f"{text!r} holds a lone surrogate, which Prolog cannot read",
                                   where="prolog text")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\x{ord(ch):x}\\")
        elif ord(ch) < 0x7F:
            out.append(ch)
        elif ord(ch) <= 0xFFFF:  # \u and \U: SWI-Prolog misreads some long \x escapes
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(f"\\U{ord(ch):08x}")
    return "".join(out)


def atom(text: str) -> str:
    """A quoted Prolog atom whose name is exactly ``text``."""
    return "'" + _escape(text, "'") + "'"


def comment(text: str) -> str:
    """Text safe on one ``%`` comment line, in ASCII: what could end the line, or be misread
    outside a UTF-8 locale, is written as Python writes it escaped (``\\n``, ``\\xe4``)."""
    return "".join(c if c.isascii() and c.isprintable() else ascii(c)[1:-1] for c in text)


def string(text: str) -> str:
    """A double-quoted Prolog string (with the default ``double_quotes=codes`` off: string)."""
    return '"' + _escape(text, '"') + '"'


@dataclass(frozen=True)
class Var:
    """A Prolog variable; its name must be a valid variable name."""

    name: str

    def __post_init__(self) -> None:
        if not self.name or not (self.name[0].isupper() or self.name[0] == "_") or \
                not all(c.isalnum() or c == "_" for c in self.name):
            raise InvalidNameError(f"{self.name!r} is not a Prolog variable name",
                                   where="prolog variable")


@dataclass(frozen=True)
class Str:
    """A Python str meant as a Prolog string rather than an atom."""

    text: str


@dataclass(frozen=True)
class Compound:
    """A compound term ``functor(args...)``."""

    functor: str
    args: tuple[object, ...]


def compound(functor: str, *args: object) -> Compound:
    """Build a compound term value."""
    return Compound(functor, tuple(args))


def term(value: object) -> str:
    """Prolog text for a Python value: str → atom, int/float → number, list → list, ..."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return atom(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, Var):
        return value.name
    if isinstance(value, Str):
        return string(value.text)
    if isinstance(value, Compound):
        if not value.args:
            return atom(value.functor)
        return atom(value.functor) + "(" + ",".join(term(a) for a in value.args) + ")"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(term(v) for v in value) + "]"
    raise TypeError(f"no Prolog form for {type(value).__name__}")


def goal(functor: str, *args: object) -> str:
    """Prolog text for the goal ``functor(args...)`` with every argument quoted."""
    return term(Compound(functor, args))


def fact_lines(predicate: str, rows: Iterable[Sequence[object]]) -> Iterable[str]:
    """One ``predicate(args).`` clause line per row."""
    head = atom(predicate) + "("
    for row in rows:
        yield head + ",".join(term(v) for v in row) + ").\n"
