"""OWL 2 DL classification with HermiT, run in a child process with a time and a memory limit.

``classify`` exports every graph of a knowledge base except the ``inferred`` one as N-Triples,
hands the file to ``semrob.kb._hermit_worker`` (owlready2 and HermiT in their own process
group) and returns what HermiT concluded beyond the input. It writes nothing:
``KnowledgeBase.reason`` puts ``report.triples`` into the inferred graph, never into an asserted
one.

Limits. Time: the worker's whole process group (the Python worker and its ``java`` child) is
killed when ``timeout`` runs out. Memory: ``memory_mb`` caps Java's heap (owlready2 passes it as
``-Xmx``); an address-space limit (RLIMIT_AS) is not used because the JVM reserves far more
virtual memory than it touches and refuses to start under one. A heap exhausted is reported as a
``ReasonerTimeoutError`` too, since both mean "ran past its limit".
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pyoxigraph as ox

from semrob import vocab
from semrob.errors import (InconsistentOntologyError, JavaNotFoundError, ReasonerError,
                           ReasonerTimeoutError, ValidationError)
from semrob.kb.store import Store
from semrob.kb.taxonomy import Taxonomy


WHERE = "HermiT"
JAVA_FIX = "apt-get install openjdk-17-jre-headless"
WORKER = "semrob.kb._hermit_worker"

_RDF_FIRST = ox.NamedNode(vocab.RDF + "first")
_RDF_REST = ox.NamedNode(vocab.RDF + "rest")
_RDF_NIL = vocab.RDF + "nil"


@dataclass(frozen=True)
class ReasonerReport:
    """What one HermiT run found: consistency, new triples, unsatisfiable classes, cost."""

    consistent: bool
    triples: tuple[ox.Triple, ...]  # inferred beyond the input, trivial ones left out
    unsatisfiable: tuple[str, ...]  # IRIs of named classes equivalent to owl:Nothing
    seconds: float  # wall time of the whole run (export, worker, Java, reading back)
    java: str  # the first line of `java -version`


def classify(store: Store, taxonomy: Taxonomy, *, timeout: float = 300.0,
             memory_mb: int = 2000, property_values: bool = False) -> ReasonerReport:
    """Classify a store's ontology with HermiT; report what it infers (the store is untouched).

    ``property_values``: infer the object property assertions between named individuals too
    (transitive properties, property chains, sub-properties); owlready2 leaves out one whose
    inverse, or whose symmetric twin, is asserted. The taxonomy serves only to explain an
    inconsistency (which individuals sit in two disjoint classes).
    """
    if not timeout > 0:
        raise ValidationError(f"the reasoner timeout must be positive, not {timeout!r}",
                              where="timeout")
    if int(memory_mb) < 64:
        raise ValidationError(f"HermiT needs at least 64 MB of heap, not {memory_mb!r}",
                              where="memory_mb")
    if shutil.which("java") is None:
        raise JavaNotFoundError(
            f"no `java` on PATH; HermiT needs a Java runtime (install one: {JAVA_FIX})",
            where="java")
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="semrob-hermit-") as tmp:
        in_path, out_path = Path(tmp) / "input.nt", Path(tmp) / "result.json"
        with in_path.open("wb") as f:
            ox.serialize(_input_triples(store), f, format=ox.RdfFormat.N_TRIPLES)
        result = _run_worker(in_path, out_path, Path(tmp) / "stderr.txt",
                             timeout=timeout, memory_mb=int(memory_mb),
                             property_values=property_values)
    # The worker's input file is gone with its folder: name what it held instead.
    status = result.get("status")
    message = str(result.get("message") or "").replace(str(in_path), "the knowledge base's "
                                                       "triples (as N-Triples)")
    if status == "inconsistent":
        raise _inconsistent(store, taxonomy, message)
    if status != "ok":
        if "OutOfMemoryError" in message:
            raise ReasonerTimeoutError(
                f"Java ran out of its {memory_mb} MB heap (pass a larger memory_mb)", where=WHERE)
        if "could not read the reasoner input" in message:
            bad = _ill_typed_literal(store)
            if bad is not None:  # the usual cause, and the parser does not say which triple
                raise ReasonerError(f"the literal {bad.object} of <{bad.subject.value}> "
                                    f"<{bad.predicate.value}> is not a valid "
                                    f"{vocab.compact(bad.object.datatype.value)}; HermiT "
                                    "cannot read the knowledge base", where=WHERE)
        raise ReasonerError(message or "the reasoner failed without a message", where=WHERE)
    triples = tuple(t for t in _parse_lines(result.get("triples", []))
                    if not _asserted(store, t))
    return ReasonerReport(consistent=True, triples=triples,
                          unsatisfiable=tuple(result.get("unsatisfiable", [])),
                          seconds=round(time.monotonic() - t0, 3),
                          java=str(result.get("java", "")))


# Lexical forms of the XSD datatypes OWL readers parse strictly (XSD 1.1 Part 2).
_INTEGER = r"[+-]?[0-9]+"
_LEXICAL = {
    **{vocab.XSD + t: re.compile(_INTEGER) for t in (
        "integer", "int", "long", "short", "byte", "nonNegativeInteger", "positiveInteger",
        "nonPositiveInteger", "negativeInteger", "unsignedInt", "unsignedLong",
        "unsignedShort", "unsignedByte")},
    vocab.XSD + "decimal": re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)"),
    **{vocab.XSD + t: re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?"
                                 r"|[+-]?INF|NaN") for t in ("double", "float")},
    vocab.XSD + "boolean": re.compile(r"true|false|1|0"),
}


def _ill_typed_literal(store: Store) -> ox.Triple | None:
    """The first input triple whose literal is not of its numeric or boolean datatype."""
    for triple in _input_triples(store):
        obj = triple.object
        if isinstance(obj, ox.Literal):
            pattern = _LEXICAL.get(obj.datatype.value)
            if pattern is not None and not pattern.fullmatch(obj.value):
                return triple
    return None


def _input_triples(store: Store) -> Iterator[ox.Triple]:
    """Every distinct triple outside the inferred graph, owl:imports left out."""
    inferred = ox.NamedNode(vocab.GRAPH_INFERRED)
    seen: set[ox.Triple] = set()
    for q in store.quads(None, None, None, None):
        # The inferred graph is HermiT's own earlier output: feeding it back would let stale
        # conclusions survive the removal of the facts they came from.
        if q.graph_name == inferred:
            continue
        # Imports are already resolved into the store; owlready2 would try to fetch them again.
        if q.predicate.value == vocab.OWL_IMPORTS:
            continue
        t = ox.Triple(q.subject, q.predicate, q.object)
        if t not in seen:
            seen.add(t)
            yield t


def _run_worker(in_path: Path, out_path: Path, err_path: Path, *, timeout: float,
                memory_mb: int, property_values: bool = False) -> dict:
    """Run the worker in its own session; kill the whole group when time runs out."""
    cmd = [sys.executable, "-m", WORKER, str(in_path), str(out_path), str(memory_mb)]
    if property_values:
        cmd.append("--property-values")
    with err_path.open("wb") as err:
        # The worker's own temporary files (owlready2 leaves some when Java fails) go in the
        # folder that is removed after it.
        env = {**os.environ, "TMPDIR": str(in_path.parent)}
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=err, start_new_session=True, env=env)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise ReasonerTimeoutError(
                f"no answer within the {timeout:g} s time limit; the reasoner was stopped "
                f"(pass a larger timeout)", where=WHERE) from None
        finally:
            # Also on KeyboardInterrupt: Java must never outlive the call.
            if proc.poll() is None or _group_alive(proc.pid):
                _kill_group(proc)
    stderr = err_path.read_text(errors="replace").strip()
    if code != 0 or not out_path.is_file():
        last = stderr.splitlines()[-1] if stderr else f"exit code {code}"
        raise ReasonerError(f"the reasoner worker failed: {last}", where=WHERE)
    try:
        return json.loads(out_path.read_text())
    except ValueError as exc:
        raise ReasonerError(f"the reasoner worker wrote unreadable output: {exc}",
                            where=WHERE) from exc


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def _kill_group(proc: subprocess.Popen) -> None:
    # start_new_session made the worker a group leader, so its pid is the group id that the
    # java grandchild shares.
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


def _parse_lines(lines: list[str]) -> Iterator[ox.Triple]:
    if not lines:
        return
    data = ("\n".join(lines) + "\n").encode()
    try:
        for t in ox.parse(data, format=ox.RdfFormat.N_TRIPLES):
            yield ox.Triple(t.subject, t.predicate, t.object)
    except SyntaxError as exc:
        raise ReasonerError(f"unreadable inferred triple: {exc}", where=WHERE) from exc


def _asserted(store: Store, t: ox.Triple) -> bool:
    """True when the triple is already stated in some graph other than the inferred one."""
    inferred = ox.NamedNode(vocab.GRAPH_INFERRED)
    return any(q.graph_name != inferred
               for q in store.quads(t.subject, t.predicate, t.object, None))


# --- explaining an inconsistency -------------------------------------------------------------
def _inconsistent(store: Store, taxonomy: Taxonomy,
                  hermit_message: str) -> InconsistentOntologyError:
    explanation = explain_inconsistency(store, taxonomy)
    if explanation:
        more = f" (and {len(explanation) - 1} more)" if len(explanation) > 1 else ""
        message = f"the ontology is inconsistent: {explanation[0]}{more}"
    else:
        message = f"the ontology is inconsistent ({hermit_message or 'no detail from HermiT'})"
    return InconsistentOntologyError(" ".join(message.split()), where=WHERE,
                                     explanation=explanation)


def explain_inconsistency(store: Store, tax: Taxonomy) -> list[str]:
    """Individuals that belong to two disjoint classes, one sentence each."""
    out: list[str] = []
    for a, b in disjoint_pairs(store):
        in_b = set(tax.instances(b))
        for x in tax.instances(a):
            if x in in_b:
                out.append(f"{vocab.compact(x)} is a {vocab.compact(a)} and a "
                           f"{vocab.compact(b)}, which are disjoint")
    return list(dict.fromkeys(out))


def disjoint_pairs(store: Store) -> list[tuple[str, str]]:
    """Named class pairs declared disjoint (disjointWith, AllDisjointClasses, disjointUnionOf)."""
    pairs: list[tuple[str, str]] = []
    for q in store.quads(None, ox.NamedNode(vocab.OWL_DISJOINT_WITH), None, None):
        pairs.append((q.subject, q.object))
    groups = [_rdf_list(store, q.object)
              for q in store.quads(None, ox.NamedNode(vocab.OWL + "members"), None, None)
              if any(True for _ in store.quads(q.subject, ox.NamedNode(vocab.RDF_TYPE),
                                               ox.NamedNode(vocab.OWL + "AllDisjointClasses"),
                                               None))]
    groups += [_rdf_list(store, q.object)
               for q in store.quads(None, ox.NamedNode(vocab.OWL + "disjointUnionOf"), None, None)]
    for members in groups:
        pairs += [(a, b) for i, a in enumerate(members) for b in members[i + 1:]]
    named = [(a.value, b.value) for a, b in pairs
             if isinstance(a, ox.NamedNode) and isinstance(b, ox.NamedNode) and a != b]
    return list(dict.fromkeys(named))


def _rdf_list(store: Store, head: ox.NamedNode | ox.BlankNode | ox.Literal) -> list:
    items, seen = [], set()
    while not isinstance(head, ox.Literal) and head.value != _RDF_NIL and head not in seen:
        seen.add(head)
        first = next(iter(store.quads(head, _RDF_FIRST, None, None)), None)
        rest = next(iter(store.quads(head, _RDF_REST, None, None)), None)
        if first is None or rest is None:
            break
        items.append(first.object)
        head = rest.object
    return items
