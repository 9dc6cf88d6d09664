"""Derived data kept across processes: the taxonomy and Prolog caches follow every write."""

import subprocess
import sys
import textwrap

import pytest

from semrob.kb.knowledge_base import GENERATION_FILE, KnowledgeBase
from semrob.kb.taxonomy import Taxonomy

A, B, C = "http://example.org/k#A", "http://example.org/k#B", "http://example.org/k#C"


def run_child(code: str) -> str:
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return result.stdout.strip()


def test_taxonomy_cache_is_used_and_follows_writes(tmp_path, monkeypatch):
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.update(f"INSERT DATA {{ <{A}> rdfs:subClassOf <{B}> }}")
        assert kb.subsumes(A, B)
    assert (path / "cache" / "taxonomy.npz").is_file()
    calls = []
    original = Taxonomy.from_store.__func__
    monkeypatch.setattr(Taxonomy, "from_store",
                        classmethod(lambda cls, store: calls.append(1) or original(cls, store)))
    with KnowledgeBase.open(path) as kb:
        assert kb.subsumes(A, B) and calls == []  # read from the cache
        kb.update(f"INSERT DATA {{ <{B}> rdfs:subClassOf <{C}> }}")
        assert kb.subsumes(A, C)
    with KnowledgeBase.open(path) as kb:
        assert kb.subsumes(A, C) and calls == [1]  # the write made the old cache stale


def test_a_write_interrupted_leaves_the_cache_unused(tmp_path):
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.update(f"INSERT DATA {{ <{A}> rdfs:subClassOf <{B}> }}")
        kb.taxonomy
    # as if a process died in the middle of a (non-transactional) bulk write
    number = (path / GENERATION_FILE).read_text().split()[1]
    (path / GENERATION_FILE).write_text(f"dirty {int(number) + 1}\n")
    with KnowledgeBase.open(path) as kb:
        assert kb._generation is None
        kb.store.update(f"INSERT DATA {{ <{B}> rdfs:subClassOf <{C}> }}")  # the part that landed
        assert kb.subsumes(A, C)


def test_prolog_facts_are_compiled_once_and_refreshed_after_a_change(tmp_path):
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.load_semrob_ontology()
    code = f"""
        from semrob.kb.knowledge_base import KnowledgeBase
        with KnowledgeBase.open({str(path)!r}) as kb:
            print(bool(kb.ask("subclass_of(semrob:'Orange', semrob:'Fruit')")))
    """
    assert run_child(code) == "True"
    assert (path / "cache" / "prolog-facts.qlf").is_file()
    assert run_child(code) == "True"  # from the compiled cache
    with KnowledgeBase.open(path) as kb:
        kb.update("INSERT DATA { semrob:Tangerine rdfs:subClassOf semrob:Orange }")
    assert run_child(code.replace("'Orange'", "'Tangerine'")) == "True"
    assert run_child(code.replace("'Orange', semrob:'Fruit'", "'Tangerine', semrob:'Tool'")) \
        == "False"


EX = "http://example.org/k#"


def test_a_knowledge_base_without_individuals_answers_instance_of_with_no_solutions():
    # Its kb_type/2 table is empty: the fact module still exports kb_type/2 (it used to export
    # kb_type/0, and every instance_of/2 raised an unknown-procedure error).
    kb = KnowledgeBase.in_memory()
    kb.update(f"INSERT DATA {{ <{A}> rdfs:subClassOf <{B}> }}")
    assert kb.ask(f"instance_of(X, '{B}')").solutions == []
    assert kb.ask("holds(S, P, literal(x))").solutions == []
    assert kb.ask(f"subclass_of('{A}', '{B}')").solutions == [{}]


