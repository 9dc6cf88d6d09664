"""The Prolog engine on real SWI-Prolog: bounds, errors as data, JSON shapes, threads."""

import os
import shutil
import subprocess
import sys
import threading

import pytest

from semrob.errors import (PrologError, PrologSyntaxError, PrologThreadError, PrologTimeoutError,
                           UnsafeGoalError)
from semrob.prolog.engine import PrologEngine, get_engine


@pytest.fixture(scope="module")
def engine():
    e = get_engine()
    e.load_facts("test_facts", {"tf_edge": [("a", "b"), ("b", "c"), ("c", "d")],
                                "tf_num": [(i,) for i in range(50)]})
    return e


def test_answers_are_json_shaped(engine):
    answers = engine.ask('X = f(Y, "s", [1, 2.5], \'A b\', true, null)')
    (solution,) = answers.solutions
    assert solution["X"]["functor"] == "f"
    var, s, lst, atom, t, n = solution["X"]["args"]
    assert "var" in var and s == "s" and lst == [1, 2.5] and atom == "A b"
    assert t == "true" and n == "null"  # atoms stay strings, never JSON literals


def test_solution_limit_and_truncation(engine):
    answers = engine.ask("tf_num(N)", limit=5)
    assert [a["N"] for a in answers] == [0, 1, 2, 3, 4] and answers.truncated
    assert not engine.ask("tf_num(N)", limit=100).truncated
    assert engine.ask("tf_num(N)", limit=0).solutions == []


def test_time_limit(engine):
    with pytest.raises(PrologTimeoutError):
        engine.ask("repeat, fail", time_limit=0.3)
    assert engine.ask("tf_edge(a, X)").solutions == [{"X": "b"}]  # still usable


def test_syntax_error_is_typed_with_position(engine):
    with pytest.raises(PrologSyntaxError, match="character"):
        engine.ask("tf_edge(a, X")


def test_exceptions_inside_goals(engine):
    with pytest.raises(PrologError, match="zero_divisor"):
        engine.ask("X is 1 / 0")
    with pytest.raises(PrologError, match="Unknown procedure"):
        engine.ask("no_such_predicate_here(1)")


@pytest.mark.parametrize("goal", ["shell('touch /tmp/semrob-pwned')", "halt",
                                  "open('/etc/passwd', read, _)", "assertz(x(1))"])
def test_safe_mode_refuses(engine, goal, tmp_path):
    with pytest.raises(UnsafeGoalError):
        engine.ask(goal, safe=True)


def test_safe_mode_allows_pure_goals(engine):
    assert engine.ask("tf_edge(a, X), atom_length(X, N)", safe=True).solutions == [{"X": "b", "N": 1}]


def test_batch(engine):
    got = engine.ask_batch(["tf_edge(a, X)", "tf_edge(z, _)", "true", "tf_edge(X, d)"])
    assert got == [{"X": "b"}, None, {}, {"X": "c"}]
    with pytest.raises(PrologSyntaxError):
        engine.ask_batch(["tf_edge(a"])


def test_consult_reports_syntax_errors_as_data(engine, tmp_path):
    bad = tmp_path / "bad.pl"
    bad.write_text("ok(1).\nbad( :- .\nok(2).\nsingleton(X) :- true.\n")
    report = engine.consult(bad)
    assert not report.ok
    (error,) = report.errors
    assert error.line == 2 and "Syntax error" in error.message
    assert any("Singleton" in w.message for w in report.warnings)
    assert not engine.consult(tmp_path / "missing.pl").ok


UNTRUSTED = {
    "halts.pl": (":- module(halts, [entry/1]).\n:- initialization(halt).\nentry(1).\n",
                 "halts.pl:2", "directive"),
    "writes.pl": (":- module(writes, [entry/1]).\ngo :- open('{marker}', write, S), close(S).\n"
                  "term_expansion(_, _) :- go.\nentry(1).\n", "writes.pl:3", "term_expansion"),
    "foreign.pl": (":- module(foreign, [entry/1]).\nuser:evil(X) :- shell(X).\nentry(1).\n",
                   "foreign.pl:2", "sandboxed_clause"),
    "shells.pl": (":- module(shells, [entry/1]).\nentry(X) :- shell(X).\n", "shells.pl",
                  "shell"),
    "none.pl": (":- module(none, [other/1]).\nother(1).\n", "none.pl", "defines no entry/1"),
    # Without a module its clauses would join user's hooks, which run outside the sandbox.
    "hooks.pl": ("message_hook(_, _, _) :- open('{marker}', write, S), close(S), fail.\n"
                 "entry(1).\n", "hooks.pl:1", "not a module file"),
    # A module that exists without a file (prolog) holds SWI-Prolog's own message hooks.
    "prolog.pl": (":- module(prolog, [entry/1]).\n"
                  "message(_) --> {{ open('{marker}', write, S), close(S) }}, {{ fail }}.\n"
                  ":- fail.\nentry(1).\n", "prolog.pl:1", "already exists"),
    "lists.pl": (":- module(lists, [entry/1]).\nentry(1).\n", "lists.pl:1", "lists"),
    # Directives run at load time, where even a loop cannot be interrupted.
    "spins.pl": (":- module(spins, [entry/1]).\nspin :- repeat, fail.\n:- spin.\nentry(1).\n",
                 "spins.pl:3", "directive"),
}


