"""The HermiT reasoner: real Java, real HermiT, small in-memory knowledge bases."""

from __future__ import annotations

import json
import os
import shutil
import sys
import threading
import time
from pathlib import Path

import pyoxigraph as ox
import pytest

from semrob import vocab
from semrob.errors import InconsistentOntologyError, JavaNotFoundError, ReasonerTimeoutError
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.kb.reasoner import ReasonerReport, classify

pytestmark = pytest.mark.skipif(shutil.which("java") is None, reason="needs a Java runtime")

EX = "http://example.org/reasoner-test#"
PREFIXES = f"""
@prefix rdf: <{vocab.RDF}> .
@prefix rdfs: <{vocab.RDFS}> .
@prefix owl: <{vocab.OWL}> .
@prefix semrob: <{vocab.SEMROB}> .
@prefix ex: <{EX}> .
"""

# Cake ⊑ Sweet follows from Sweet's definition; bob's type from the domain of ex:eats;
# Impossible sits under two disjoint classes.
DEFINED = PREFIXES + """
ex:Food a owl:Class .
ex:taste a owl:ObjectProperty .
ex:sweet a owl:NamedIndividual .
ex:Sweet a owl:Class ;
    owl:equivalentClass [ a owl:Class ; owl:intersectionOf ( ex:Food
        [ a owl:Restriction ; owl:onProperty ex:taste ; owl:hasValue ex:sweet ] ) ] .
ex:Cake a owl:Class ;
    rdfs:subClassOf ex:Food ,
        [ a owl:Restriction ; owl:onProperty ex:taste ; owl:hasValue ex:sweet ] .
ex:Eater a owl:Class .
ex:eats a owl:ObjectProperty ; rdfs:domain ex:Eater .
ex:cake1 a owl:NamedIndividual , ex:Cake .
ex:bob a owl:NamedIndividual ; ex:eats ex:cake1 .
ex:A a owl:Class ; owl:disjointWith ex:B .
ex:B a owl:Class .
ex:Impossible a owl:Class ; rdfs:subClassOf ex:A , ex:B .
"""

CONFLICT = PREFIXES + """
semrob:reasonerTestThing a owl:NamedIndividual , semrob:TemporalThing , semrob:SpatialThing .
"""


def _kb_with(tmp_path: Path, turtle: str, *, semrob: bool = False) -> KnowledgeBase:
    kb = KnowledgeBase.in_memory()
    if semrob:
        kb.load_semrob_ontology()
    path = tmp_path / "extra.ttl"
    path.write_text(turtle)
    kb.load([path])
    return kb


def _in_graph(kb: KnowledgeBase, graph: str, s: str, p: str, o: str) -> bool:
    return kb.query(f"ASK {{ GRAPH <{graph}> {{ <{s}> <{p}> <{o}> }} }}").boolean


def _hermit_pids() -> set[int]:
    """Processes running HermiT, from /proc (zombies have an empty cmdline and do not count)."""
    pids = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                cmdline = Path("/proc", entry, "cmdline").read_bytes()
            except OSError:
                continue
            if b"org.semanticweb.HermiT" in cmdline:
                pids.add(int(entry))
    return pids


def test_semrob_ontology_is_consistent() -> None:
    kb = KnowledgeBase.in_memory()
    kb.load_semrob_ontology()
    report = kb.reason()
    assert isinstance(report, ReasonerReport)
    assert report.consistent
    assert report.unsatisfiable == ()
    assert report.java.startswith(("openjdk", "java"))
    assert report.seconds > 0


def test_classify_reports_inferences_and_writes_nothing(tmp_path: Path) -> None:
    kb = _kb_with(tmp_path, DEFINED)
    before = len(kb)
    report = classify(kb.store, kb.taxonomy, timeout=120)
    assert len(kb) == before
    got = {(t.subject.value, t.predicate.value, t.object.value) for t in report.triples}
    assert (EX + "Cake", vocab.RDFS_SUBCLASS_OF, EX + "Sweet") in got
    assert (EX + "bob", vocab.RDF_TYPE, EX + "Eater") in got
    assert report.unsatisfiable == (EX + "Impossible",)
    # Nothing trivial and nothing already stated.
    assert not any(p in (vocab.RDFS_SUBCLASS_OF, vocab.RDF_TYPE) and o == vocab.OWL_THING
                   for _, p, o in got)
    assert not any(s == o for s, _, o in got)
    assert (EX + "cake1", vocab.RDF_TYPE, EX + "Cake") not in got


