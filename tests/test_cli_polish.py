"""What a reviewer found wrong in the command line's output and help, run for real."""

from __future__ import annotations

import json
import re

import pytest

from conftest import one_error_line, semrob_cli


# --- 1. --format json ends its output with a newline ---------------------------------------

def test_query_json_and_xml_end_with_one_newline(kb_dir):
    select = "SELECT ?o WHERE { ?o a <http://www.w3.org/2002/07/owl#Ontology> } LIMIT 1"
    for sparql in (select, "ASK { ?s ?p ?o }"):
        for fmt in ("json", "xml"):
            result = semrob_cli("query", sparql, "--format", fmt, kb=kb_dir)
            assert result.returncode == 0, result.stderr
            assert result.stdout.endswith("\n") and not result.stdout.endswith("\n\n"), (
                fmt, result.stdout[-20:])
    result = semrob_cli("query", "ASK { ?s ?p ?o }", "--format", "json", kb=kb_dir)
    assert result.stdout.splitlines() == ['{"head":{},"boolean":true}']
    assert json.loads(result.stdout) == {"head": {}, "boolean": True}
    result = semrob_cli("query", "ASK { ?s ?p ?o }", "--format", "csv", kb=kb_dir)
    assert result.stdout == "true\n"


# --- 2. a Prolog error names the asker's goal, not semrob's limit/2 around it --------------

def test_ask_unknown_procedure_without_the_limit_wrapper(kb_dir):
    result = semrob_cli("ask", "nosuchpred(X)", kb=kb_dir)
    assert result.returncode == 1
    assert one_error_line(result) == ("semrob: error: nosuchpred(X): Unknown procedure: "
                                      "nosuchpred/1")
    result = semrob_cli("ask", "member(X, [1]), nosuch(X)", kb=kb_dir)
    assert one_error_line(result) == ("semrob: error: member(X, [1]), nosuch(X): Unknown "
                                      "procedure: nosuch/1")
    # A context the asker wrote stays.
    result = semrob_cli("ask", "X is foo + 1", kb=kb_dir)
    assert one_error_line(result) == ("semrob: error: X is foo + 1: is/2: Arithmetic: "
                                      "`foo/0' is not a function")


def test_ask_batch_unknown_procedure_without_the_batch_wrapper():
    from semrob.prolog.engine import get_engine
    from semrob.errors import PrologError
    with pytest.raises(PrologError) as caught:
        get_engine().ask_batch(["nosuchpred(X)"])
    assert str(caught.value) == "nosuchpred(X): Unknown procedure: nosuchpred/1"


# --- 3. doctor: Weka's version, and HermiT run for real -------------------------------------

def test_doctor_shows_weka_version_and_hermit():
    result = semrob_cli("doctor")
    assert result.returncode == 0, result.stdout
    lines = {line.split()[0]: line for line in result.stdout.splitlines()}
    assert re.fullmatch(r"Weka +\d+(\.\d+)+", lines["Weka"]), lines["Weka"]
    assert re.fullmatch(r"HermiT +\d+(\.\d+)+", lines["HermiT"]), lines.get("HermiT")
