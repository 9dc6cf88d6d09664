"""The SWI-Prolog engine: one per process, owned by one thread.

SWI-Prolog lives once in a process, and pyswip allows one open query at a time, so semrob keeps
a single ``PrologEngine``. In the default *inline* mode it belongs to the thread that created it
and is called directly (no thread hand-off: a ground query costs about 16 µs here). In *threaded* mode it
starts its own thread and every caller's goal is handed to that thread (the server uses this).
Goals travel as text, are parsed by Prolog itself, are bounded by a solution limit and a time
limit, and answers come back as one JSON text per call.
"""

from __future__ import annotations

import atexit
import json
import queue
import re
import shutil
import tempfile
import sys
import threading
from collections.abc import Iterable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from semrob.errors import (PrologError, PrologSyntaxError, PrologThreadError, PrologTimeoutError,
                           PrologUnavailableError, UnsafeGoalError)
from semrob.nesting import nesting_past
from semrob.prolog import terms

ENGINE_FILE = Path(__file__).with_name("semrob_engine.pl")
DEFAULT_LIMIT = 100
DEFAULT_TIME_LIMIT = 10.0
USER_MODULE = "user"


@dataclass(frozen=True)
class Diagnostic:
    """One error or warning from consulting a file."""

    message: str
    file: str | None = None
    line: int | None = None
    column: int | None = None


@dataclass(frozen=True)
class ConsultReport:
    """What consulting a file produced: ``ok`` is False when any error was reported."""

    path: str
    ok: bool
    errors: tuple[Diagnostic, ...] = ()
    warnings: tuple[Diagnostic, ...] = ()


@dataclass(frozen=True)
class Answers:
    """Solutions of one goal: variable bindings per solution, JSON-shaped."""

    solutions: list[dict[str, Any]]
    truncated: bool = False

    def __bool__(self) -> bool:
        return bool(self.solutions)

    def __len__(self) -> int:
        return len(self.solutions)

    def __iter__(self):
        return iter(self.solutions)

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.solutions[i]


_CDEF = """
typedef uintptr_t term_t;
typedef uintptr_t fid_t;
typedef void *predicate_t;
typedef void *record_t;
typedef void *module_t;
fid_t PL_open_foreign_frame(void);
void PL_discard_foreign_frame(fid_t);
term_t PL_new_term_refs(int);
int PL_put_chars(term_t, int, size_t, const char *);
int PL_put_int64(term_t, int64_t);
int PL_put_float(term_t, double);
int PL_put_atom_chars(term_t, const char *);
predicate_t PL_predicate(const char *, int, const char *);
int PL_call_predicate(module_t, int, predicate_t, term_t);
int PL_get_nchars(term_t, size_t *, char **, unsigned int);
int PL_chars_to_term(const char *, term_t);
record_t PL_record(term_t);
int PL_recorded(record_t, term_t);
int PL_thread_self(void);
int PL_thread_attach_engine(void *);
int PL_thread_destroy_engine(void);
"""