def test_sub_properties_follow_writes_and_reach_prolog(tmp_path, monkeypatch):
    from semrob.kb.properties import PropertyHierarchy
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.update(f"""INSERT DATA {{ <{EX}hasPart> rdfs:subPropertyOf <{EX}hasComponent> .
                    <{EX}contains> owl:equivalentProperty <{EX}holdsInside> .
                    <{EX}car> <{EX}hasPart> <{EX}wheel> . <{EX}car> <{EX}hasComponent> <{EX}engine> .
                    <{EX}box> <{EX}contains> <{EX}orange> . }}""")
        assert kb.subproperty(EX + "hasPart", EX + "hasComponent")
        assert not kb.subproperty(EX + "hasComponent", EX + "hasPart")
        assert kb.subproperty(EX + "holdsInside", EX + "contains")  # equivalence, both ways
        answers = kb.ask(f"holds('{EX}car', '{EX}hasComponent', O)").solutions
        assert sorted(a["O"] for a in answers) == [EX + "engine", EX + "wheel"]
        assert kb.ask(f"triple('{EX}car', '{EX}hasComponent', '{EX}wheel')").solutions == []
        assert kb.ask(f"holds('{EX}box', '{EX}holdsInside', '{EX}orange')").solutions == [{}]
        every = kb.ask(f"holds('{EX}car', P, '{EX}wheel')").solutions
        assert sorted(a["P"] for a in every) == [EX + "hasComponent", EX + "hasPart"]
        # A write through the Python API is followed in place, a removal too.
        import pyoxigraph as ox
        axiom = ox.Quad(ox.NamedNode(EX + "hasComponent"), ox.NamedNode(
            "http://www.w3.org/2000/01/rdf-schema#subPropertyOf"), ox.NamedNode(EX + "related"),
            ox.NamedNode("http://semrob.org/graph/asserted"))
        kb.add([axiom])
        assert kb.subproperty(EX + "hasPart", EX + "related")
        assert len(kb.ask(f"holds('{EX}car', '{EX}related', O)").solutions) == 2
    builds = []
    original = PropertyHierarchy.build.__func__
    monkeypatch.setattr(PropertyHierarchy, "build",
                        classmethod(lambda cls, kb: builds.append(1) or original(cls, kb)))
    with KnowledgeBase.open(path) as kb:  # from the cache, then after a removal
        assert kb.subproperty(EX + "hasPart", EX + "related") and builds == []
        assert not kb.subproperty(EX + "typo", EX + "typo")  # reflexive for known ones only
        assert kb.ask(f"subproperty_of('{EX}hasPart', '{EX}related')").solutions == [{}]
        kb.remove([axiom])
        assert not kb.subproperty(EX + "hasPart", EX + "related")
        # An RDF 1.2 triple term as the object of a typing is no property declaration.
        term = ox.Triple(ox.NamedNode(EX + "car"), ox.NamedNode(EX + "hasPart"),
                         ox.NamedNode(EX + "wheel"))
        kb.add([ox.Quad(ox.NamedNode(EX + "claim"), ox.NamedNode(
            "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"), term,
            ox.NamedNode("http://semrob.org/graph/asserted"))])
        assert kb.subproperty(EX + "hasPart", EX + "hasComponent")
        assert kb.ask(f"triple('{EX}claim', rdf:type, triple(S, P, O))").solutions == [
            {"S": EX + "car", "P": EX + "hasPart", "O": EX + "wheel"}]
        claim = ox.Quad(ox.NamedNode(EX + "claim"), ox.NamedNode(
            "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"), term,
            ox.NamedNode("http://semrob.org/graph/asserted"))
        kb.remove([claim])  # as a SPARQL data block this was a syntax error
        assert claim not in set(kb.store.quads(None, None, None, None))
        assert kb.ask(f"holds('{EX}car', '{EX}related', O)").solutions == []


def test_api_input_of_the_wrong_shape_is_one_typed_error():
    from semrob.errors import CapabilityError, ParseError, ValidationError
    from semrob.kb.knowledge_base import KnowledgeBase
    kb = KnowledgeBase.in_memory()
    with pytest.raises(ParseError, match="file not found") as caught:
        kb.load("/nonexistent.owl")  # one path, not the characters of its name
    assert caught.value.where == "/nonexistent.owl"
    with pytest.raises(ValidationError, match="not a \\(sub, super\\) pair"):
        kb.subsumes_pairs(["ab"])

    with pytest.raises(ValidationError, match="a name is text, not NoneType"):
        kb.subsumes(None, "semrob:Food")
    import io
    with pytest.raises(ValidationError, match="no RDF syntax 'yaml'"):
        kb.export(io.BytesIO(), "yaml")
    with pytest.raises(ValidationError, match="no answer format 'yaml'"):
        kb.query_serialized("SELECT * WHERE { ?s ?p ?o }", "yaml")
    assert kb.query_serialized("ASK { }", "json").startswith(b"{")  # a format by its name
    import pyoxigraph as ox
    quad = ox.Quad(ox.NamedNode("http://e/a"), ox.NamedNode("http://e/p"),
                   ox.NamedNode("http://e/b"))
    for use, where in ((lambda: kb.add(5), "add"), (lambda: kb.add(quad), "add"),
                       (lambda: kb.store.add(quad), "add"),
                       (lambda: kb.sparql(b"ASK {}"), "sparql"),
                       (lambda: kb.apply([quad], [1]), "add"),
                       (lambda: kb.replace_graph("graph:x", [None]), "replace_graph"),
                       (lambda: kb.load("/nonexistent.owl", graph=ox.NamedNode("http://g")),
                        "graph")):
        with pytest.raises(ValidationError) as caught:
            use()
        assert caught.value.where == where
    assert len(kb) == 0

    class NoStore:
        capabilities = None

    with pytest.raises(CapabilityError, match="is no Store"):
        KnowledgeBase(NoStore())



