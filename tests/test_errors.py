"""The exception tree the README draws is the one semrob.errors defines."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

from semrob import errors

README = Path(__file__).resolve().parents[1] / "README.md"


def _drawn_parents() -> dict[str, str]:
    text = README.read_text(encoding="utf-8")
    start = text.index("SemrobError\n├")
    lines = text[start:text.index("```", start)].strip().splitlines()[1:]
    parents: dict[str, str] = {}
    above = {0: "SemrobError"}  # depth → the class a line at that depth hangs from
    for line in lines:
        match = re.match(r"^([│ ]*)[├└]── (\w+)(?:: (.*))?$", line)
        assert match, line
        depth = len(match.group(1)) // 4
        name = match.group(2)
        parents[name] = above[depth]
        above[depth + 1] = name
        for child in (match.group(3) or "").split(", "):
            if child:
                parents[child] = name
    return parents


def test_the_readme_draws_the_exception_tree_as_it_is():
    defined = {cls.__name__: cls.__bases__[0].__name__
               for _, cls in inspect.getmembers(errors, inspect.isclass)
               if issubclass(cls, errors.SemrobError) and cls is not errors.SemrobError}
    assert _drawn_parents() == defined
