"""Loading every syntax, imports through catalogs, and bad documents leaving the KB unchanged."""

import io
from pathlib import Path

import pytest

from semrob import vocab
from semrob.errors import ImportCycleError, OntologyImportError, ParseError, UnresolvableImportError
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.kb.store import RdfSyntax

PREFIX = "@prefix owl: <http://www.w3.org/2002/07/owl#> .\n" \
         "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n" \
         "@prefix ex: <http://example.org/a#> .\n"


def snapshot(kb: KnowledgeBase) -> bytes:
    buf = io.BytesIO()
    kb.export(buf, RdfSyntax.NQUADS)
    return b"\n".join(sorted(buf.getvalue().splitlines()))


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def ontology(iri: str, imports=(), body: str = "") -> str:
    imp = "".join(f" ; owl:imports <{i}>" for i in imports)
    return PREFIX + f"<{iri}> a owl:Ontology{imp} .\n" + body


def test_each_syntax_loads(tmp_path):
    kb = KnowledgeBase.in_memory()
    write(tmp_path / "a.ttl", PREFIX + "ex:A rdfs:subClassOf ex:B .")
    write(tmp_path / "b.nt", "<http://example.org/a#B> <http://www.w3.org/2000/01/rdf-schema#subClassOf> <http://example.org/a#C> .\n")
    write(tmp_path / "c.owl", '<?xml version="1.0"?>\n<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
          'xmlns:rdfs="http://www.w3.org/2000/01/rdf-schema#"><rdf:Description rdf:about="http://example.org/a#C">'
          '<rdfs:subClassOf rdf:resource="http://example.org/a#D"/></rdf:Description></rdf:RDF>\n')
    write(tmp_path / "d.owx", '<?xml version="1.0"?>\n<Ontology xmlns="http://www.w3.org/2002/07/owl#" '
          'ontologyIRI="http://example.org/d"><Declaration><Class IRI="http://example.org/a#D"/></Declaration>'
          '<SubClassOf><Class IRI="http://example.org/a#D"/><Class IRI="http://example.org/a#E"/></SubClassOf>'
          '</Ontology>\n')
    kb.load(sorted(tmp_path.iterdir()))
    assert kb.subsumes("http://example.org/a#A", "http://example.org/a#E")
    assert "http://example.org/d" in kb.ontologies()


def test_imports_resolve_through_catalog_package_and_http(tmp_path):
    (tmp_path / "lib").mkdir()
    write(tmp_path / "lib" / "base.ttl", ontology("http://example.org/base", body="ex:B rdfs:subClassOf ex:Top ."))
    write(tmp_path / "lib" / "mid.ttl", ontology("http://example.org/mid", ["http://example.org/base"],
                                                 "ex:M rdfs:subClassOf ex:B ."))
    write(tmp_path / "top.ttl", ontology("http://example.org/top", ["package://lib/owl/mid.owl"],
                                         "ex:T rdfs:subClassOf ex:M ."))
    write(tmp_path / "catalog.xml",
          '<catalog xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">'
          '<uri name="package://lib/owl/mid.owl" uri="lib/mid.ttl"/>'
          '<rewriteURI uriStartString="http://example.org/" rewritePrefix="lib/"/></catalog>')
    # http://example.org/base rewrites to lib/base — no extension, so map exactly too
    write(tmp_path / "lib" / "base", (tmp_path / "lib" / "base.ttl").read_text())
    kb = KnowledgeBase.in_memory()
    report = kb.load([tmp_path / "top.ttl"], catalog=tmp_path / "catalog.xml")
    assert [p.name for p in report.documents] == ["base", "mid.ttl", "top.ttl"]
    assert kb.subsumes("http://example.org/a#T", "http://example.org/a#Top")


def test_catalog_beside_the_document_is_used(tmp_path):
    write(tmp_path / "base.ttl", ontology("http://example.org/base"))
    write(tmp_path / "top.ttl", ontology("http://example.org/top", ["http://example.org/base"]))
    write(tmp_path / "catalog-v001.xml",
          '<catalog xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">'
          '<uri name="http://example.org/base" uri="base.ttl"/></catalog>')
    kb = KnowledgeBase.in_memory()
    assert len(kb.load([tmp_path / "top.ttl"]).documents) == 2


