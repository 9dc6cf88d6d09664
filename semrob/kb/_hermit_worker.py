"""HermiT in a child process: ``python -m semrob.kb._hermit_worker IN OUT MEMORY_MB``.

Reads the N-Triples file IN into a fresh owlready2 ``World``, classifies it with HermiT (which
owlready2 runs as a ``java`` grandchild, its heap capped at MEMORY_MB) and writes OUT, a JSON
object::

    {"status": "ok" | "inconsistent" | "error", "message": str,
     "triples": [N-Triples lines HermiT added], "unsatisfiable": [class IRIs],
     "java": "openjdk version ...", "seconds": float}

The exit code is 0 whenever OUT was written, an inconsistent ontology included (``status`` says
so); 2 means bad arguments. Nothing goes to stdout: the parent reads OUT, and stderr only carries
diagnostics. It runs as a separate process so that the parent can kill it, Java and all, on a
timeout, and so that owlready2's global state never touches the parent.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

OWL = "http://www.w3.org/2002/07/owl#"
RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"

# owlready2 writes HermiT's conclusions into this ontology of the world (spelt as in
# owlready2.reasoning._INFERRENCES_ONTOLOGY, a private name, hence the fallback).
_INFERENCES = "http://inferrences/"

# Relations whose trivial instances HermiT reports but which say nothing new.
_REFLEXIVE = {RDFS + "subClassOf", RDFS + "subPropertyOf", OWL + "equivalentClass",
              OWL + "equivalentProperty", OWL + "sameAs"}
_TOP = {OWL + "Thing", OWL + "topObjectProperty", OWL + "topDataProperty"}
_BOTTOM = {OWL + "Nothing", OWL + "bottomObjectProperty", OWL + "bottomDataProperty"}


def java_version(java: str) -> str:
    """The first line ``java -version`` prints (on stderr), or '' when it cannot run."""
    try:
        done = subprocess.run([java, "-version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return ""
    lines = (done.stderr or done.stdout).strip().splitlines()
    return lines[0].strip() if lines else ""


def _java_message(output: bytes | str | None) -> str:
    """A Java failure in one line: the exception and its message, without the stack trace."""
    if isinstance(output, bytes):
        output = output.decode("utf-8", "replace")
    lines = [ln.strip() for ln in (output or "").splitlines() if ln.strip()]
    for i, ln in enumerate(lines):
        if "Exception" in ln or "Error" in ln:
            # HermiT's messages run over several lines before the first 'at ...' frame.
            text = [ln] + _until_stack(lines[i + 1:])
            # 'Exception in thread "main" org.semanticweb...InconsistentOntologyException: ...'
            # reads better without the thread and the Java package.
            one = " ".join(text).split('Exception in thread "main" ', 1)[-1]
            return re.sub(r"^(?:[\w$]+\.)+(?=\w+(?:Exception|Error)\b)", "", one)
    return lines[0] if lines else ""


def _until_stack(lines: list[str]) -> list[str]:
    out = []
    for ln in lines:
        if ln.startswith(("at ", "Caused by", "...")):
            break
        out.append(ln)
    return out


def _trivial(s: str, p: str, o: str) -> bool:
    """True for conclusions that hold of anything (X ⊑ X, X ⊑ owl:Thing, owl:Nothing ⊑ X)."""
    if p in _REFLEXIVE and s == o:
        return True
    if p in (RDFS + "subClassOf", RDFS + "subPropertyOf", RDF_TYPE) and o in _TOP:
        return True
    return p in (RDFS + "subClassOf", RDFS + "subPropertyOf") and s in _BOTTOM


def inferred_lines(world: Any) -> list[str]:
    """What HermiT added to ``world``, as N-Triples lines, trivial and header triples left out."""
    import owlready2
    import pyoxigraph as ox

    iri = getattr(owlready2.reasoning, "_INFERRENCES_ONTOLOGY", _INFERENCES)
    onto = world.get_ontology(iri)
    buf = io.BytesIO()
    onto.save(buf, format="ntriples")
    header = iri.rstrip("/#")
    lines = []
    for triple in ox.parse(buf.getvalue(), format=ox.RdfFormat.N_TRIPLES):
        s, p, o = triple.subject, triple.predicate, triple.object
        if s.value in (iri, header):  # the ontology's own header
            continue
        if isinstance(o, ox.NamedNode) and _trivial(s.value, p.value, o.value):
            continue
        lines.append(f"{s} {p} {o} .")
    return sorted(set(lines))


def run(in_path: Path, memory_mb: int, *, property_values: bool = False) -> dict[str, Any]:
    """Classify the N-Triples file and describe the outcome as the JSON-ready dict;
    ``property_values``: also infer the object property assertions between individuals."""
    t0 = time.monotonic()
    result: dict[str, Any] = {"status": "error", "message": "", "triples": [],
                              "unsatisfiable": [], "java": "", "seconds": 0.0}
    try:
        import owlready2
        import owlready2.reasoning
    except ImportError as exc:
        result["message"] = f"owlready2 is not installed: {exc}"
        return result
    owlready2.JAVA_EXE = shutil.which("java") or "java"
    # The JVM reserves far more address space than it uses, so RLIMIT_AS would kill it at start;
    # the heap cap owlready2 passes as -Xmx is the memory limit that works.
    owlready2.reasoning.JAVA_MEMORY = int(memory_mb)
    result["java"] = java_version(owlready2.JAVA_EXE)

    # A private World: default_world is process-global and would mix with anything else loaded.
    world = owlready2.World()
    try:
        with in_path.open("rb") as f:
            world.get_ontology("http://semrob.org/graph/reasoner-input#").load(
                fileobj=f, format="ntriples", only_local=True)
    except Exception as exc:  # owlready2's parser raises assorted types
        result["message"] = f"owlready2 could not read the reasoner input: {exc}"
        return _done(result, t0)

    try:
        owlready2.sync_reasoner_hermit(world, infer_property_values=property_values, debug=0)
    except owlready2.OwlReadyInconsistentOntologyError as exc:
        # owlready2 drops HermiT's output but raises from inside the CalledProcessError handler.
        hermit = _java_message(getattr(exc.__context__, "output", None))
        result.update(status="inconsistent", message=hermit or "Inconsistent ontology")
        return _done(result, t0)
    except owlready2.OwlReadyJavaError as exc:
        result["message"] = _java_message(str(exc).split("\n", 1)[-1]) or str(exc)
        return _done(result, t0)
    except Exception as exc:
        result["message"] = f"{type(exc).__name__}: {exc}"
        return _done(result, t0)

    result["triples"] = inferred_lines(world)
    # inconsistent_classes() walks owl:equivalentClass from owl:Nothing, which it includes.
    result["unsatisfiable"] = sorted(
        {c.iri for c in world.inconsistent_classes() if getattr(c, "iri", None)} - _BOTTOM)
    result["status"] = "ok"
    return _done(result, t0)


def _done(result: dict[str, Any], t0: float) -> dict[str, Any]:
    result["seconds"] = round(time.monotonic() - t0, 3)
    return result


def main(argv: list[str] | None = None) -> int:
    """Entry point: classify IN, write OUT, return the exit code."""
    args = sys.argv[1:] if argv is None else argv
    property_values = args[3:] == ["--property-values"]
    if len(args) != 3 + property_values or not args[2].isdigit():
        print("usage: python -m semrob.kb._hermit_worker IN.nt OUT.json MEMORY_MB "
              "[--property-values]", file=sys.stderr)
        return 2
    in_path, out_path, memory = Path(args[0]), Path(args[1]), int(args[2])
    # owlready2 and HermiT may chat; stdout is not ours to write on.
    with contextlib.redirect_stdout(sys.stderr):
        result = run(in_path.resolve(), memory, property_values=property_values)
    tmp = out_path.with_name(out_path.name + ".part")
    tmp.write_text(json.dumps(result))
    os.replace(tmp, out_path)  # the parent never reads half a file
    return 0


if __name__ == "__main__":
    sys.exit(main())
