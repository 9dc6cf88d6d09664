"""The pyoxigraph backend: declared capabilities, named graphs, atomic transactions."""

import pyoxigraph as ox
import pytest

from semrob import vocab
from semrob.errors import QueryError
from semrob.kb.oxigraph_store import OxigraphStore
from semrob.kb.sparql import is_update
from semrob.kb.store import Capability, Store

EX = "http://example.org/s#"


def q(s, p, o, g=vocab.GRAPH_ASSERTED):
    obj = o if isinstance(o, (ox.Literal, ox.BlankNode)) else ox.NamedNode(EX + o)
    return ox.Quad(ox.NamedNode(EX + s), ox.NamedNode(EX + p), obj, ox.NamedNode(g))


def test_protocol_and_capabilities(tmp_path):
    store = OxigraphStore(tmp_path / "db")
    assert isinstance(store, Store)
    assert Capability.TRANSACTIONS in store.capabilities and Capability.PERSISTENT in store.capabilities


def test_named_graphs_and_union_queries():
    store = OxigraphStore(None)
    store.add([q("a", "p", "b"), q("b", "p", "c", vocab.GRAPH_INFERRED),
               q("m", "p", "n", vocab.model_graph("tree"))])
    assert {g.value for g in store.graphs()} == {vocab.GRAPH_ASSERTED, vocab.GRAPH_INFERRED,
                                                vocab.GRAPH + "model/tree"}
    assert len(store.query(f"SELECT * WHERE {{ ?s <{EX}p> ?o }}")) == 3
    assert len(store.query(f"SELECT * WHERE {{ ?s <{EX}p> ?o }}", union=False)) == 0


def test_transaction_commits_together_or_not_at_all():
    store = OxigraphStore(None)
    store.add([q("a", "p", "b")])
    with store.transaction() as tx:
        tx.remove([q("a", "p", "b")])
        tx.add([q("a", "p", "c")])
    assert [x.object.value for x in store.quads()] == [EX + "c"]
    with pytest.raises(QueryError):
        with store.transaction() as tx:
            tx.add([q("x", "p", "y")])
            tx.update("INSERT DATA { this is not sparql }")
    assert len(store) == 1


def test_transaction_with_blank_nodes_undoes_on_failure():
    store = OxigraphStore(None)
    blank = q("a", "p", ox.BlankNode("b1"))
    store.add([blank])
    with pytest.raises(QueryError):
        with store.transaction() as tx:
            tx.remove([blank])
            tx.update("DELETE nonsense")
    assert blank in set(store.quads())


def test_graph_names_are_validated():
    with pytest.raises(Exception, match="cannot name a graph"):
        vocab.task_graph("a/b")


@pytest.mark.parametrize("text, update", [
    ("SELECT * WHERE { ?s ?p ?o }", False),
    ("PREFIX ex: <http://e/>\n# c\nINSERT DATA { ex:a ex:b ex:c }", True),
    ("  delete where { ?s ?p ?o }", True),
    ("ASK {}", False),
    ("BASE <http://e/> DROP ALL", True),
])
def test_is_update(text, update):
    assert is_update(text) is update


def test_operations_apply_in_the_order_queued():
    store = OxigraphStore(None)
    store.add([q("old", "p", "x", vocab.GRAPH_INFERRED)])
    with store.transaction() as tx:
        tx.update(f"DROP SILENT GRAPH <{vocab.GRAPH_INFERRED}>")
        tx.add([q("new", "p", "x", vocab.GRAPH_INFERRED)])
    assert [x.subject.value for x in store.quads()] == [EX + "new"]


