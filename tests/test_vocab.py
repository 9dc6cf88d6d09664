import pytest

from semrob import vocab
from semrob.errors import InvalidNameError, UnknownPrefixError


@pytest.mark.parametrize("name, iri", [
    ("knowrob:Bread", vocab.KNOWROB + "Bread"),
    ("semrob:Something", vocab.SEMROB + "Something"),
    ("Bread", vocab.SEMROB + "Bread"),
    ("http://example.org/x#y", "http://example.org/x#y"),
    ("<urn:x:y>", "urn:x:y"),
    ("urn:isbn:123", "urn:isbn:123"),
    ("bread'),halt,('x", vocab.SEMROB + "bread'),halt,('x"),
])
def test_expand(name, iri):
    assert vocab.expand(name) == iri


def test_unknown_prefix_is_reported_with_the_known_ones():
    with pytest.raises(UnknownPrefixError, match="unknown prefix 'knowrb'.*knowrob") as caught:
        vocab.expand("knowrb:Bread")
    assert caught.value.where == "knowrb:Bread"  # the API's error says where, as the CLI's


@pytest.mark.parametrize("bad", ["bread'), halt, ('x", "a b", "x<y", "", "semrob:a\"b"])
def test_invalid_names(bad):
    with pytest.raises(InvalidNameError) as caught:
        vocab.expand(bad)
    assert caught.value.where


def test_compact_round_trips():
    for local in ["Bread", "Box-Container", "a_b"]:
        assert vocab.expand(vocab.compact(vocab.KNOWROB + local)) == vocab.KNOWROB + local
    assert vocab.compact("http://nowhere.example/x") == "http://nowhere.example/x"


@pytest.mark.parametrize("name", ["[y]", "a]b", "%zz", "50%", "what?", "a\ue000", "b\ufffe"])
def test_a_graph_name_is_refused_unless_it_makes_an_iri_the_store_takes(name):
    # `semrob task start '[y]'` reached pyoxigraph and ended in a traceback.
    with pytest.raises(InvalidNameError, match="cannot name a graph"):
        vocab.task_graph(name)
    with pytest.raises(InvalidNameError, match="cannot name a graph"):
        vocab.model_graph(name)


def test_graph_names_the_store_takes_are_kept():
    import pyoxigraph as ox
    for name in ("Pick_Fruit", "Käse-Brot", "a%20b", "x.y~z", "O'Brien", "日本"):
        ox.NamedNode(vocab.task_graph(name))
