"""What a reviewer found wrong in the command line's output and help, run for real."""

from __future__ import annotations

import json
import re
from dataclasses import fields

import pytest

from conftest import one_error_line, semrob_cli


def option_help(help_text: str, option: str) -> str:
    """The help text of one option in a command's ``--help`` (its lines joined), '' if none."""
    entries: dict[str, str] = {}
    current = None
    for line in help_text.split("Options:", 1)[1].splitlines():
        m = re.match(r"  (-\S.*?)(?:\s{2,}(\S.*))?$", line)
        if m:
            current = [name.split()[0] for name in m[1].split(", ")]
            for name in current:
                entries[name] = m[2] or ""
        elif current and line.strip():
            for name in current:
                entries[name] = (entries[name] + " " + line.strip()).strip()
    # click appends "[default: ...]" and "[required]": they are not help.
    return re.sub(r"\s*\[[^]]*\]", "", entries[option]).strip()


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


# --- 4. help texts ----------------------------------------------------------------------------

def test_ask_summary_is_not_cut_at_eg():
    result = semrob_cli("--help")
    summaries = dict(line.split(None, 1) for line in result.stdout.split("Commands:", 1)[1]
                     .splitlines() if line.strip())
    assert summaries["ask"] == "Ask a Prolog goal over the knowledge base."


def test_subsumes_usage_names_sub_and_super():
    result = semrob_cli("subsumes", "--help")
    assert result.stdout.splitlines()[0] == "Usage: semrob subsumes [OPTIONS] [SUB SUPER]"
    assert "--pairs" in result.stdout.split("Options:")[0]


def test_options_have_help():
    for command, option in [(("label",), "--hand"), (("datasets", "generate"), "--out"),
                            (("datasets", "generate"), "--seed"),
                            (("task", "export-plan"), "--out"), (("c45", "cv"), "--seed"),
                            (("c45", "cv"), "--folds"), (("task", "add"), "--hand")]:
        result = semrob_cli(*command, "--help")
        assert result.returncode == 0
        text = option_help(result.stdout, option)
        assert len(text.split()) >= 3, (command, option, text)


def test_label_hand_names_the_manifest():
    # Not task add's left_hand/right_hand choice: a demonstration's manifest names its hands.
    result = semrob_cli("label", "--help")
    assert option_help(result.stdout, "--hand") == (
        "The hand whose states are labelled, as the demonstration's manifest names it "
        "(e.g. right_hand).")


def test_perceive_set_lists_the_settings(tmp_path):
    from semrob.perception.detector import DetectorConfig
    names = [f.name for f in fields(DetectorConfig)]
    result = semrob_cli("perceive", "--help")
    assert option_help(result.stdout, "--set").endswith(
        "NAME is one of " + ", ".join(names) + ".")
    result = semrob_cli("perceive", str(tmp_path / "nowhere"), "--out",
                        str(tmp_path / "states.csv"), "--set", "nosuch=1")
    assert one_error_line(result) == ("semrob: error: detector: unknown detector setting "
                                      "'nosuch'; settings are " + ", ".join(names))


def test_task_list_involving_says_roles_count():
    result = semrob_cli("task", "list", "--help")
    assert option_help(result.stdout, "--involving") == (
        "Only tasks with a step whose activity, or a role's class or bound individual, is of "
        "this class (by subsumption).")