def test_inferred_triples_land_in_the_inferred_graph_only(tmp_path: Path) -> None:
    kb = _kb_with(tmp_path, DEFINED)
    asserted = set(kb.store.quads(None, None, None, ox.NamedNode(vocab.GRAPH_ASSERTED)))
    assert not kb.subsumes(EX + "Cake", EX + "Sweet")

    kb.reason(timeout=120)
    sub = (EX + "Cake", vocab.RDFS_SUBCLASS_OF, EX + "Sweet")
    assert _in_graph(kb, vocab.GRAPH_INFERRED, *sub)
    assert not _in_graph(kb, vocab.GRAPH_ASSERTED, *sub)
    assert set(kb.store.quads(None, None, None, ox.NamedNode(vocab.GRAPH_ASSERTED))) == asserted
    assert kb.subsumes(EX + "Cake", EX + "Sweet")
    assert EX + "bob" in kb.instances(EX + "Eater")

    # A second run replaces the inferred graph instead of piling onto it.
    size = len(kb)
    kb.reason(timeout=120)
    assert len(kb) == size


def test_taking_a_class_axiom_away_takes_its_conclusions_with_it(tmp_path: Path) -> None:
    # Cake ⊑ Food is what makes Cake ⊑ Sweet follow; with it gone, the inferred graph (which
    # says Cake ⊑ Sweet) no longer holds, and goes in the same transaction.
    kb = _kb_with(tmp_path, DEFINED)
    kb.reason(timeout=120)
    assert kb.has_inferences and kb.subsumes(EX + "Cake", EX + "Sweet")
    graph = ox.NamedNode(vocab.GRAPH_ASSERTED)
    axiom = ox.Quad(ox.NamedNode(EX + "Cake"), ox.NamedNode(vocab.RDFS_SUBCLASS_OF),
                    ox.NamedNode(EX + "Food"), graph)
    kb.remove([axiom])
    assert not kb.has_inferences and not kb.subsumes(EX + "Cake", EX + "Sweet")
    kb.reason(timeout=120)  # and the reasoner agrees: Cake ⊑ Sweet no longer follows
    assert kb.has_inferences and not kb.subsumes(EX + "Cake", EX + "Sweet")
    # A SPARQL update that deletes, or a graph of class axioms replaced, does the same.
    kb.add([axiom])
    kb.reason(timeout=120)
    assert kb.subsumes(EX + "Cake", EX + "Sweet")
    kb.update(f"DELETE DATA {{ GRAPH <{vocab.GRAPH_ASSERTED}> {{ <{EX}bob> <{EX}eats> "
              f"<{EX}cake1> }} }}")
    assert not kb.has_inferences
    kb.reason(timeout=120)
    kb.replace_graph(vocab.GRAPH_ASSERTED, [q for q in kb.store.quads(None, None, None, graph)
                                           if q != axiom])
    assert not kb.has_inferences and not kb.subsumes(EX + "Cake", EX + "Sweet")


def test_the_cli_says_when_an_update_empties_the_inferred_graph(tmp_path: Path) -> None:
    from conftest import semrob_cli
    kb = tmp_path / "kb"
    assert semrob_cli("init", kb=kb).returncode == 0
    assert semrob_cli("reason", kb=kb).returncode == 0
    added = semrob_cli("query", "INSERT DATA { semrob:x a semrob:Orange }", kb=kb)
    assert added.returncode == 0 and added.stderr == ""
    removed = semrob_cli("query", "DELETE DATA { GRAPH graph:asserted { semrob:Bread "
                         "rdfs:subClassOf semrob:Food } }", "--format", "json", kb=kb)
    assert removed.returncode == 0, removed.stderr
    assert json.loads(removed.stdout)["update"] == "ok"  # stdout stays JSON
    assert removed.stderr.count("\n") == 1 and "run `semrob reason`" in removed.stderr
    assert semrob_cli("subsumes", "semrob:Bread", "semrob:Food", kb=kb).stdout.strip() == "false"