class _Foreign:
    """The handful of libswipl C functions semrob calls, through cffi's ABI mode.

    pyswip finds and starts libswipl; the calls themselves go through cffi because on the hot
    path (seven calls per goal) its per-call cost is well under ctypes'.
    """

    def __init__(self) -> None:
        try:
            import cffi
            import pyswip.core as core  # importing pyswip starts SWI-Prolog in this process
            import pyswip.prolog  # noqa: F401  (runs PL_initialise)
        except (ImportError, OSError) as exc:  # pragma: no cover - depends on the machine
            raise PrologUnavailableError(
                f"SWI-Prolog is not available ({exc}); install it: apt-get install swi-prolog-nox",
                where="pyswip") from exc
        self.cffi = cffi.FFI()
        self.cffi.cdef(_CDEF)
        lib = self.cffi.dlopen(core._path)
        self.open_frame = lib.PL_open_foreign_frame
        self.discard_frame = lib.PL_discard_foreign_frame
        self.new_term_refs = lib.PL_new_term_refs
        self.put_chars = lib.PL_put_chars
        self.put_integer = lib.PL_put_int64
        self.put_float = lib.PL_put_float
        self.put_atom_chars = lib.PL_put_atom_chars
        self.predicate = lib.PL_predicate
        self.call_predicate = lib.PL_call_predicate
        self.get_nchars = lib.PL_get_nchars
        self.chars_to_term = lib.PL_chars_to_term
        self.record = lib.PL_record
        self.recorded = lib.PL_recorded
        self.thread_self = lib.PL_thread_self
        self.attach = lib.PL_thread_attach_engine
        self.detach = lib.PL_thread_destroy_engine
        self.PL_STRING = core.PL_STRING
        self.REP_UTF8 = core.REP_UTF8
        self.STRING_UTF8 = core.PL_STRING | core.REP_UTF8
        self.GET_FLAGS = core.CVT_STRING | core.CVT_ATOM | core.REP_UTF8 | core.BUF_STACK
        self.CALL_FLAGS = core.PL_Q_NODEBUG | core.PL_Q_CATCH_EXCEPTION
        # Output buffers for PL_get_nchars, reused: only the owner thread ever calls text().
        self._size = self.cffi.new("size_t *")
        self._chars = self.cffi.new("char **")
        self._unpack = self.cffi.unpack

    def text(self, term: int) -> str | None:
        """The text of an atom or string term (UTF-8), or None if it holds neither."""
        if not self.get_nchars(term, self._size, self._chars, self.GET_FLAGS):
            return None
        return self._unpack(self._chars[0], self._size[0]).decode("utf-8")


def write_fact_module(fh: TextIO, module: str, facts: dict[str, Iterable[Sequence[object]]],
                      *, header: str = "", arities: dict[str, int] | None = None) -> None:
    """Write a Prolog module of facts to ``fh``: ``{predicate_name: rows}``, all quoted here.

    A table that may be empty needs its arity in ``arities``: the module still exports the
    predicate (dynamic), so a goal on it fails instead of raising an unknown-procedure error.
    """
    tables = {name: list(rows) for name, rows in facts.items()}
    indicators = []
    for name, rows in tables.items():
        arity = (arities or {}).get(name, len(rows[0]) if rows else None)
        if arity is None:
            raise PrologError(f"the fact table {name} is empty and has no arity given",
                              where=module)
        if any(len(row) != arity for row in rows):
            raise PrologError(f"every row of {name} must have arity {arity}", where=module)
        indicators.append(f"{terms.atom(name)}/{arity}")
    if header:
        fh.writelines(f"% {terms.comment(line)}\n" for line in header.splitlines())
    fh.write(f":- module({terms.atom(module)}, [{', '.join(indicators)}]).\n")
    fh.write(":- set_prolog_flag(generate_debug_info, false).\n")
    fh.writelines(f":- discontiguous({pi}).\n" for pi in indicators)
    fh.writelines(f":- dynamic({pi}).\n" for pi, rows in zip(indicators, tables.values())
                  if not rows)
    for name, rows in tables.items():
        fh.writelines(terms.fact_lines(name, rows))