def test_import_already_in_the_kb_needs_no_file(tmp_path):
    kb = KnowledgeBase.in_memory()
    kb.load([write(tmp_path / "base.ttl", ontology("http://example.org/base"))])
    kb.load([write(tmp_path / "top.ttl", ontology("http://example.org/top", ["http://example.org/base"]))])
    assert kb.ontologies() == ["http://example.org/base", "http://example.org/top"]


def test_an_import_already_in_the_kb_is_not_read_again_even_where_it_resolves(tmp_path):
    # KnowRob-style: pancake-making imports knowrob by package://, which a catalog maps to the
    # file. Read again, knowrob's blank nodes (restrictions, lists) would be copied a second time.
    base = write(tmp_path / "base.ttl", ontology("http://example.org/base") +
                 "<http://example.org/A> rdfs:subClassOf [ a owl:Restriction ] .\n")
    top = write(tmp_path / "top.ttl", ontology("http://example.org/top", ["package://x/base"]))
    catalog = tmp_path / "catalog-v001.xml"
    catalog.write_text('<?xml version="1.0"?>\n<catalog xmlns="urn:oasis:names:tc:entity:xmlns:'
                       f'xml:catalog">\n  <uri name="package://x/base" uri="{base.as_uri()}"/>'
                       "\n</catalog>\n")
    kb = KnowledgeBase.in_memory()
    first = kb.load([top], catalog=catalog)
    assert [d.name for d in first.documents] == ["base.ttl", "top.ttl"]
    size = len(snapshot(kb))
    kb2_report = kb.load([top], catalog=catalog)
    assert [d.name for d in kb2_report.documents] == ["top.ttl"]
    assert len(snapshot(kb)) == size  # nothing of base copied again


@pytest.mark.parametrize("case", ["cycle", "unresolvable", "missing_file", "malformed_turtle",
                                  "malformed_rdfxml", "missing_root", "malformed_catalog"])
def test_bad_loads_change_nothing(tmp_path, case):
    kb = KnowledgeBase.in_memory()
    kb.load_semrob_ontology()
    before = snapshot(kb)
    catalog = None
    if case == "cycle":
        write(tmp_path / "a.ttl", ontology("http://example.org/a", ["b.ttl"]))
        write(tmp_path / "b.ttl", ontology("http://example.org/b", ["a.ttl"]))
        files, error, text = [tmp_path / "a.ttl"], ImportCycleError, "a.ttl -> b.ttl -> a.ttl"
    elif case == "unresolvable":
        write(tmp_path / "a.ttl", ontology("http://example.org/a", ["http://example.org/nowhere"]))
        files, error, text = [tmp_path / "a.ttl"], UnresolvableImportError, "http://example.org/nowhere"
    elif case == "missing_file":
        write(tmp_path / "a.ttl", ontology("http://example.org/a", ["gone.ttl"]))
        files, error, text = [tmp_path / "a.ttl"], OntologyImportError, "gone.ttl"
    elif case == "malformed_turtle":
        write(tmp_path / "ok.ttl", PREFIX + "ex:A rdfs:subClassOf ex:B .")
        write(tmp_path / "bad.ttl", PREFIX + "ex:A rdfs:subClassOf .")
        files, error, text = [tmp_path / "ok.ttl", tmp_path / "bad.ttl"], ParseError, "bad.ttl"
    elif case == "malformed_rdfxml":
        write(tmp_path / "bad.owl", '<?xml version="1.0"?><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#"><rdf:Description>')
        files, error, text = [tmp_path / "bad.owl"], ParseError, "bad.owl"
    elif case == "missing_root":
        files, error, text = [tmp_path / "nope.ttl"], ParseError, "file not found"
    else:
        write(tmp_path / "a.ttl", ontology("http://example.org/a"))
        catalog = write(tmp_path / "cat.xml", "<catalog><uri")
        files, error, text = [tmp_path / "a.ttl"], ParseError, "catalog"
    with pytest.raises(error, match=text.replace(".", r"\.").replace("-", r"\-")):
        kb.load(files, catalog=catalog)
    assert snapshot(kb) == before


def test_large_loads_take_the_bulk_path_and_report_progress(tmp_path, monkeypatch):
    from semrob.kb import loading
    monkeypatch.setattr(loading, "BULK_THRESHOLD", 10)
    lines = "".join(f"ex:C{i} rdfs:subClassOf ex:C{i + 1} .\n" for i in range(100))
    kb = KnowledgeBase.in_memory()
    seen = []
    kb.load([write(tmp_path / "chain.ttl", PREFIX + lines)], progress=lambda d, t: seen.append((d, t)))
    assert seen[-1] == (100, 100)
    assert kb.subsumes("http://example.org/a#C0", "http://example.org/a#C100")
    assert set(kb.store.graphs()) == {__import__("pyoxigraph").NamedNode(vocab.GRAPH_ASSERTED)}