def test_inferred_graph_is_not_fed_back(tmp_path: Path) -> None:
    kb = _kb_with(tmp_path, DEFINED)
    # A contradiction that lives only in the inferred graph must not reach HermiT.
    x = ox.NamedNode(EX + "ghost")
    graph = ox.NamedNode(vocab.GRAPH_INFERRED)
    kb.add([ox.Quad(x, ox.NamedNode(vocab.RDF_TYPE), ox.NamedNode(EX + c), graph)
            for c in ("A", "B")])
    assert classify(kb.store, kb.taxonomy, timeout=120).consistent


def test_inconsistent_ontology_is_explained_and_changes_nothing(tmp_path: Path) -> None:
    kb = _kb_with(tmp_path, CONFLICT, semrob=True)
    quads_before = sorted(map(str, kb.store.quads(None, None, None, None)))
    size = len(kb)
    with pytest.raises(InconsistentOntologyError) as info:
        kb.reason(timeout=120)
    err = info.value
    assert any("semrob:reasonerTestThing" in line and "disjoint" in line
               for line in err.explanation), err.explanation
    assert "semrob:reasonerTestThing" in str(err)
    assert "\n" not in str(err)
    assert err.where
    assert len(kb) == size
    assert sorted(map(str, kb.store.quads(None, None, None, None))) == quads_before


def test_a_literal_hermit_cannot_read_is_named_with_its_triple(tmp_path: Path) -> None:
    from semrob.errors import ReasonerError
    kb = KnowledgeBase.in_memory()
    kb.load_semrob_ontology()
    kb.add([ox.Quad(ox.NamedNode("http://example.org/x"), ox.NamedNode("http://example.org/n"),
                    ox.Literal("abc", datatype=ox.NamedNode(vocab.XSD + "integer")),
                    ox.NamedNode(vocab.GRAPH_ASSERTED))])
    size = len(kb)
    with pytest.raises(ReasonerError) as info:
        kb.reason(timeout=120)
    assert '"abc"' in str(info.value) and "<http://example.org/x>" in str(info.value)
    assert "not a valid xsd:integer" in str(info.value) and len(kb) == size


def test_timeout_kills_java(knowrob_owl: Path) -> None:
    kb = KnowledgeBase.in_memory()
    kb.load([knowrob_owl])
    before = _hermit_pids()
    seen: set[int] = set()
    done = threading.Event()

    def watch() -> None:
        while not done.is_set():
            seen.update(_hermit_pids() - before)
            time.sleep(0.02)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        with pytest.raises(ReasonerTimeoutError) as info:
            kb.reason(timeout=0.5)
    finally:
        done.set()
        watcher.join()
    assert "0.5" in str(info.value)
    # The kill is SIGKILL to the whole group; give the kernel a moment to reap the JVM.
    deadline = time.monotonic() + 5
    while (_hermit_pids() - before) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not (_hermit_pids() - before)
    assert not (seen & _hermit_pids())
    assert len(kb.store.graphs()) == 1  # nothing written, not even an empty inferred graph


def test_no_java(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "python").symlink_to(sys.executable)
    monkeypatch.setenv("PATH", str(bin_dir))
    kb = _kb_with(tmp_path, DEFINED)
    with pytest.raises(JavaNotFoundError) as info:
        kb.reason()
    assert "apt-get install openjdk-17-jre-headless" in str(info.value)


# Two eaters in separate parts of the ABox: what HermiT concludes about bob and cake1 rests on
# bob's meal, what it concludes about ann and pie on hers.
MEALS = PREFIXES + """
ex:Eater a owl:Class .
ex:Food a owl:Class .
ex:eats a owl:ObjectProperty ; rdfs:domain ex:Eater ; rdfs:range ex:Food .
ex:bob a owl:NamedIndividual .
ex:cake1 a owl:NamedIndividual .
ex:ann a owl:NamedIndividual ; ex:eats ex:pie .
ex:pie a owl:NamedIndividual .
"""
MEAL_GRAPH = vocab.GRAPH + "meal"


def _inferred(kb: KnowledgeBase) -> set[tuple[str, str, str]]:
    return {(q.subject.value, q.predicate.value, q.object.value)
            for q in kb.store.quads(None, None, None, ox.NamedNode(vocab.GRAPH_INFERRED))}


