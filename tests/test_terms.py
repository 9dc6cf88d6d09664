"""Quoting is proved against the real Prolog reader: text → quoted atom → Prolog → same text."""

import os
import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semrob.errors import InvalidNameError
from semrob.prolog import terms
from semrob.prolog.engine import get_engine

# Every code point Prolog can hold in an atom (lone surrogates cannot exist in UTF-8).
TEXT = st.text(st.characters(exclude_categories=("Cs",)), max_size=40)


@pytest.fixture(scope="module")
def engine():
    return get_engine()


@settings(max_examples=300, deadline=None)
@given(TEXT)
def test_atom_round_trip(engine, text):
    quoted = terms.atom(text)
    assert quoted.isascii()  # files semrob writes read the same in any locale
    answers = engine.ask(f"X = {quoted}, atom(X)")
    assert answers.solutions == [{"X": text}]


def test_every_code_point_reads_back_from_an_ascii_file_in_the_c_locale(tmp_path):
    # Under LANG=C plain swipl misreads UTF-8 bytes; semrob's files are ASCII, escaped.
    codes = [c for c in range(1, 0x110000) if not 0xD800 <= c <= 0xDFFF]
    facts = tmp_path / "all.pl"
    with facts.open("w", encoding="ascii") as out:
        out.writelines(f"a({c}, {terms.atom(chr(c) + 'x')}, {terms.string(chr(c))}).\n"
                       for c in codes)
    check = ("forall(a(C, A, S), (atom_codes(A, [C, 0'x]), string_codes(S, [C]) -> true ; "
             "(writeln(C), halt(1)))), writeln(ok)")
    result = subprocess.run(["swipl", "-q", "-g", f"consult('{facts}'), {check}", "-t", "halt"],
                            capture_output=True, text=True, timeout=300,
                            env={**os.environ, "LC_ALL": "C", "LANG": "C"})
    assert (result.returncode, result.stdout.strip(), result.stderr) == (0, "ok", "")
    assert terms.comment("Käse\n%x").isascii() and "\n" not in terms.comment("a\nb")


@settings(max_examples=200, deadline=None)
@given(TEXT)
def test_string_round_trip(engine, text):
    answers = engine.ask(f"X = {terms.string(text)}, string(X)")
    assert answers.solutions == [{"X": text}]


@settings(max_examples=100, deadline=None)
@given(st.lists(st.one_of(TEXT, st.integers(-2**70, 2**70)), max_size=5))
def test_goal_arguments_arrive_intact(engine, values):
    goal = terms.goal("=", terms.Var("X"), values)
    assert engine.ask(goal).solutions == [{"X": values}]


@pytest.mark.parametrize("hostile", [
    "bread'), halt, ('x",
    "x'), shell('touch /tmp/semrob-pwned'), ('y",
    "\\'), halt. %",
    "a\nb'.\nhalt.\n",
])
def test_hostile_names_stay_atoms(engine, hostile, tmp_path):
    goal = terms.goal("atom_length", hostile, terms.Var("N"))
    assert engine.ask(goal).solutions == [{"N": len(hostile)}]


def test_lone_surrogate_is_refused():
    with pytest.raises(InvalidNameError):
        terms.atom("a\ud800b")


def test_var_names_are_checked():
    with pytest.raises(InvalidNameError):
        terms.Var("x), halt, (Y")