class PrologEngine:
    """Ask goals, consult files and load fact modules on the process's SWI-Prolog."""

    def __init__(self, *, threaded: bool = False, rules: Iterable[Path] = ()) -> None:
        self.threaded = threaded
        # What callers have loaded into this engine (e.g. whose facts), for them to check.
        self.tags: dict[str, object] = {}
        self._module_sources: dict[str, Path] = {}
        self._closed = False
        self._queue: queue.SimpleQueue | None = None
        self._facts_dir = Path(tempfile.mkdtemp(prefix="semrob-prolog-"))
        atexit.register(shutil.rmtree, self._facts_dir, ignore_errors=True)
        # SWI-Prolog starts in this thread, which becomes its main thread. When that is the
        # process's main thread, where pyswip's exit handler runs PL_cleanup, SWI-Prolog can
        # stop every other Prolog thread at exit; started in the engine's own thread, it could
        # not, and warned (as it still does if the first engine is made in another thread).
        self._ffi = _Foreign()
        if threaded:
            self._queue = queue.SimpleQueue()
            ready: Future = Future()
            self._thread = threading.Thread(target=self._serve, args=(ready,),
                                            name="semrob-prolog", daemon=True)
            self._thread.start()
            ready.result()
            # Its Prolog engine is given back before SWI-Prolog's own exit handler runs.
            atexit.register(self.close)
        else:
            self._thread = threading.current_thread()
            self._start()
        for path in rules:
            report = self.consult(path)
            if not report.ok:
                raise PrologError(f"cannot load rules: {report.errors[0].message}", where=str(path))

    # --- ownership -----------------------------------------------------------------------------
    def _start(self) -> None:
        if self._ffi.thread_self() < 0:
            self._ffi.attach(self._ffi.cffi.NULL)
        self._ask_pred = self._ffi.predicate(b"ask_json", 3, b"semrob_engine")
        self._options: dict[tuple[str, int, float, bool], int] = {}
        self._batch_pred = self._ffi.predicate(b"ask_batch_json", 4, b"semrob_engine")
        self._consult_pred = self._ffi.predicate(b"consult_json", 3, b"semrob_engine")
        self._qcompile_pred = self._ffi.predicate(b"qcompile_json", 3, b"semrob_engine")
        self._sandboxed_pred = self._ffi.predicate(b"sandboxed_consult_json", 3,
                                                   b"semrob_engine")
        self._untrusted_call_pred = self._ffi.predicate(b"untrusted_call_text", 6,
                                                        b"semrob_engine")
        self._bootstrap()
        atexit.register(self._shutdown)

    def _bootstrap(self) -> None:
        ffi = self._ffi
        fid = ffi.open_frame()
        try:
            path = ffi.new_term_refs(1)
            ffi.put_atom_chars(path, str(ENGINE_FILE).encode())
            ok = ffi.call_predicate(ffi.cffi.NULL, ffi.CALL_FLAGS,
                                    ffi.predicate(b"use_module", 1, b"user"), path)
        finally:
            ffi.discard_frame(fid)
        # use_module succeeds even when clauses had syntax errors: check the bridge is whole.
        if not ok or not self._defined("semrob_engine:ask_json/3"):
            raise PrologUnavailableError("cannot load the engine bridge", where=str(ENGINE_FILE))

    def _defined(self, indicator: str) -> bool:
        ffi = self._ffi
        fid = ffi.open_frame()
        try:
            t = ffi.new_term_refs(1)
            if not ffi.chars_to_term(indicator.encode(), t):
                return False
            return bool(ffi.call_predicate(ffi.cffi.NULL, ffi.CALL_FLAGS,
                                           ffi.predicate(b"current_predicate", 1, b"user"), t))
        finally:
            ffi.discard_frame(fid)

    def _serve(self, ready: Future) -> None:
        try:
            self._start()
        except BaseException as exc:  # noqa: BLE001 - handed to the creating thread
            ready.set_exception(exc)
            return
        ready.set_result(True)
        assert self._queue is not None
        while True:
            item = self._queue.get()
            if item is None:
                self._ffi.detach()  # so SWI-Prolog's exit does not wait for this thread
                return
            fn, args, future = item
            try:
                future.set_result(fn(*args))
            except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
                future.set_exception(exc)

    def _run(self, fn, *args):
        if threading.current_thread() is self._thread and not self._closed:
            return fn(*args)
        if self._closed:
            raise PrologError("the Prolog engine is closed", where="prolog")
        if self._queue is None:
            raise PrologThreadError(
                f"the Prolog engine belongs to thread {self._thread.name!r}; "
                "create it with threaded=True to call it from several threads", where="prolog")
        future: Future = Future()
        self._queue.put((fn, args, future))
        return future.result()

    # --- the seam ------------------------------------------------------------------------------
    def ask(self, goal: str, *, limit: int = DEFAULT_LIMIT,
            time_limit: float | None = DEFAULT_TIME_LIMIT, safe: bool = False,
            module: str = USER_MODULE) -> Answers:
        """All solutions (up to ``limit``) of a goal given as Prolog text, JSON-shaped."""
        if limit < 0:
            raise PrologError(f"solution limit must be >= 0, not {limit}", where=goal)
        if len(goal) > MAX_GOAL_NESTING:  # shorter, it cannot nest past the limit
            _check_nesting(goal)
        return self._run(self._ask, goal, module, limit, float(time_limit or 0.0), safe)

    def ask_batch(self, goals: Sequence[str], *, safe: bool = False,
                  module: str = USER_MODULE) -> list[dict[str, Any] | None]:
        """First-solution bindings (or None) for each goal, all in one call into Prolog."""
        for g in goals:
            if len(g) > MAX_GOAL_NESTING:
                _check_nesting(g)
            if "\0" in g:
                raise PrologSyntaxError("a goal may not contain a NUL character", where=g[:40])
        text = "\0".join(goals)
        results = self._run(self._call_batch, text, module, safe)
        out: list[dict[str, Any] | None] = []
        for g, r in zip(goals, results):
            if r is False:
                out.append(None)
            elif isinstance(r, dict) and "status" in r:
                raise _answer_error(r, g)
            else:
                out.append(r)
        return out

    def call_text(self, module: str, name: str, text: str, *,
                  untrusted_time_limit: float | None = None) -> str:
        """Call ``module:name(+Text, -Result)`` with a string in and a string (or atom) out.

        For bulk data: the text crosses the foreign interface as one string term, with no
        goal to parse and no JSON to write, so a predicate can take a million lines at once.
        For a module from :meth:`load_untrusted`, give ``untrusted_time_limit`` (seconds): the
        call is then stopped past it, and the Prolog flags it may set are put back.
        """
        for part, what in ((module, "module"), (name, "predicate")):
            if not re.fullmatch(r"[a-z][A-Za-z0-9_]*", part):
                raise PrologError(f"{what} name {part!r} must be a plain atom", where=part)
        if untrusted_time_limit is not None:
            return self._run(self._call_untrusted, module, name, text,
                             float(untrusted_time_limit))
        return self._run(self._call_text, module, name, text)

    def _call_untrusted(self, module: str, name: str, text: str, time_limit: float) -> str:
        status, out = self._call(self._untrusted_call_pred,
                                 [module, name, time_limit, text.encode("utf-8")], 2,
                                 failure="the engine bridge failed to call",
                                 where=f"{module}:{name}")
        if status == "ok":
            return out
        error = PrologTimeoutError if status == "timeout" else PrologError
        raise error(_brief(out), where=f"{module}:{name}/2")

    def _call_text(self, module: str, name: str, text: str) -> str:
        pred = self._ffi.predicate(name.encode(), 2, module.encode())
        (out,) = self._call(pred, [text.encode("utf-8")], 1,
                            failure=f"{module}:{name}/2 failed or raised", where=name)
        return out

    def _call(self, pred, inputs: Sequence[str | bytes | float], outputs: int, *,
              failure: str, where: str) -> list[str]:
        """Call ``pred`` with ``inputs`` (str: an atom, bytes: a UTF-8 string, float) and
        ``outputs`` unbound arguments after them; the outputs' texts."""
        ffi = self._ffi
        fid = ffi.open_frame()
        try:
            t = ffi.new_term_refs(len(inputs) + outputs)
            for i, value in enumerate(inputs):
                if isinstance(value, bytes):
                    ffi.put_chars(t + i, ffi.STRING_UTF8, len(value), value)
                elif isinstance(value, float):
                    ffi.put_float(t + i, value)
                else:
                    ffi.put_atom_chars(t + i, value.encode())
            if not ffi.call_predicate(ffi.cffi.NULL, ffi.CALL_FLAGS, pred, t):
                raise PrologError(failure, where=where)
            return [self._text(t + len(inputs) + k) for k in range(outputs)]
        finally:
            ffi.discard_frame(fid)

    def consult(self, path: Path | str, *, module: str = "user", compile: bool = False,
                sandboxed: bool = False) -> ConsultReport:
        """Load a Prolog file (``compile``: to a .qlf beside it first); errors come back as data.

        ``sandboxed`` is for files from elsewhere: only the clauses of a new module are loaded,
        behind library(sandbox) (no directive but the module declaration, no term or goal
        expansion, no clauses for other modules); anything else is an error, and nothing runs.
        """
        path = Path(path)
        if not path.is_file():
            return ConsultReport(str(path), False, (Diagnostic("file not found", str(path)),))
        if compile and sandboxed:
            raise PrologError("a sandboxed file is consulted from source, not compiled",
                              where=str(path))
        if sandboxed:
            # SWI-Prolog reads bytes that are not UTF-8 with a warning of its own on stderr,
            # past the report: a file from elsewhere is checked here first.
            data = path.read_bytes()
            try:
                data.decode("utf-8")
            except UnicodeDecodeError as exc:
                line = data.count(b"\n", 0, exc.start) + 1
                return ConsultReport(str(path), False, (Diagnostic(
                    f"not UTF-8 text (byte {exc.start})", str(path), line),))
        pred = (self._qcompile_pred if compile
                else self._sandboxed_pred if sandboxed else self._consult_pred)
        raw = self._run(self._consult, pred, str(path.resolve()), module)
        report = ConsultReport(
            str(path), bool(raw["ok"]),
            tuple(Diagnostic(d["message"], d.get("file"), d.get("line"), d.get("column"))
                  for d in raw["errors"]),
            tuple(Diagnostic(d["message"], d.get("file"), d.get("line"), d.get("column"))
                  for d in raw["warnings"]))
        return report

    def module_name_problem(self, name: str, path: Path | str) -> str | None:
        """Why a module file ``path`` declaring module ``name`` could not load here (another
        file's module has the name, or a library does), or None; the test the sandboxed load
        applies (:meth:`load_untrusted`)."""
        goal = "semrob_engine:" + terms.goal("module_name_problem", name,
                                             str(Path(path).resolve()), terms.Var("Problem"))
        answers = self.ask(goal, limit=1)
        return str(answers.solutions[0]["Problem"]) if answers else None

    def load_untrusted(self, path: Path | str, entry: str, *, what: str = "file",
                       hint: str = "") -> str:
        """Load a module file from elsewhere behind SWI-Prolog's sandbox; its module's name.

        The file is consulted sandboxed (see :meth:`consult`) and imports nothing; ``entry``
        (``name/arity``) must be defined and library(sandbox) must prove that all it can reach
        only computes. Otherwise the file is unloaded again and PrologError names the file (and
        the line, where Prolog gives one); ``what`` names the file in the message and ``hint``
        follows the message for a file without ``entry``.
        """
        path = Path(path)
        report = self.consult(path, sandboxed=True)
        if not report.ok:
            self._unload(path)
            first = report.errors[0]
            message, line = _located(first.message, path, first.line)
            where = f"{path}:{line}" if line else str(path)
            raise PrologError(f"the {what} does not load: {_first_sentence(message)}",
                              where=where)
        name, arity = entry.rsplit("/", 1)
        for answer in self.ask(f"source_file_property({terms.atom(str(path.resolve()))}, "
                               "module(M))"):
            module = answer["M"]
            if not self.ask(f"current_predicate({terms.atom(module)}:{terms.atom(name)}/"
                            f"{int(arity)})"):
                continue
            args = ", ".join(["_"] * int(arity))
            problem = self.ask(f"semrob_engine:goal_safety({terms.atom(module)}:"
                               f"{terms.atom(name)}({args}), P)")[0]["P"]
            if problem:
                self._unload(path)
                raise PrologError(f"the {what} may not run here: {_first_sentence(problem)}",
                                  where=str(path))
            return module
        self._unload(path)
        raise PrologError(f"the {what} defines no {entry} in a module{hint}", where=str(path))

    def _unload(self, path: Path) -> None:
        self.ask("semrob_engine:" + terms.goal("unload_untrusted", str(path.resolve())),
                 time_limit=None)

    def load_facts(self, module: str, facts: dict[str, Iterable[Sequence[object]]],
                   *, header: str = "", path: Path | None = None,
                   compile: bool = False, arities: dict[str, int] | None = None
                   ) -> ConsultReport:
        """Replace the clauses of a fact module: ``{predicate_name: rows}``, all quoted here.

        The module file goes to ``path`` (default: the engine's own temporary folder); with
        ``compile`` a quick-load ``.qlf`` is written beside it, for later processes to load.
        A table that may be empty needs its arity in ``arities``: the module still exports
        the predicate, so a goal on it fails instead of raising an unknown-procedure error.
        """
        path = path or self._facts_dir / f"{module}.pl"
        self._unload_module_source(module)
        with path.open("w", encoding="utf-8") as fh:
            write_fact_module(fh, module, facts, header=header, arities=arities)
        report = self.consult(path, compile=compile)
        if not report.ok:
            raise PrologError(f"cannot load facts: {report.errors[0].message}", where=str(path))
        self._module_sources[module] = path
        return report

    def load_compiled_facts(self, module: str, compiled: Path) -> bool:
        """Load a fact module from a ``.qlf`` written by ``load_facts(compile=True)``."""
        self._unload_module_source(module)
        if not self.consult(compiled).ok:
            return False
        self._module_sources[module] = compiled.with_suffix(".pl")  # the source it records
        return True

    def _unload_module_source(self, module: str) -> None:
        # Reloading a large fact file over its previous version makes SWI-Prolog match old and
        # new clauses one by one (minutes for 10^5 facts); unloading first makes it a fresh load.
        old = self._module_sources.pop(module, None)
        if old is not None:
            self.ask(terms.goal("unload_file", str(old)), time_limit=None)

    def _shutdown(self) -> None:
        # Stop the watchdog thread before pyswip's own exit handler runs PL_cleanup, which
        # would otherwise warn that it cannot stop Prolog threads.
        if self._closed:
            return
        try:
            self._run(self._ask, "semrob_engine:stop_watchdog", USER_MODULE, 1, 0.0, False)
        except PrologError:
            pass

    def close(self) -> None:
        """Stop the engine's thread (threaded mode); SWI itself lives until the process ends."""
        if self._queue is not None and not self._closed:
            self._shutdown()
            self._queue.put(None)
            self._thread.join(timeout=10)
        self._closed = True

    # --- crossing the foreign interface (owner thread only) ------------------------------------
    def _options_record(self, key: tuple[str, int, float, bool]) -> int:
        # Options are recorded once as a Prolog term and copied in per call: one foreign
        # call instead of four puts on the hot path.
        record = self._options.get(key)
        if record is None:
            module, limit, time_limit, safe = key
            text = terms.term(terms.compound("opts", module, limit, time_limit, safe)).encode()
            fid = self._ffi.open_frame()
            try:
                t = self._ffi.new_term_refs(1)
                if not self._ffi.chars_to_term(text, t):
                    raise PrologError("cannot build the options term", where=text.decode())
                record = self._options[key] = self._ffi.record(t)
            finally:
                self._ffi.discard_frame(fid)
        return record

    def _ask(self, goal: str, module: str, limit: int, time_limit: float,
             safe: bool) -> Answers:
        ffi = self._ffi
        key = (module, limit, time_limit, safe)
        record = self._options.get(key) or self._options_record(key)
        fid = ffi.open_frame()
        try:
            t = ffi.new_term_refs(3)
            text = goal.encode("utf-8")
            ffi.put_chars(t, ffi.STRING_UTF8, len(text), text)
            ffi.recorded(record, t + 1)
            if not ffi.call_predicate(ffi.cffi.NULL, ffi.CALL_FLAGS, self._ask_pred, t):
                raise PrologError("the engine bridge failed", where=goal)
            raw = ffi.text(t + 2)
            if raw is None:
                raise PrologError("the engine bridge returned no text", where=goal)
        finally:
            ffi.discard_frame(fid)
        count = _GROUND_ANSWERS.get(raw)
        if count is not None:
            return Answers([{}] if count else [], False)
        result = _json(raw, goal)
        if result.get("status") != "ok":
            raise _answer_error(result, goal)
        return Answers(result["answers"], result["truncated"])

    def _call_batch(self, text: str, module: str, safe: bool) -> list[Any]:
        ffi = self._ffi
        fid = ffi.open_frame()
        try:
            t = ffi.new_term_refs(4)
            data = text.encode("utf-8")
            ffi.put_chars(t, ffi.PL_STRING | ffi.REP_UTF8, len(data), data)
            ffi.put_atom_chars(t + 1, module.encode())
            ffi.put_atom_chars(t + 2, b"true" if safe else b"false")
            if not ffi.call_predicate(ffi.cffi.NULL, ffi.CALL_FLAGS, self._batch_pred, t):
                raise PrologError("the engine bridge failed on a batch", where="prolog")
            return _json(self._text(t + 3), "prolog")
        finally:
            ffi.discard_frame(fid)

    def _consult(self, pred, path: str, module: str) -> dict[str, Any]:
        (report,) = self._call(pred, [path, module], 1,
                               failure="the engine bridge failed to consult", where=path)
        return json.loads(report)

    def _text(self, term: int) -> str:
        text = self._ffi.text(term)
        if text is None:
            raise PrologError("the engine bridge returned no text", where="prolog")
        return text


