"""Total agreement with SWI-Prolog semweb's answers on KnowRob's real ontology."""

from pathlib import Path

import numpy as np
import pytest

from semrob.kb.knowledge_base import KnowledgeBase
from semrob.prolog import terms
from tests.conftest import semrob_cli, shared_file


@pytest.fixture(scope="module")
def knowrob_kb(tmp_path_factory, knowrob_owl):
    kb = KnowledgeBase.open(tmp_path_factory.mktemp("knowrob") / "kb", create=True)
    kb.load([knowrob_owl])
    yield kb
    kb.close()


def test_api_agrees_with_every_row(knowrob_kb, subsumption_rows):
    wrong = [r for r in subsumption_rows if knowrob_kb.subsumes(r[0], r[1]) != r[2]]
    assert len(subsumption_rows) == 15446
    assert wrong == []


def test_batch_agrees_with_every_row(knowrob_kb, subsumption_rows):
    got = knowrob_kb.subsumes_pairs([(s, p) for s, p, _ in subsumption_rows])
    assert np.array_equal(got, np.array([e for _, _, e in subsumption_rows]))


def test_prolog_subclass_of_agrees_with_every_row(knowrob_kb, subsumption_rows):
    goals = [terms.goal("subclass_of", s, p) for s, p, _ in subsumption_rows]
    answers = knowrob_kb.prolog.ask_batch(goals)
    wrong = [r for r, a in zip(subsumption_rows, answers) if (a is not None) != r[2]]
    assert wrong == []
    # the KnowRob-era aliases answer the same
    sample = subsumption_rows[::97]
    for name in ("rdfs_subclass_of", "owl_subclass_of"):
        got = knowrob_kb.prolog.ask_batch([terms.goal(name, s, p) for s, p, _ in sample])
        assert [(a is not None) for a in got] == [e for _, _, e in sample]


def test_cli_pairs_mode_agrees_with_every_row(tmp_path, knowrob_owl, subsumption_rows):
    kb = tmp_path / "kb"
    assert semrob_cli("init", "--empty", kb=kb).returncode == 0
    assert semrob_cli("load", str(knowrob_owl), kb=kb).returncode == 0
    tsv = shared_file("knowrob", "knowrob_subsumption.tsv")
    result = semrob_cli("subsumes", "--pairs", str(tsv), kb=kb)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines == ["true" if e else "false" for _, _, e in subsumption_rows]


def test_semrob_alignment_is_a_conservative_extension(knowrob_owl, subsumption_rows):
    kb = KnowledgeBase.in_memory()
    kb.load([knowrob_owl])
    kb.load_semrob_ontology()
    wrong = [r for r in subsumption_rows if kb.subsumes(r[0], r[1]) != r[2]]
    assert wrong == []


def test_semrob_instances_answer_knowrob_class_queries(knowrob_owl):
    kb = KnowledgeBase.in_memory()
    kb.load([knowrob_owl])
    kb.load_semrob_ontology()
    kb.update("INSERT DATA { semrob:reach_1 a semrob:Reach . semrob:bread_1 a semrob:Bread . "
              "semrob:box_1 a semrob:Box }")
    assert "http://semrob.org/ontology/semrob.owl#reach_1" in kb.instances("knowrob:Reaching")
    assert "http://semrob.org/ontology/semrob.owl#bread_1" in kb.instances("knowrob:Bread")
    assert "http://semrob.org/ontology/semrob.owl#box_1" in kb.instances("knowrob:Box-Container")
    assert kb.ask("rdfs_individual_of(semrob:reach_1, knowrob:'Reaching')").solutions == [{}]
    # SPARQL sees asserted triples only: equivalence is walked explicitly in the path
    rows = kb.query("SELECT ?x WHERE { ?x a/(rdfs:subClassOf|owl:equivalentClass|"
                    "^owl:equivalentClass)* knowrob:Action }").bindings()
    assert {r["x"].value for r in rows} >= {"http://semrob.org/ontology/semrob.owl#reach_1"}


def test_label_map_rows_are_aligned(knowrob_owl):
    kb = KnowledgeBase.in_memory()
    kb.load([knowrob_owl])
    kb.load_semrob_ontology()
    table = shared_file("knowrob", "label_map.tsv").read_text().splitlines()
    header = table[0].split("\t")
    checked = 0
    for line in table[1:]:
        row = dict(zip(header, line.split("\t")))
        if not row["hydro_iri"]:
            continue
        local = "HammerTool" if (row["label"], row["kind"]) == ("Hammer", "object") else row["label"]
        assert kb.subsumes(f"semrob:{local}", row["hydro_iri"]), row["label"]
        checked += 1
    assert checked >= 20


def test_pancake_making_loads_through_a_catalog(tmp_path, knowrob_owl):
    pancake = shared_file("knowrob", "pancake-making.owl")
    catalog = tmp_path / "catalog-v001.xml"
    catalog.write_text(
        '<?xml version="1.0"?>\n<catalog xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">\n'
        f'  <uri name="package://knowrob_common/owl/knowrob.owl" uri="{knowrob_owl.as_uri()}"/>\n'
        "</catalog>\n")
    kb = KnowledgeBase.in_memory()
    report = kb.load([pancake], catalog=catalog)
    assert [Path(p).name for p in report.documents] == ["knowrob.owl", "pancake-making.owl"]
    assert kb.subsumes("http://knowrob.org/kb/pancake-making.owl#MakingPancakes",
                       "knowrob:Action")