def _restrictions(kb: KnowledgeBase) -> dict[str, set[str]]:
    rows = kb.query("PREFIX owl: <http://www.w3.org/2002/07/owl#> SELECT ?c ?p WHERE { "
                    "?c rdfs:subClassOf ?r . ?r owl:onProperty ?p }")
    out: dict[str, set[str]] = {}
    for row in rows.bindings():
        out.setdefault(row["c"].value, set()).add(row["p"].value)
    return out


BLANK_XML = ('<?xml version="1.0"?>\n<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax'
             '-ns#" xmlns:rdfs="http://www.w3.org/2000/01/rdf-schema#" xmlns:owl="http://www.w3.'
             'org/2002/07/owl#">\n<owl:Class rdf:about="http://example.org/a#{c}"><rdfs:subClassOf>'
             '<owl:Restriction><owl:onProperty rdf:resource="http://example.org/a#{p}"/>'
             '</owl:Restriction></rdfs:subClassOf></owl:Class>\n</rdf:RDF>\n')


def test_blank_nodes_of_different_files_never_meet_even_under_one_label(tmp_path):
    # Both files call their restriction _:r (or rdf:nodeID="r"); they are two restrictions.
    kb = KnowledgeBase.in_memory()
    a = write(tmp_path / "a.ttl", PREFIX + "ex:A rdfs:subClassOf _:r . _:r owl:onProperty ex:p .")
    b = write(tmp_path / "b.ttl", PREFIX + "ex:B rdfs:subClassOf _:r . _:r owl:onProperty ex:q .")
    c = write(tmp_path / "c.rdf", BLANK_XML.replace("<owl:Restriction>",
                                                    '<owl:Restriction rdf:nodeID="r">')
              .format(c="C", p="s"))
    kb.load([a])
    kb.load([b, c])
    ex = "http://example.org/a#"
    assert _restrictions(kb) == {ex + "A": {ex + "p"}, ex + "B": {ex + "q"}, ex + "C": {ex + "s"}}


@pytest.mark.parametrize("name, text", [
    ("anonymous.ttl", PREFIX + "ex:A rdfs:subClassOf [ owl:onProperty ex:p ] , _:r . "
                               "_:r owl:onProperty ex:q ."),
    ("anonymous.rdf", BLANK_XML.format(c="A", p="p")),
    ("anonymous.nq", "_:r <http://www.w3.org/2002/07/owl#onProperty> <http://example.org/a#p> "
                     "_:g .\n<http://example.org/a#A> <http://www.w3.org/2000/01/rdf-schema#"
                     "subClassOf> _:r _:g .\n"),
    ("anonymous.owx", '<?xml version="1.0"?>\n<Ontology xmlns="http://www.w3.org/2002/07/owl#" '
                      'ontologyIRI="http://example.org/x"><SubClassOf><Class IRI="http://example.'
                      'org/a#A"/><ObjectSomeValuesFrom><ObjectProperty IRI="http://example.org/a#'
                      'p"/><Class IRI="http://example.org/a#B"/></ObjectSomeValuesFrom></SubClassOf>'
                      '</Ontology>\n')])
def test_loading_an_unchanged_file_again_adds_nothing(tmp_path, name, text):
    kb = KnowledgeBase.in_memory()
    path = write(tmp_path / name, text)
    kb.load([path])
    before = snapshot(kb)
    kb.load([path])
    assert snapshot(kb) == before
    # A copy elsewhere or an edited file is another document, and its nodes are its own.
    for other in (tmp_path / ("copy-" + name), path):
        kb.load([write(other, text + ("\n" if other == path else ""))])
        assert len(snapshot(kb).splitlines()) > len(before.splitlines())
        before = snapshot(kb)


def test_identical_files_with_relative_iris_keep_their_own_blank_nodes(tmp_path):
    # <#A> resolves against each file's own location: two documents that say different things.
    text = PREFIX + "<#A> rdfs:subClassOf _:r . _:r owl:onProperty <#p> ."
    (tmp_path / "x").mkdir()
    (tmp_path / "y").mkdir()
    a, b = write(tmp_path / "x" / "o.ttl", text), write(tmp_path / "y" / "o.ttl", text)
    kb = KnowledgeBase.in_memory()
    kb.load([a, b])
    assert _restrictions(kb) == {f.as_uri() + "#A": {f.as_uri() + "#p"} for f in (a, b)}


