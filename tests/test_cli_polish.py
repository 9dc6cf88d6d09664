"""What a reviewer found wrong in the command line's output and help, run for real."""

from __future__ import annotations

import json

from conftest import semrob_cli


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
