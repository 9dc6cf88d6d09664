"""The real ``semrob`` command in child processes: outputs, and bad input changing nothing."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.conftest import semrob_cli


def snapshot(kb: Path) -> list[str]:
    result = semrob_cli("export", "--format", "nquads", "-", kb=kb)
    assert result.returncode == 0, result.stderr
    return sorted(result.stdout.splitlines())


def test_init_load_query_ask(kb_dir, knowrob_owl):
    assert semrob_cli("load", str(knowrob_owl), kb=kb_dir).returncode == 0
    assert semrob_cli("subsumes", "knowrob:Bread", "semrob:Something", kb=kb_dir).stdout == "true\n"
    assert semrob_cli("subsumes", "semrob:Bread", "semrob:Tool", kb=kb_dir).stdout == "false\n"
    table = semrob_cli("query", "SELECT ?c WHERE { ?c rdfs:subClassOf semrob:Fruit } ORDER BY ?c",
                       kb=kb_dir)
    assert table.stdout.split() == ["c", "semrob:Apple", "semrob:Banana", "semrob:Orange"]
    as_json = json.loads(semrob_cli("query", "ASK { semrob:Orange rdfs:subClassOf+ semrob:Food }",
                                    "--format", "json", kb=kb_dir).stdout)
    assert as_json["boolean"] is True
    csv = semrob_cli("query", "SELECT ?c WHERE { ?c rdfs:subClassOf semrob:Fruit }", "--format",
                     "csv", kb=kb_dir).stdout.splitlines()
    assert csv[0] == "c" and len(csv) == 4
    construct = semrob_cli("query", "CONSTRUCT { ?c a owl:Class } WHERE { ?c rdfs:subClassOf "
                           "semrob:Fruit }", "--format", "ntriples", kb=kb_dir)
    assert construct.stdout.count("\n") == 3
    ask = semrob_cli("ask", "subclass_of(semrob:'Orange', semrob:'Food')", kb=kb_dir)
    assert ask.stdout == "true\n"
    hands = semrob_cli("ask", "instance_of(H, semrob:'Hand')", "--format", "json", kb=kb_dir)
    assert {a["H"] for a in json.loads(hands.stdout)["answers"]} == {
        "http://semrob.org/ontology/semrob.owl#LeftHand",
        "http://semrob.org/ontology/semrob.owl#RightHand"}
    under = semrob_cli("classes", "--under", "semrob:Fruit", kb=kb_dir).stdout.split()
    # semrob:Fruit ≡ knowrob:EdibleFruit, so KnowRob's fruit classes are below it too
    assert {"semrob:Apple", "semrob:Banana", "semrob:Orange", "knowrob:EdibleFruit"} <= set(under)


def test_update_then_query(kb_dir):
    result = semrob_cli("query", "INSERT DATA { semrob:orange_1 a semrob:Orange }", kb=kb_dir)
    assert result.returncode == 0 and result.stdout.startswith("ok:")
    ask = semrob_cli("ask", "instance_of(semrob:orange_1, semrob:'Fruit')", kb=kb_dir)
    assert ask.stdout == "true\n"


def test_pairs_from_stdin_with_header(kb_dir):
    pairs = "sub\tsuper\nsemrob:Bread\tsemrob:Food\nsemrob:Knife\tsemrob:Food\n"
    result = semrob_cli("subsumes", "--pairs", "-", kb=kb_dir, input=pairs)
    assert result.stdout == "true\nfalse\n" and result.stderr == ""


def test_pairs_with_names_that_are_no_class_answer_false_with_a_note_each(kb_dir, tmp_path):
    pairs = tmp_path / "pairs.tsv"
    unknown = [f"semrob:NoSuch{i}" for i in range(12)]
    pairs.write_text("semrob:Bread\tsemrob:Food\n" + "".join(
        f"{name}\tsemrob:Food\nsemrob:Bread\t{name}\n" for name in unknown))
    result = semrob_cli("subsumes", "--pairs", str(pairs), kb=kb_dir)
    assert result.returncode == 0 and result.stdout == "true\n" + "false\n" * 24
    notes = result.stderr.splitlines()
    # Each name once, at its first line, ten of them, then how many more.
    assert notes[:2] == [f"semrob: note: {pairs}:2: semrob:NoSuch0 is not a class in the "
                         "knowledge base", f"semrob: note: {pairs}:4: semrob:NoSuch1 is not a "
                         "class in the knowledge base"]
    assert len(notes) == 11 and notes[-1] == (f"semrob: note: {pairs}: 2 more names are not "
                                              "classes in the knowledge base")


def test_export_round_trips_through_rdflib(kb_dir, tmp_path):
    import rdflib
    for fmt, rdflib_fmt in [("rdfxml", "xml"), ("turtle", "turtle"), ("ntriples", "nt")]:
        out = tmp_path / f"kb.{fmt}"
        assert semrob_cli("export", "--format", fmt, str(out), kb=kb_dir).returncode == 0
        graph = rdflib.Graph().parse(out, format=rdflib_fmt)
        assert len(graph) == len(snapshot(kb_dir))


def test_help_everywhere():
    for command in ["", "init", "load", "query", "ask", "subsumes", "classes", "export",
                    "reason", "doctor", "demo"]:
        result = semrob_cli(*([command] if command else []), "--help")
        assert result.returncode == 0 and "Usage:" in result.stdout


def test_doctor_lists_versions():
    result = semrob_cli("doctor")
    assert result.returncode == 0, result.stdout
    for name in ["Python", "SWI-Prolog", "pyswip", "Java", "pyoxigraph", "owlready2",
                 "scikit-learn", "numba", "OpenCV", "matplotlib", "Weka"]:
        assert name in result.stdout
    assert "MISSING" not in result.stdout


def test_demo_runs_the_main_job(tmp_path):
    out = tmp_path / "demo"
    result = semrob_cli("demo", "--out", str(out))
    assert result.returncode == 0, result.stderr
    text = result.stdout
    assert "semrob:Bread ⊑ semrob:Food" in text and "semrob:Something" in text
    assert "→ Reach" in text and "→ Cut" in text and "packing/s1-normal" in text
    assert "packing average" in text and "83.15" in text
    assert "Orange ⊑ Fruit ⊑ Food ⊑ Something" in text
    assert "Prolog and compiled paths agree on 7/7" in text and "knowledge-base fallback" in text
    assert "Pick_Fruit = [Reach(Something)]" in text
    assert ("Place_Fruit_inBox = [Take(Something), PutSomethingSomewhere(Something, Something), "
            "Release(Something)]") in text
    assert "place(object_in_hand=orange_1, target=box_1)" in text
    assert "Pick_Fruit: done" in text and "Place_Fruit_inBox: done" in text
    for name in ("timeline", "confusion", "dependencies"):
        assert (out / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "rules.pl").exists() and (out / "model.json").exists()
    again = semrob_cli("demo", "--out", str(out))  # a second run starts afresh
    assert again.returncode == 0, again.stderr


def test_kb_from_environment(kb_dir):
    result = semrob_cli("subsumes", "Bread", "Food", env={"SEMROB_KB": str(kb_dir)})
    assert result.stdout == "true\n"


BAD_INPUTS = {
    "malformed turtle": (["load", "{bad_ttl}"], "bad.ttl"),
    "malformed rdfxml": (["load", "{bad_owl}"], "bad.owl"),
    "missing import": (["load", "{missing_import}"], "gone.ttl"),
    "import cycle": (["load", "{cycle}"], "import cycle"),
    "unknown prefix": (["subsumes", "knowrb:Bread", "semrob:Food"],
                       "error: SUB: unknown prefix 'knowrb'"),
    "sparql syntax": (["query", "SELEKT ?x WHERE { ?x ?p ?o }"], "SPARQL syntax error"),
    "sparql update syntax": (["query", "INSERT DATA { semrob:a semrob:b }"], "SPARQL update"),
    "sparql unknown prefix": (["query", 'SELECT ?x WHERE { ?x rdfs:label "a:b" ; a foo:Bar }'],
                              "unknown prefix 'foo'"),
    "sparql unknown prefix in a subject": (["query", "SELECT * WHERE { foo:a ?p ?o }"],
                                           "unknown prefix 'foo'"),
    "sparql update unknown prefix": (["query", "INSERT DATA { zz:a zz:b zz:c }"],
                                     "unknown prefix 'zz'"),
    "prolog syntax": (["ask", "subclass_of(X"], "syntax error"),
    "hostile name": (["subsumes", "Something", "bread'), halt, ('x"],
                     "error: SUPER: \"bread'), halt, ('x\" is not a valid IRI"),
    "hostile class": (["classes", "--under", "x'),shell('touch /tmp/semrob-pwned'),('y"],
                      "not a valid IRI"),
    "hostile class no spaces": (["classes", "--under", "x'),shell(true),('y"], "no class"),
    "unknown class": (["classes", "--under", "semrob:NoSuchThing"], "no class semrob:NoSuchThing"),
    "bad pairs line": (["subsumes", "--pairs", "{bad_pairs}"], "pairs.tsv:2"),
    "pairs not utf-8": (["subsumes", "--pairs", "{latin1_pairs}"], "latin1.tsv: the pairs are "
                        "not UTF-8"),
    "server host": (["serve", "--host", "nonexistent.invalid", "--port", "0"], "--host"),
    "catalog folder": (["load", "--catalog", "{folder}", "{bad_ttl}"], "the catalog is a folder"),
    "iri with a space": (["query", "INSERT DATA { <http://a> <http://b> <http:c d> }"],
                         "expected IRI"),
    "endpoint option for a folder": (["--update-url", "http://127.0.0.1:9/update", "query",
                                      "ASK {}"], "--update-url is for a SPARQL endpoint"),
    # Nested past what the parsers' stacks take, these used to end the process (signal 11).
    "deep sparql": (["query", "ASK { FILTER(" + "(" * 5000 + "1" + ")" * 5000 + ") }"],
                    "brackets nest 5002 deep"),
    "deep sparql update": (["query", "INSERT DATA { <urn:a> <urn:b> " + "(" * 5000 + ")" * 5000
                            + " }"], "brackets nest 5001 deep"),
    "deep prolog goal": (["ask", "X = " + "[" * 20000 + "]" * 20000], "brackets nest 20000 deep"),
    "deep prolog answer": (["ask", "numlist(1, 5000, L), foldl([_, A, f(A)]>>true, L, a, T)"],
                           "the answer nests deeper than semrob can read"),
    "missing file": (["load", "{nowhere}"], "file not found"),
    "prolog error": (["ask", "X is foo + 1"], "Arithmetic"),
    "unsafe goal": (["ask", "--safe", "shell('touch /tmp/semrob-pwned')"], "refused"),
    # Even without --safe: halt would end semrob without a word (exit 0, no answer).
    "halt": (["ask", "true, halt"], "halt would end semrob's process"),
    "halt with a status": (["ask", "findall(x, halt(3), _)"], "halt would end"),
    "empty goal": (["ask", ""], "empty goal"),
    "unknown prefix in prolog": (["ask", "subclass_of(knowrb:'Bread', C)"],
                                 "prefix `knowrb' does not exist"),
}


@pytest.fixture()
def bad_files(tmp_path):
    (tmp_path / "bad.ttl").write_text("@prefix ex: <http://e.org/> . ex:a ex:b .")
    (tmp_path / "bad.owl").write_text('<?xml version="1.0"?><rdf:RDF xmlns:rdf='
                                      '"http://www.w3.org/1999/02/22-rdf-syntax-ns#"><oops')
    (tmp_path / "mi.ttl").write_text("@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
                                     "<http://e.org/mi> a owl:Ontology ; owl:imports <gone.ttl> .")
    (tmp_path / "c1.ttl").write_text("@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
                                     "<http://e.org/c1> a owl:Ontology ; owl:imports <c2.ttl> .")
    (tmp_path / "c2.ttl").write_text("@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
                                     "<http://e.org/c2> a owl:Ontology ; owl:imports <c1.ttl> .")
    (tmp_path / "pairs.tsv").write_text("semrob:Bread\tsemrob:Food\nonly-one-column\n")
    (tmp_path / "latin1.tsv").write_bytes(b"semrob:Caf\xe9\tsemrob:Food\n")
    return {"bad_ttl": tmp_path / "bad.ttl", "bad_owl": tmp_path / "bad.owl",
            "missing_import": tmp_path / "mi.ttl", "cycle": tmp_path / "c1.ttl",
            "bad_pairs": tmp_path / "pairs.tsv", "nowhere": tmp_path / "nowhere.ttl",
            "latin1_pairs": tmp_path / "latin1.tsv", "folder": tmp_path}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_one_line_nonzero_and_changes_nothing(kb_dir, bad_files, case):
    args, expected = BAD_INPUTS[case]
    args = [str(bad_files[a[1:-1]]) if a[:1] == "{" and a[1:-1] in bad_files else a
            for a in args]
    before = snapshot(kb_dir)
    pwned = Path("/tmp/semrob-pwned")
    pwned.unlink(missing_ok=True)
    result = semrob_cli(*args, kb=kb_dir)
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("semrob: error:"), result.stderr
    assert expected in lines[0]
    assert not pwned.exists()
    assert snapshot(kb_dir) == before


def test_kb_path_that_is_a_file(tmp_path):
    f = tmp_path / "not-a-dir"
    f.write_text("x")
    result = semrob_cli("query", "ASK {}", kb=f)
    assert result.returncode == 1 and "is a file" in result.stderr
    assert f.read_text() == "x"
    # Commands that can do without a knowledge base do not quietly ignore a wrong one.
    demo = Path(__file__).resolve().parents[1] / "datasets" / "sandwich" / "s1-normal"
    perceived = semrob_cli("perceive", str(demo), "--out", str(tmp_path / "s.csv"), kb=f)
    assert perceived.returncode == 1 and "not a semrob knowledge base" in perceived.stderr
    assert not (tmp_path / "s.csv").exists()


def test_named_graphs_keep_their_names_in_and_out(kb_dir, tmp_path):
    trig = tmp_path / "g.trig"
    trig.write_text("@prefix ex: <http://example.org/> .\nex:g1 { ex:a ex:b ex:c . }\n"
                    "ex:d ex:e ex:f .\n")
    loaded = semrob_cli("load", str(trig), kb=kb_dir)
    assert "into graph:asserted, http://example.org/g1 (2 new)" in loaded.stdout, loaded.stdout
    quads = semrob_cli("export", "-", "--graph", "http://example.org/g1", "--format", "nquads",
                       kb=kb_dir).stdout
    assert quads.strip() == ("<http://example.org/a> <http://example.org/b> "
                             "<http://example.org/c> <http://example.org/g1> .")
    update = semrob_cli("query", "INSERT DATA { <http://e/a> <http://e/b> <http://e/c> }",
                        "--format", "json", kb=kb_dir)
    doc = json.loads(update.stdout)
    assert doc["update"] == "ok" and doc["quads_after"] == doc["quads_before"] + 1
    refused = semrob_cli("query", "INSERT DATA { <http://e/a> <http://e/b> <http://e/d> }",
                         "--format", "csv", kb=kb_dir)
    assert refused.returncode == 1 and "an update gives no result" in refused.stderr


def test_a_knowledge_base_whose_store_is_gone_is_refused_not_answered_from_its_cache(kb_dir):
    import shutil
    assert semrob_cli("subsumes", "Bread", "Food", kb=kb_dir).stdout == "true\n"
    shutil.rmtree(kb_dir / "store")
    result = semrob_cli("subsumes", "Bread", "Food", kb=kb_dir)
    assert result.returncode == 1 and "store/) is missing" in result.stderr
    assert not (kb_dir / "store").exists()


def test_export_writes_what_the_extension_says_and_load_reads_it_back(kb_dir, tmp_path):
    for name, first in (("kb.owl", "<?xml"), ("kb.ttl", "@prefix"), ("kb.nt", "<http")):
        assert semrob_cli("export", str(tmp_path / name), kb=kb_dir).returncode == 0
        assert (tmp_path / name).read_text().startswith(first), name
    # A .owl file that holds Turtle loads too: the first character tells.
    turtle_owl = tmp_path / "turtle.owl"
    assert semrob_cli("export", str(turtle_owl), "--format", "turtle", kb=kb_dir).returncode == 0
    other = tmp_path / "other"
    assert semrob_cli("init", kb=other).returncode == 0
    for name in ("kb.owl", "turtle.owl"):
        loaded = semrob_cli("load", str(tmp_path / name), kb=other)
        assert loaded.returncode == 0, loaded.stderr
    # A name that ends in a slash means a folder: refused, and no file of that name written.
    folder = semrob_cli("export", str(tmp_path / "out.ttl") + "/", kb=kb_dir)
    assert folder.returncode == 1 and "names a folder" in folder.stderr
    assert len(folder.stderr.splitlines()) == 1 and not (tmp_path / "out.ttl").exists()
    existing = semrob_cli("export", str(tmp_path), kb=kb_dir)
    assert existing.returncode == 1 and len(existing.stderr.splitlines()) == 1, existing.stderr


def test_missing_kb(tmp_path):
    result = semrob_cli("query", "ASK {}", kb=tmp_path / "none")
    assert result.returncode == 1 and "semrob init" in result.stderr
    assert not (tmp_path / "none").exists() or not any((tmp_path / "none").iterdir())


def test_locked_kb(kb_dir):
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import sys, time
            from semrob.kb.knowledge_base import KnowledgeBase
            kb = KnowledgeBase.open({str(kb_dir)!r})
            print("open", flush=True)
            sys.stdin.read()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "open"
        result = semrob_cli("query", "INSERT DATA { semrob:a a semrob:Orange }", kb=kb_dir)
        assert result.returncode == 1
        assert "locked by process" in result.stderr and len(result.stderr.splitlines()) == 1
    finally:
        holder.communicate("", timeout=30)
    assert "semrob.owl#a>" not in "".join(snapshot(kb_dir))


def _holding(kb_dir, read_only: bool) -> subprocess.Popen:
    """A process that holds the knowledge base open (to read or to write) until its stdin ends."""
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import sys
            from semrob.kb.knowledge_base import KnowledgeBase
            kb = KnowledgeBase.open({str(kb_dir)!r}, read_only={read_only})
            print(len(kb), flush=True)
            sys.stdin.read()
            kb.close()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert int(holder.stdout.readline()) > 0
    return holder


def test_commands_that_only_read_run_while_another_process_reads(kb_dir):
    holder = _holding(kb_dir, read_only=True)
    try:
        for command in (["query", "ASK { ?s a owl:Class }"], ["subsumes", "Bread", "Food"],
                        ["ask", "subclass_of(semrob:'Bread', semrob:'Food')"],
                        ["classes", "--under", "semrob:Fruit"], ["export", "-"]):
            result = semrob_cli(*command, kb=kb_dir)
            assert result.returncode == 0 and result.stdout, (command, result.stderr)
        # A writer waits for every reader: refused in one line, the reader's view unchanged.
        before = snapshot(kb_dir)
        written = semrob_cli("query", "INSERT DATA { semrob:a a semrob:Orange }", kb=kb_dir)
        assert written.returncode == 1 and len(written.stderr.splitlines()) == 1
        assert "is open in another process to read" in written.stderr
        assert snapshot(kb_dir) == before
    finally:
        holder.communicate("", timeout=30)
    assert semrob_cli("query", "INSERT DATA { semrob:a a semrob:Orange }",
                      kb=kb_dir).returncode == 0


def test_a_reader_is_refused_while_a_process_writes(kb_dir):
    holder = _holding(kb_dir, read_only=False)
    try:
        result = semrob_cli("subsumes", "Bread", "Food", kb=kb_dir)
        assert result.returncode == 1 and "locked by process" in result.stderr
        assert len(result.stderr.splitlines()) == 1
    finally:
        holder.communicate("", timeout=30)


def test_a_knowledge_base_opened_read_only_refuses_every_write(kb_dir):
    from semrob.errors import CapabilityError
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.kb.store import Capability
    before = snapshot(kb_dir)
    with KnowledgeBase.open(kb_dir, read_only=True) as kb:
        assert kb.read_only and not Capability.UPDATE & kb.store.capabilities
        assert kb.subsumes("Bread", "Food")
        for write in (lambda: kb.update("INSERT DATA { semrob:a a semrob:Orange }"),
                      lambda: kb.load_semrob_ontology(),
                      lambda: kb.store.add([]), lambda: kb.store.update("CLEAR ALL")):
            with pytest.raises(CapabilityError, match="read-only"):
                write()
    assert snapshot(kb_dir) == before
    with pytest.raises(CapabilityError):
        KnowledgeBase.open(kb_dir, create=True, read_only=True)
    assert not Capability.PERSISTENT & KnowledgeBase.in_memory().store.capabilities


def test_init_twice_is_refused(kb_dir):
    before = snapshot(kb_dir)
    result = semrob_cli("init", kb=kb_dir)
    assert result.returncode == 1 and "already exists" in result.stderr
    assert snapshot(kb_dir) == before
