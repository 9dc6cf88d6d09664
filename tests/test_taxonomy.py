"""The closure against a naive search, on random DAGs with equivalence cycles."""

import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semrob import vocab
from semrob.kb import taxonomy as taxonomy_module
from semrob.kb.taxonomy import Taxonomy

NS = "http://example.org/t#"


def naive_ancestors(edges, node):
    seen, stack = {node}, [node]
    while stack:
        n = stack.pop()
        for s, p in edges:
            if s == n and p not in seen:
                seen.add(p)
                stack.append(p)
    return seen


graphs = st.lists(st.tuples(st.integers(0, 14), st.integers(0, 14)), max_size=40)


def iris(edge_ids):
    """Edges between numbered classes as (sub, super) IRI pairs."""
    return [(NS + f"C{a}", NS + f"C{b}") for a, b in edge_ids]


@settings(max_examples=150, deadline=None)
@given(graphs)
def test_closure_matches_search(edge_ids):
    edges = iris(edge_ids)
    tax = Taxonomy.from_edges(edges)
    nodes = sorted({n for e in edges for n in e})
    for a in nodes:
        expected = naive_ancestors(edges, a) | {vocab.OWL_THING}
        assert set(tax.ancestors(a, strict=False)) == expected
        for b in nodes:
            assert tax.subsumes(a, b) == (b in expected)


@settings(max_examples=60, deadline=None)
@given(graphs, graphs)
def test_incremental_equals_rebuild(first, second):
    e1 = iris(first)
    e2 = iris(second)
    grown = Taxonomy.from_edges(e1)
    grown.add_edges(e2)
    rebuilt = Taxonomy.from_edges(e1 + e2)
    for n in {x for e in e1 + e2 for x in e}:
        assert grown.ancestors(n) == rebuilt.ancestors(n)
        assert grown.descendants(n) == rebuilt.descendants(n)


def naive_cover(edges, node, nodes):
    """Distinct equivalence groups among the classes below ``node``, by search."""
    below = [n for n in nodes if node in naive_ancestors(edges, n)]
    return len({frozenset(m for m in below if n in naive_ancestors(edges, m)
                          and m in naive_ancestors(edges, n)) for n in below})


@settings(max_examples=80, deadline=None)
@given(graphs, graphs)
def test_cover_counts_kinds_once_one_class_at_a_time_and_all_at_once(first, second):
    e1 = iris(first)
    e2 = iris(second)
    grown = Taxonomy.from_edges(e1)
    grown.cover(vocab.OWL_THING)  # a cached cover must not outlive a change
    grown.add_edges(e2)
    nodes = sorted({n for e in e1 + e2 for n in e} | {vocab.OWL_THING})
    edges = e1 + e2 + [(n, vocab.OWL_THING) for n in nodes]
    expected = {n: naive_cover(edges, n, nodes) for n in nodes}
    assert {n: grown.cover(n) for n in nodes} == expected
    assert dict(Taxonomy.from_edges(e1 + e2).cover_pairs()) == expected
    assert grown.cover(NS + "unknown") == 0
    # Grown from nothing at all (owl:Thing made with the first class), the same.
    from_empty = Taxonomy()
    from_empty.add_edges(e1 + e2)
    assert dict(from_empty.cover_pairs()) == (expected if e1 + e2 else {})
    assert all(from_empty.ancestors(n) == grown.ancestors(n) for n in nodes if e1 + e2)


@pytest.mark.parametrize("dense_limit", [10**6, 0])
def test_batch_equals_single(monkeypatch, dense_limit):
    monkeypatch.setattr(taxonomy_module, "DENSE_LIMIT", dense_limit)
    rng = random.Random(7)
    edges = [(NS + f"C{i}", NS + f"C{rng.randrange(i)}") for i in range(1, 300)]
    edges += [(NS + f"C{rng.randrange(300)}", NS + f"C{rng.randrange(300)}") for _ in range(40)]
    tax = Taxonomy.from_edges(edges)
    names = [NS + f"C{i}" for i in range(300)] + [NS + "unknown"]
    subs = [rng.choice(names) for _ in range(5000)]
    sups = [rng.choice(names) for _ in range(5000)]
    batch = tax.subsumes_batch(tax.ids(subs), tax.ids(sups))
    assert batch.dtype == bool
    assert list(batch) == [tax.subsumes(a, b) for a, b in zip(subs, sups)]


def test_equivalence_counts_both_ways_and_blank_sinks_are_ignored():
    tax = Taxonomy.from_edges([(NS + "A", NS + "B"), (NS + "B", NS + "A"), (NS + "A", "_:r1")])
    assert tax.subsumes(NS + "A", NS + "B") and tax.subsumes(NS + "B", NS + "A")
    assert "_:r1" not in tax
    assert tax.ancestors(NS + "A") == sorted([NS + "B", vocab.OWL_THING])


def test_instances_include_subclasses():
    tax = Taxonomy.from_edges([(NS + "Orange", NS + "Fruit"), (NS + "Fruit", NS + "Food")],
                              types=[(NS + "o1", NS + "Orange"), (NS + "f1", NS + "Fruit")])
    assert sorted(tax.instances(NS + "Food")) == [NS + "f1", NS + "o1"]
    assert tax.instances(NS + "Orange") == [NS + "o1"]
    assert tax.types_of(NS + "o1") == sorted([NS + "Orange", NS + "Fruit", NS + "Food",
                                              vocab.OWL_THING])


def test_unknown_classes_subsume_nothing():
    tax = Taxonomy.from_edges([(NS + "A", NS + "B")])
    assert not tax.subsumes(NS + "Nope", NS + "Nope")
    assert tax.ancestors(NS + "Nope") == []
    assert not np.any(tax.subsumes_batch(np.array([-1]), np.array([0])))


def test_generated_knowrob_style_ontology_closure(tmp_path):
    """Through the real loader and store: the closure equals the generator's own DAG."""
    from semrob.datasets.synthetic_ontology import generate
    from semrob.kb.knowledge_base import KnowledgeBase

    onto = generate(30_000, tmp_path / "synthetic.owl", seed=3)
    kb = KnowledgeBase.in_memory()
    kb.load([onto.path])
    rng = random.Random(11)
    memo: dict[int, set[int]] = {}

    def ancestors(i: int) -> set[int]:
        if i not in memo:
            memo[i] = {i}.union(*(ancestors(p) for p in onto.parents[i])) if onto.parents[i] else {i}
        return memo[i]

    for _ in range(3000):
        a, b = rng.randrange(len(onto.classes)), rng.randrange(len(onto.classes))
        assert kb.taxonomy.subsumes(onto.classes[a], onto.classes[b]) == (b in ancestors(a))
    cls = 0
    expected = {ind for ind, c in onto.individuals if 0 in ancestors(c)}
    assert set(kb.instances(onto.classes[cls])) == expected