def test_a_closed_knowledge_base_refuses_every_use_and_leaves_its_files_alone(tmp_path):
    import pyoxigraph as ox

    from semrob.errors import StoreClosedError
    path = tmp_path / "kb"
    kb = KnowledgeBase.open(path, create=True)
    kb.add([ox.Quad(ox.NamedNode("http://e/a"), ox.NamedNode("http://e/p"),
                    ox.NamedNode("http://e/b"), ox.NamedNode("http://e/g"))])
    assert not kb.subsumes("http://e/a", "http://e/b")  # the taxonomy is built, and cached
    kb.close()
    generation = (path / GENERATION_FILE).read_text()
    for use in (lambda: kb.query("ASK {}"), lambda: len(kb),
                lambda: kb.add([]), lambda: kb.update("DROP ALL"),
                lambda: kb.subsumes("http://e/a", "http://e/b"), lambda: kb.ancestors("http://e/a"),
                lambda: kb.subproperty("http://e/p", "http://e/p"), lambda: kb.ask("true")):
        with pytest.raises(StoreClosedError, match="closed"):
            use()
    kb.close()  # again: nothing to do
    assert (path / GENERATION_FILE).read_text() == generation
    with KnowledgeBase.open(path) as again:
        assert len(again) == 1


def test_holds_reads_inverse_and_symmetric_properties_backwards():
    kb = KnowledgeBase.in_memory()
    kb.update(f"""INSERT DATA {{ <{EX}partOf> owl:inverseOf <{EX}hasPart> .
                <{EX}fixedTo> rdfs:subPropertyOf <{EX}partOf> .
                <{EX}hasComponent> owl:inverseOf <{EX}componentOf> .
                <{EX}hasPart> rdfs:subPropertyOf <{EX}hasComponent> .
                <{EX}near> a owl:SymmetricProperty .
                <{EX}wheel> <{EX}partOf> <{EX}car> . <{EX}bolt> <{EX}fixedTo> <{EX}wheel> .
                <{EX}car> <{EX}near> <{EX}house> . <{EX}car> <{EX}label> "car" . }}""")

    def pairs(prop):
        return sorted((a["S"].removeprefix(EX), a["O"].removeprefix(EX))
                      for a in kb.ask(f"holds(S, '{EX}{prop}', O)").solutions)
    assert pairs("hasPart") == [("car", "wheel"), ("wheel", "bolt")]  # a sub-property's too
    assert pairs("partOf") == [("bolt", "wheel"), ("wheel", "car")]
    # hasPart ⊑ hasComponent, whose inverse is componentOf: wheel partOf car says that too.
    assert pairs("componentOf") == [("bolt", "wheel"), ("wheel", "car")]
    assert pairs("near") == [("car", "house"), ("house", "car")]
    label = kb.ask(f"triple('{EX}car', '{EX}label', O)").solutions[0]["O"]
    every = kb.ask(f"holds('{EX}car', P, O)").solutions
    assert sorted((a["P"].removeprefix(EX), a["O"] if a["O"] == label
                   else a["O"].removeprefix(EX)) for a in every) == sorted([
        ("hasPart", "wheel"), ("hasComponent", "wheel"), ("near", "house"), ("label", label)])
    towards = kb.ask(f"holds(S, P, '{EX}car')").solutions
    assert sorted((a["S"].removeprefix(EX), a["P"].removeprefix(EX)) for a in towards) == [
        ("house", "near"), ("wheel", "componentOf"), ("wheel", "partOf")]
    assert kb.ask(f"holds(S, '{EX}label', O)").solutions == [{"S": EX + "car", "O": label}]