def test_blank_nodes_inside_triple_terms_are_the_document_s_too(tmp_path):
    path = write(tmp_path / "star.ttl", "@prefix ex: <http://example.org/a#> .\n"
                 "_:b0 ex:p ex:o . ex:s ex:q <<( _:b0 ex:p ex:o )>> . ex:s ex:q <<( [] ex:p ex:o )>> .")
    kb = KnowledgeBase.in_memory()
    kb.load([path])
    before = snapshot(kb)
    kb.load([path])
    assert snapshot(kb) == before and len(before.splitlines()) == 3
    inner = {q.object.subject for q in kb.store.quads(None, None, None, None)
             if q.predicate.value == "http://example.org/a#q"}
    outer = {q.subject for q in kb.store.quads(None, None, None, None)
             if q.predicate.value == "http://example.org/a#p"}
    assert len(inner) == 2 and outer < inner  # _:b0 is one node, inside the term and out


MINE = vocab.GRAPH + "mine"
KITCHEN = ("ex:Bread a owl:Class ; rdfs:subClassOf ex:Food .\nex:Food a owl:Class .\n"
           "ex:Toast a owl:Class ; rdfs:subClassOf [ a owl:Restriction ; "
           "owl:onProperty ex:madeFrom ; owl:someValuesFrom ex:Bread ] .\n")
EDITED = KITCHEN.replace("rdfs:subClassOf ex:Food", "rdfs:subClassOf ex:Meal").replace(
    "ex:Food a owl:Class", "ex:Meal a owl:Class")
A = "http://example.org/a#"


def _graph(kb: KnowledgeBase, graph: str) -> set:
    import pyoxigraph as ox
    return set(kb.store.quads(None, None, None, ox.NamedNode(graph)))


def test_an_edited_file_loaded_again_with_replace_takes_its_earlier_version_s_place(tmp_path):
    kb = KnowledgeBase.in_memory()
    kb.load_semrob_ontology()
    elsewhere = _graph(kb, vocab.GRAPH_ASSERTED)
    # The kitchen imports an ontology loaded with it, and semrob's, which another graph holds.
    shared = write(tmp_path / "shared.ttl", ontology("http://example.org/shared", body=(
        "ex:Thing2 a owl:Class .\n")))
    write(tmp_path / "catalog-v001.xml",
          '<catalog xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">'
          '<uri name="http://example.org/shared" uri="shared.ttl"/></catalog>')
    first = kb.load(write(tmp_path / "kitchen.ttl", ontology(
        "http://example.org/a", ["http://example.org/shared", vocab.SEMROB_ONTOLOGY],
        KITCHEN)), graph=MINE)
    assert first.changed == () and shared.resolve() in first.documents
    assert kb.subsumes(A + "Bread", A + "Food")
    write(tmp_path / "kitchen.ttl", ontology(
        "http://example.org/a", ["http://example.org/shared", vocab.SEMROB_ONTOLOGY], EDITED))

    fresh = KnowledgeBase.in_memory()
    fresh.load_semrob_ontology()
    fresh.load(tmp_path / "kitchen.ttl", graph=MINE)
    report = kb.load(tmp_path / "kitchen.ttl", graph=MINE, replace=True)
    assert report.graph == MINE and report.changed == ()
    # Just what a knowledge base that never saw the first version holds, the old
    # restriction's blank nodes and Bread ⊑ Food gone, the import loaded with it kept.
    assert _graph(kb, MINE) == _graph(fresh, MINE)
    assert any(q.subject.value == A + "Thing2" for q in _graph(kb, MINE))
    assert _graph(kb, vocab.GRAPH_ASSERTED) == elsewhere
    assert not kb.subsumes(A + "Bread", A + "Food") and kb.subsumes(A + "Bread", A + "Meal")


def test_loading_a_changed_file_without_replace_says_its_earlier_version_stays(tmp_path):
    kb = KnowledgeBase.in_memory()
    path = write(tmp_path / "kitchen.ttl", ontology("http://example.org/a", body=KITCHEN))
    kb.load(path, graph=MINE)
    assert kb.load(path, graph=MINE).changed == ()  # unchanged: nothing to say
    write(path, ontology("http://example.org/a", body=EDITED))
    assert kb.load(path, graph=MINE).changed == ("http://example.org/a",)
    assert kb.subsumes(A + "Bread", A + "Food") and kb.subsumes(A + "Bread", A + "Meal")
    # In another graph it is another load, not an earlier version.
    assert kb.load(path, graph=vocab.GRAPH + "other").changed == ()


