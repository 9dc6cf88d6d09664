"""How deep brackets nest in a text: the guard before parsers that recurse on the stack.

SWI-Prolog's reader and Oxigraph's SPARQL parser end the process, without a word, on text
nested some thousands deep; semrob measures the depth first and refuses such text in one line.
"""

from __future__ import annotations

import re

_BRACKETS = re.compile(r"[()\[\]{}]")
_DEPTH = {"(": 1, "[": 1, "{": 1, ")": -1, "]": -1, "}": -1}


def bracket_depth(text: str, not_brackets: re.Pattern[str]) -> int:
    """The deepest nesting of (), [] and {} in ``text``, outside what ``not_brackets`` matches
    (the syntax's quoted text and comments, whose brackets are not its own)."""
    depth = deepest = 0
    for char in _BRACKETS.findall(not_brackets.sub(" ", text)):
        depth += _DEPTH[char]
        deepest = max(deepest, depth)
    return deepest


def nesting_past(text: str, limit: int, not_brackets: re.Pattern[str]) -> int | None:
    """How deep brackets nest in ``text`` when that is past ``limit``, else None. Text too
    short, or with too few opening brackets, to nest that deep is not scanned at all."""
    if len(text) <= limit or sum(text.count(b) for b in "([{") <= limit:
        return None
    deepest = bracket_depth(text, not_brackets)
    return deepest if deepest > limit else None