@pytest.mark.parametrize("use, where, says", [
    (lambda s: list(s.quads(EX + "a")), "subject", r"wrap an IRI as NamedNode"),
    (lambda s: list(s.quads(None, ox.Literal("p"))), "predicate", "not Literal"),
    (lambda s: list(s.quads(None, None, 3)), "object", "not int"),
    (lambda s: list(s.quads(None, None, None, vocab.GRAPH_ASSERTED)), "graph", "not str"),
    (lambda s: s.add([q("x", "p", "y"), ("x", "p", "y")]), "add", "item 1 is a tuple"),
    (lambda s: s.add(x for x in [q("x", "p", "y"), 1]), "add", "not an instance of 'Quad'"),
    (lambda s: s.remove(q("a", "p", "b")), "remove", "iterable of pyoxigraph Quads, not Quad"),
    (lambda s: s.remove([q("a", "p", "b"), "x"]), "remove", "item 1 is a str"),
    (lambda s: s.query(3), "query", "SPARQL is text, not int"),
    (lambda s: s.update(b"DROP ALL"), "update", "not bytes"),
    (lambda s: s.clear_graph(vocab.GRAPH_ASSERTED), "graph", "not str"),
    (lambda s: s.load(b"", "turtle", graph=vocab.GRAPH_ASSERTED), "graph", "not str"),
])
def test_wrongly_typed_terms_are_refused_naming_where_and_nothing_changes(use, where, says):
    from semrob.errors import ValidationError
    store = OxigraphStore(None)
    store.add([q("a", "p", "b")])
    with pytest.raises(ValidationError, match=says) as caught:
        use(store)
    assert caught.value.where == where
    assert set(store.quads()) == {q("a", "p", "b")}


def test_a_closed_store_says_so_for_every_use(tmp_path):
    from semrob.errors import StoreClosedError
    store = OxigraphStore(tmp_path / "db")
    store.add([q("a", "p", "b")])
    store.close()
    store.close()  # again: nothing to do
    assert store.closed
    for use in (len, lambda s: s.graphs(), lambda s: list(s.quads()),
                lambda s: s.query("ASK {}"), lambda s: s.add([q("x", "p", "y")]),
                lambda s: s.update("DROP ALL"), lambda s: s.flush()):
        with pytest.raises(StoreClosedError, match="closed") as caught:
            use(store)
        assert caught.value.where == str(tmp_path / "db")
    reopened = OxigraphStore(tmp_path / "db", existing=True)
    assert set(reopened.quads()) == {q("a", "p", "b")}


def test_a_dropped_graph_comes_back_when_a_later_step_fails():
    # With blank nodes the transaction runs step by step; the drop is undone like the rest.
    store = OxigraphStore(None)
    kept = [q("a", "p", ox.BlankNode("b1"), vocab.GRAPH + "model/x"), q("c", "p", "d")]
    store.add(kept)
    with pytest.raises(QueryError):
        with store.transaction() as tx:
            tx.drop_graph(ox.NamedNode(vocab.GRAPH + "model/x"))
            tx.add([q("e", "p", ox.BlankNode("b2"), vocab.GRAPH + "model/x")])
            tx.update("DELETE nonsense")
    assert set(store.quads()) == set(kept)
    with store.transaction() as tx:  # and without a failure, it is dropped
        tx.drop_graph(ox.NamedNode(vocab.GRAPH + "model/x"))
        tx.add([q("e", "p", ox.BlankNode("b2"), vocab.GRAPH + "model/x")])
    assert set(store.quads()) == {q("c", "p", "d"), q("e", "p", ox.BlankNode("b2"),
                                                        vocab.GRAPH + "model/x")}
    with pytest.raises(Exception, match="NamedNode, not str"):
        with store.transaction() as tx:
            tx.drop_graph(vocab.GRAPH + "model/x")


def test_brackets_in_literals_and_iris_do_not_count_as_nesting():
    from semrob.kb.oxigraph_store import OxigraphStore
    text = "(" * 3000 + "{["
    store = OxigraphStore(None)
    answer = store.query(f'SELECT ?x WHERE {{ BIND("{text}" AS ?x) }} # {text}')
    assert [row[0].value for row in answer.rows] == [text]
    nested = "ASK { FILTER(" + "(" * 450 + "true" + ")" * 450 + ") }"
    assert store.query(nested).boolean is True