def test_a_replacing_load_that_fails_changes_nothing(tmp_path):
    kb = KnowledgeBase.in_memory()
    path = write(tmp_path / "kitchen.ttl", ontology("http://example.org/a", body=KITCHEN))
    kb.load(path, graph=MINE)
    before = snapshot(kb)
    write(path, ontology("http://example.org/a", body=EDITED) + "ex:broken a .\n")
    with pytest.raises(ParseError):
        kb.load(path, graph=MINE, replace=True)
    named = write(tmp_path / "named.trig", PREFIX + "ex:g { ex:A rdfs:subClassOf ex:B . }\n")
    from semrob.errors import ValidationError
    with pytest.raises(ValidationError, match="replacing fills one graph") as caught:
        kb.load(named, graph=MINE, replace=True)
    assert caught.value.where == str(named.resolve())
    assert snapshot(kb) == before


def test_the_cli_replaces_a_named_graph_only(tmp_path):
    from conftest import semrob_cli
    kb = tmp_path / "kb"
    assert semrob_cli("init", kb=kb).returncode == 0
    path = write(tmp_path / "kitchen.ttl", ontology("http://example.org/a", body=KITCHEN))
    assert semrob_cli("load", "--graph", "graph:mine", str(path), kb=kb).returncode == 0
    write(path, ontology("http://example.org/a", body=EDITED))
    grown = semrob_cli("load", "--graph", "graph:mine", str(path), kb=kb)
    assert grown.returncode == 0 and "--replace" in grown.stderr
    assert "graph:mine held <http://example.org/a> already" in grown.stderr
    assert "load it again with --replace" in grown.stderr  # it has a graph of its own
    assert "graph of its own" not in grown.stderr
    for default in ([], ["--graph", "graph:asserted"]):
        refused = semrob_cli("load", "--replace", *default, str(path), kb=kb)
        assert refused.returncode == 1 and refused.stderr.count("\n") == 1
        assert "--replace: graph:asserted holds semrob's ontology" in refused.stderr
    replaced = semrob_cli("load", "--graph", "graph:mine", "--replace", str(path), kb=kb)
    assert replaced.returncode == 0, replaced.stderr
    assert "(-6 in all)" in replaced.stdout
    said = semrob_cli("subsumes", A + "Bread", A + "Food", kb=kb)
    assert said.stdout.strip() == "false"
    kept = semrob_cli("subsumes", "semrob:Bread", "semrob:Something", kb=kb)
    assert kept.stdout.strip() == "true"  # graph:asserted, semrob's ontology, untouched
    # In graph:asserted, the note says to give the ontology a graph of its own.
    pantry = write(tmp_path / "pantry.ttl", ontology("http://example.org/p", body=KITCHEN))
    assert semrob_cli("load", str(pantry), kb=kb).returncode == 0
    write(pantry, ontology("http://example.org/p", body=EDITED))
    grown = semrob_cli("load", str(pantry), kb=kb)
    assert "graph:asserted held <http://example.org/p> already" in grown.stderr
    assert "a graph of its own (--graph NAME), then again with --replace" in grown.stderr


def test_a_replacing_load_failing_while_it_writes_changes_nothing(tmp_path, monkeypatch):
    # The kitchen's restriction is a blank node, so the replacement runs step by step: the
    # old graph is dropped before the new one is written, and must come back.
    from semrob.errors import StoreError
    from semrob.kb.oxigraph_store import OxigraphStore
    kb = KnowledgeBase.in_memory()
    path = write(tmp_path / "kitchen.ttl", ontology("http://example.org/a", body=KITCHEN))
    kb.load(path, graph=MINE)
    before = snapshot(kb)
    write(path, ontology("http://example.org/a", body=EDITED))

    def disk_full(self, quads):
        raise StoreError("adding quads failed: No space left on device", where="store")
    monkeypatch.setattr(OxigraphStore, "add", disk_full)
    with pytest.raises(StoreError, match="No space left"):
        kb.load(path, graph=MINE, replace=True)
    monkeypatch.undo()
    assert snapshot(kb) == before
    assert kb.subsumes(A + "Bread", A + "Food")