# How deep brackets may nest in a goal. SWI-Prolog's reader recurses on the C stack, and
# embedded it cannot tell where that ends: some thousands of levels end the process.
MAX_GOAL_NESTING = 1000
# Quoted text, character codes and comments, whose brackets are not the goal's.
_NOT_BRACKETS = re.compile(r"'(?:[^'\\]|\\.|'')*'|\"(?:[^\"\\]|\\.|\"\")*\"|`(?:[^`\\]|\\.)*`"
                           r"|0'.|%[^\n]*|/\*.*?\*/", re.DOTALL)


def _check_nesting(goal: str) -> None:
    deepest = nesting_past(goal, MAX_GOAL_NESTING, _NOT_BRACKETS)
    if deepest is not None:
        raise PrologSyntaxError(f"brackets nest {deepest} deep; at most {MAX_GOAL_NESTING} "
                                "are taken", where=goal[:40])


def _json(text: str, where: str) -> Any:
    """The engine's JSON answer; an answer nested past Python's recursion limit is an error."""
    try:
        return json.loads(text)
    except RecursionError:
        raise PrologError("the answer nests deeper than semrob can read (Python's recursion "
                          f"limit, {sys.getrecursionlimit()})", where=where[:40]) from None


# The two answers of a yes/no question, recognised without parsing JSON: solution counts.
_GROUND_ANSWERS = {
    '{"status":"ok","answers":[],"truncated":false}': 0,
    '{"status":"ok","answers":[{}],"truncated":false}': 1,
}