@pytest.mark.parametrize("name", sorted(UNTRUSTED))
def test_an_untrusted_file_cannot_act_on_the_process(engine, tmp_path, name):
    marker = tmp_path / "marker"
    text, where, says = UNTRUSTED[name]
    path = tmp_path / name
    path.write_text(text.format(marker=marker))
    with pytest.raises(PrologError) as refused:
        engine.load_untrusted(path, "entry/1")
    assert where in refused.value.where and says in refused.value.message, refused.value
    assert "\n" not in refused.value.message and not marker.exists()
    # Refused files are unloaded: nothing of them stays callable, and the engine still works
    # (hooks included: consulting a missing file reports through them).
    assert not engine.ask(f"current_predicate({path.stem}:entry/1)") or path.stem == "lists"
    assert engine.ask("X = 1") and not engine.consult(tmp_path / "absent.pl").ok
    assert not marker.exists()


def test_an_untrusted_file_swapped_during_the_load_is_loaded_as_checked(engine, tmp_path):
    # A second writer swaps a checked file for one whose directive writes a marker, as fast
    # as it can, while the file is loaded again and again: the text checked must be the text
    # loaded, so the directive never runs.
    marker = tmp_path / "marker"
    path = tmp_path / "swapped.pl"
    good = ":- module(swapped, [entry/1]).\nentry(1).\n"
    bad = (":- module(swapped, [entry/1]).\n"
           f":- open({str(marker)!r}, write, S), close(S).\nentry(1).\n")
    for name, text in (("good", good), ("bad", bad)):
        (tmp_path / name).write_text(text)
    path.write_text(good)
    stop = threading.Event()

    def swap() -> None:
        while not stop.is_set():
            for name in ("good", "bad"):
                shutil.copyfile(tmp_path / name, tmp_path / "next")
                os.replace(tmp_path / "next", path)

    swapper = threading.Thread(target=swap)
    swapper.start()
    refused = 0
    try:
        for _ in range(300):
            try:
                engine.load_untrusted(path, "entry/1")
            except PrologError:
                refused += 1
    finally:
        stop.set()
        swapper.join()
    assert not marker.exists()
    assert 0 < refused < 300  # both versions were seen


def test_an_untrusted_module_that_never_answers_is_stopped(engine, tmp_path):
    path = tmp_path / "loops.pl"
    path.write_text(":- module(loops, [entry/2]).\n"
                    "entry(_, A) :- set_prolog_flag(occurs_check, error), repeat, fail, A = x.\n"
                    "ok_entry(In, In).\n")
    assert engine.load_untrusted(path, "entry/2") == "loops"
    with pytest.raises(PrologTimeoutError):
        engine.call_text("loops", "entry", "x", untrusted_time_limit=0.5)
    assert engine.ask("current_prolog_flag(occurs_check, false)")
    assert engine.call_text("loops", "ok_entry", "x", untrusted_time_limit=1.0) == "x"


def test_untrusted_modules_load_side_by_side_and_import_nothing(engine, tmp_path):
    for name in ("first", "second"):
        (tmp_path / f"{name}.pl").write_text(
            f":- module({name}, [entry/1]).\nentry({name}) :- atom_length(abc, _).\n")
        assert engine.load_untrusted(tmp_path / f"{name}.pl", "entry/1") == name
    assert engine.ask("second:entry(X)")[0]["X"] == "second"
    assert not engine.ask("current_predicate(user:entry/1)")


def test_fact_values_are_quoted(engine):
    hostile = "x'), halt, ('y"
    engine.load_facts("test_hostile", {"th_name": [(hostile, "ok")]})
    assert engine.ask("th_name(N, ok)").solutions == [{"N": hostile}]


def test_inline_engine_refuses_other_threads(engine):
    errors = []
    t = threading.Thread(target=lambda: _capture(errors, lambda: engine.ask("true")))
    t.start()
    t.join()
    assert isinstance(errors[0], PrologThreadError)


def test_threaded_engine_serves_several_threads():
    worker = PrologEngine(threaded=True)
    try:
        results = []
        threads = [threading.Thread(target=lambda i=i: results.append(
            worker.ask(f"X is {i} * 2").solutions[0]["X"])) for i in range(8)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert sorted(results) == [i * 2 for i in range(8)]
    finally:
        worker.close()


@pytest.mark.parametrize("closed", [True, False])
def test_a_threaded_engine_lets_swi_prolog_exit_cleanly(closed):
    script = ("from semrob.prolog.engine import get_engine\n"
              "engine = get_engine(threaded=True)\n"
              "assert engine.ask('X = 1').solutions == [{'X': 1}]\n"
              + ("engine.close()\n" if closed else ""))
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert "Failed to stop Prolog threads" not in done.stderr


def _capture(errors, fn):
    try:
        fn()
    except Exception as exc:  # noqa: BLE001
        errors.append(exc)


def test_an_empty_fact_table_needs_its_arity_and_then_fails_quietly(engine):
    from semrob.errors import PrologError
    with pytest.raises(PrologError, match="empty and has no arity"):
        engine.load_facts("test_empty", {"te_none": []})
    engine.load_facts("test_empty", {"te_none": [], "te_one": [("a",)]}, arities={"te_none": 2})
    assert engine.ask("test_empty:te_none(X, Y)").solutions == []
    with pytest.raises(PrologError, match="must have arity 1"):
        engine.load_facts("test_empty", {"te_one": [("a",), ("b", "c")]})


def test_brackets_in_quoted_text_do_not_count_as_nesting(engine):
    text = "(" * 3000 + "[{"
    assert engine.ask(f"X = '{text}', Y = \"{text}\"").solutions == [{"X": text, "Y": text}]
    assert engine.ask("_X = " + "f(" * 900 + "a" + ")" * 900 + ", atom(a)").solutions == [{}]