def _bobs_meal() -> list[ox.Quad]:
    return [ox.Quad(ox.NamedNode(EX + "bob"), ox.NamedNode(EX + "eats"),
                    ox.NamedNode(EX + "cake1"), ox.NamedNode(MEAL_GRAPH))]


@pytest.mark.parametrize("take_away", [
    lambda kb: kb.remove(_bobs_meal()),
    lambda kb: kb.clear_graph(MEAL_GRAPH),
    lambda kb: kb.replace_graph(MEAL_GRAPH, []),
])
def test_taking_a_fact_away_takes_back_exactly_the_conclusions_it_bore_on(tmp_path, take_away):
    kb = _kb_with(tmp_path, MEALS)
    kb.add(_bobs_meal())
    kb.reason(timeout=120)
    with_meal = _inferred(kb)
    assert {(EX + "bob", vocab.RDF_TYPE, EX + "Eater"),
            (EX + "cake1", vocab.RDF_TYPE, EX + "Food"),
            (EX + "ann", vocab.RDF_TYPE, EX + "Eater")} <= with_meal
    assert EX + "bob" in kb.instances(EX + "Eater")
    take_away(kb)
    left = _inferred(kb)
    assert (EX + "bob", vocab.RDF_TYPE, EX + "Eater") not in left
    assert (EX + "cake1", vocab.RDF_TYPE, EX + "Food") not in left
    assert (EX + "ann", vocab.RDF_TYPE, EX + "Eater") in left  # ann's meal is not bob's
    assert EX + "bob" not in kb.instances(EX + "Eater")
    assert EX + "ann" in kb.instances(EX + "Eater")
    kb.reason(timeout=120)  # and HermiT, asked again, concludes just what was left
    assert _inferred(kb) == left


def test_with_nominals_every_conclusion_is_taken_back(tmp_path):
    # {ann} makes a class of an individual: through it, a fact anywhere may bear on her.
    kb = _kb_with(tmp_path, MEALS + """
ex:Annish a owl:Class ; owl:equivalentClass [ a owl:Class ; owl:oneOf ( ex:ann ) ] .
ex:Picky a owl:Class ; rdfs:subClassOf ex:Annish .
""")
    kb.add(_bobs_meal())
    kb.reason(timeout=120)
    # ... and on a class: Annish ⊑ Eater follows from ann's meal.
    assert {(EX + "ann", vocab.RDF_TYPE, EX + "Annish"),
            (EX + "Annish", vocab.RDFS_SUBCLASS_OF, EX + "Eater")} <= _inferred(kb)
    kb.remove(_bobs_meal())
    assert not kb.has_inferences


PARTS = PREFIXES + """
ex:partOf a owl:ObjectProperty , owl:TransitiveProperty ; owl:inverseOf ex:hasPart .
ex:hasPart a owl:ObjectProperty .
ex:near a owl:ObjectProperty , owl:SymmetricProperty .
ex:grandparentOf a owl:ObjectProperty ; owl:propertyChainAxiom ( ex:parentOf ex:parentOf ) .
ex:parentOf a owl:ObjectProperty .
ex:wheel a owl:NamedIndividual ; ex:partOf ex:axle .
ex:axle a owl:NamedIndividual .
ex:car a owl:NamedIndividual ; ex:near ex:house .
ex:house a owl:NamedIndividual .
ex:a a owl:NamedIndividual ; ex:parentOf ex:b .
ex:b a owl:NamedIndividual ; ex:parentOf ex:c .
ex:c a owl:NamedIndividual .
"""
AXLE = ox.Quad(ox.NamedNode(EX + "axle"), ox.NamedNode(EX + "partOf"), ox.NamedNode(EX + "car"),
               ox.NamedNode(vocab.GRAPH + "assembly"))
STATED = {"partOf": {("wheel", "axle"), ("axle", "car")},
          "hasPart": {("axle", "wheel"), ("car", "axle")},  # partOf read backwards
          "near": {("car", "house"), ("house", "car")},     # symmetric
          "parentOf": {("a", "b"), ("b", "c")}, "grandparentOf": set()}