def _located(message: str, path: Path, line: int | None) -> tuple[str, int | None]:
    """A load message without its leading ``FILE:LINE[:COLUMN]:``, and that line."""
    prefix = re.match(r"(?P<file>[^:]+):(?P<line>\d+):(?:\d+:)?\s*", message)
    if prefix and Path(prefix["file"]).resolve() == path.resolve():
        return message[prefix.end():], line or int(prefix["line"])
    return message, line


def _brief(message: str, limit: int = 240) -> str:
    """A Prolog error as one short line: a stack overflow's report of stack sizes and of the
    goals on the stack (with their arguments, the whole input) is left out."""
    text = re.split(r"\s*Stack sizes:", " ".join(message.split()), maxsplit=1)[0]
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _first_sentence(message: str) -> str:
    """A sandbox refusal names the call first; the chain of callers that reach it follows."""
    return re.split(r"\s*Reachable from:", message, maxsplit=1)[0].strip()


def _answer_error(result: dict[str, Any], goal: str) -> PrologError:
    status = result.get("status")
    message = " ".join(str(result.get("message", "")).split())  # one line, whatever Prolog wrote
    goal = " ".join(goal.split())
    where = (goal if len(goal) <= 80 else goal[:77] + "...") or None
    if status == "syntax_error":
        pos = result.get("position")
        at = f" at character {pos}" if isinstance(pos, int) else ""
        return PrologSyntaxError(f"syntax error{at}: {message}", where=where)
    if status == "unsafe":
        return UnsafeGoalError(f"refused: {message}", where=where)
    if status == "timeout":
        return PrologTimeoutError("time limit exceeded", where=where)
    return PrologError(message.strip() or "goal raised an error", where=where)


_ENGINE: PrologEngine | None = None
_ENGINE_LOCK = threading.Lock()


def get_engine(*, threaded: bool = False) -> PrologEngine:
    """The process's Prolog engine, started on first use."""
    global _ENGINE
    with _ENGINE_LOCK:
        if _ENGINE is None or _ENGINE._closed:
            _ENGINE = PrologEngine(threaded=threaded)
        elif threaded and not _ENGINE.threaded:
            raise PrologThreadError("the process's Prolog engine is already running inline",
                                   where="prolog")
        return _ENGINE
