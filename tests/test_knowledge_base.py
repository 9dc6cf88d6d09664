"""Derived data kept across processes: the taxonomy and Prolog caches follow every write."""

import subprocess
import sys
import textwrap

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