INFERRED = {"partOf": {("wheel", "car")}, "hasPart": {("car", "wheel")},  # transitive
            "grandparentOf": {("a", "c")}}                                # the chain


def _holds(kb: KnowledgeBase) -> dict[str, set[tuple[str, str]]]:
    out = {}
    for name in STATED:
        answers = kb.ask(f"holds(S, '{EX}{name}', O)").solutions
        out[name] = {(a["S"].removeprefix(EX), a["O"].removeprefix(EX)) for a in answers}
    return out


def test_reasoning_property_values_lets_holds_follow_transitivity_and_chains(tmp_path):
    kb = _kb_with(tmp_path, PARTS)
    kb.add([AXLE])
    assert _holds(kb) == STATED  # inverses and symmetry without the reasoner
    kb.reason(timeout=120)  # classifying alone infers no property values
    assert _holds(kb) == STATED
    kb.reason(timeout=120, property_values=True)
    assert _holds(kb) == {name: pairs | INFERRED.get(name, set())
                          for name, pairs in STATED.items()}
    # Without the axle's place in the car, what followed from it goes with it.
    kb.remove([AXLE])
    left = _holds(kb)
    assert ("wheel", "car") not in left["partOf"] and ("car", "wheel") not in left["hasPart"]
    assert left["grandparentOf"] == {("a", "c")}  # another part of the ABox
    kb.reason(timeout=120, property_values=True)
    assert _holds(kb) == left


def test_the_cli_reasons_property_values_on_request(tmp_path):
    from conftest import semrob_cli
    kb = tmp_path / "kb"
    assert semrob_cli("init", kb=kb).returncode == 0
    path = tmp_path / "parts.ttl"
    path.write_text(PARTS)
    assert semrob_cli("load", str(path), kb=kb).returncode == 0
    goal = f"holds('{EX}a', '{EX}grandparentOf', O)"
    assert semrob_cli("reason", kb=kb).returncode == 0
    assert semrob_cli("ask", goal, kb=kb).stdout.strip() == "false"
    done = semrob_cli("reason", "--property-values", kb=kb)
    assert done.returncode == 0, done.stderr
    assert semrob_cli("ask", goal, kb=kb).stdout.strip() == f"O = {EX}c"


@pytest.mark.parametrize("turtle, removed, concluded", [
    # A property axiom is a schema fact: without the domain, bob is no Eater.
    (MEALS + "ex:bob ex:eats ex:cake1 .\n", ("eats", vocab.RDFS + "domain", "Eater"),
     ("bob", vocab.RDF_TYPE, "Eater")),
    # A key joins a and b through an equal value, which no property assertion connects.
    (PREFIXES + """ex:Person a owl:Class ; owl:hasKey ( ex:ssn ) . ex:Tall a owl:Class .
ex:ssn a owl:DatatypeProperty .
ex:a a owl:NamedIndividual , ex:Person , ex:Tall ; ex:ssn "1" .
ex:b a owl:NamedIndividual , ex:Person ; ex:ssn "1" .
""", ("a", "ssn", ox.Literal("1")), ("b", vocab.RDF_TYPE, "Tall")),
    # A class used as a value is an individual there: Fruit gets the range's type.
    (PREFIXES + """ex:Fruit a owl:Class . ex:Role a owl:Class .
ex:role a owl:ObjectProperty ; rdfs:range ex:Role .
ex:step1 a owl:NamedIndividual ; ex:role ex:Fruit .
""", ("step1", "role", "Fruit"), ("Fruit", vocab.RDF_TYPE, "Role")),
])
def test_what_a_removed_fact_gave_goes_with_it(tmp_path, turtle, removed, concluded):
    def node(name):
        return name if isinstance(name, ox.Literal) else ox.NamedNode(
            name if name.startswith("http") else EX + name)
    kb = _kb_with(tmp_path, turtle)
    kb.reason(timeout=120)
    conclusion = tuple(node(n).value for n in concluded)
    assert conclusion in _inferred(kb)
    s, p, o = (node(n) for n in removed)
    kb.remove([ox.Quad(s, p, o, ox.NamedNode(vocab.GRAPH_ASSERTED))])
    assert conclusion not in _inferred(kb)
    kb.reason(timeout=120)
    assert conclusion not in _inferred(kb)  # HermiT agrees it no longer follows
