"""The remote store backend against real SPARQL endpoints started on 127.0.0.1 by the tests:
Oxigraph's own server (`oxigraph serve`, with and without a union default graph) and
`semrob serve`. Its answers are checked against the embedded store holding the same data."""

from __future__ import annotations

import io
import json
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyoxigraph as ox
import pytest

from semrob import vocab
from semrob.errors import (CapabilityError, EndpointError, QueryError, StoreClosedError,
                           ValidationError)
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.kb.oxigraph_store import OxigraphStore
from semrob.kb.sparql_store import SparqlEndpointStore
from semrob.kb.store import Capability, RdfSyntax, ResultFormat, Store
from semrob.kb.transport import HTTPTransport

from conftest import one_error_line, semrob_cli, shared_file

EX = "http://example.org/"
G1, G2 = ox.NamedNode(EX + "g1"), ox.NamedNode(EX + "g2")
DATA = f"""
@prefix ex: <{EX}> . @prefix owl: <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
ex:Orange rdfs:subClassOf ex:Fruit ; rdfs:label "orange"@en , "Orange"@de .
ex:Fruit rdfs:subClassOf ex:Food , [ a owl:Restriction ; owl:onProperty ex:growsOn ;
                                     owl:someValuesFrom ex:Plant ] .
ex:o1 a ex:Orange ; ex:weight 0.2 ; ex:in ex:box1 .
ex:list ex:items ( ex:o1 ex:box1 ) .
"""
QUERIES = [
    "SELECT ?c WHERE { ?c rdfs:subClassOf ?d } ORDER BY ?c",
    f"SELECT ?l WHERE {{ <{EX}Orange> rdfs:label ?l FILTER(lang(?l) = 'de') }}",
    "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }",
    f"SELECT ?g ?s WHERE {{ GRAPH ?g {{ ?s a <{EX}Orange> }} }}",
    f"ASK {{ <{EX}o1> <{EX}weight> 0.2 }}",
    f"ASK {{ <{EX}o1> <{EX}weight> 0.3 }}",
    f"SELECT ?x WHERE {{ <{EX}list> <{EX}items>/rdf:rest*/rdf:first ?x }} ORDER BY ?x",
]


XSD_INTEGER = "http://www.w3.org/2001/XMLSchema#integer"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def oxigraph_binary() -> str:
    found = shutil.which("oxigraph", path=str(Path(sys.executable).parent)) or \
        shutil.which("oxigraph")
    if found is None:
        pytest.fail("the oxigraph server is missing: it comes with the test extra "
                    "(pip install -e '.[test]')")
    return found


class OxigraphServer:
    """A real `oxigraph serve` on a free port of 127.0.0.1, its data in ``location``."""

    def __init__(self, location: Path, *, union: bool, port: int | None = None) -> None:
        self.location, self.union = location, union
        self.port = port or free_port()
        self.start()

    def start(self) -> None:
        args = [oxigraph_binary(), "serve", "--location", str(self.location),
                "--bind", f"127.0.0.1:{self.port}"]
        if self.union:
            args.append("--union-default-graph")
        self.process = subprocess.Popen(args, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.PIPE)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise AssertionError(f"oxigraph serve ended: {self.process.stderr.read()!r}")
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=1).close()
                return
            except OSError:
                time.sleep(0.05)
        raise AssertionError("oxigraph serve did not start listening within 30 s")

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait(timeout=30)

    @property
    def query_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/query"

    @property
    def update_url(self) -> str:
        return f"http://127.0.0.1:{self.port}/update"

    def store(self, **options) -> SparqlEndpointStore:
        return SparqlEndpointStore(self.query_url, self.update_url, **options)


@pytest.fixture(scope="module", params=[False, True], ids=["own-default-graph",
                                                            "union-default-graph"])
def endpoint(request, tmp_path_factory):
    server = OxigraphServer(tmp_path_factory.mktemp("oxigraph"), union=request.param)
    yield server
    server.stop()


@pytest.fixture
def remote(endpoint):
    """A remote store on an emptied endpoint (and the embedded store's twin of it)."""
    store = endpoint.store()
    store.update("DROP ALL")
    yield store
    store.close()


def loaded(store) -> None:
    store.load(DATA.encode(), RdfSyntax.TURTLE, graph=G1)
    store.add([ox.Quad(ox.NamedNode(EX + "o2"), ox.NamedNode(vocab.RDF_TYPE),
                       ox.NamedNode(EX + "Orange"), G2)])


def canonical(answer) -> object:
    """An answer with blank nodes' labels left out (each store names them its own way)."""
    def term(t):
        return "_:" if isinstance(t, ox.BlankNode) else t
    if answer.kind == "ask":
        return answer.boolean
    if answer.kind == "select":
        return answer.variables, sorted((tuple(map(term, r)) for r in answer.rows), key=str)
    return sorted((tuple(map(term, (t.subject, t.predicate, t.object))) for t in answer.triples),
                  key=str)


def test_it_is_a_store_and_declares_what_it_can(endpoint):
    store = endpoint.store()
    assert isinstance(store, Store)
    assert store.capabilities == (Capability.QUERY | Capability.UPDATE | Capability.NAMED_GRAPHS
                                  | Capability.TRANSACTIONS | Capability.EXPORT)
    reader = SparqlEndpointStore(endpoint.query_url)
    assert not Capability.UPDATE & reader.capabilities
    with pytest.raises(CapabilityError, match="no update endpoint"):
        reader.add([ox.Quad(G1, G1, G1, G1)])
    loose = endpoint.store(atomic_updates=False)
    assert not Capability.TRANSACTIONS & loose.capabilities
    with pytest.raises(CapabilityError, match="atomic"):
        with loose.transaction():
            pass


def test_it_answers_as_the_embedded_store_does(remote):
    embedded = OxigraphStore(None)
    # Both stores hold this literal as "1": read back, it must be that, whatever was asked.
    count = ox.Quad(ox.NamedNode(EX + "o2"), ox.NamedNode(EX + "count"),
                    ox.Literal("01", datatype=ox.NamedNode(XSD_INTEGER)), G2)
    for store in (remote, embedded):
        loaded(store)
        store.add([count])
    assert len(remote) == len(embedded)
    assert sorted(g.value for g in remote.graphs()) == sorted(g.value for g in embedded.graphs())
    for sparql in QUERIES + ["CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }",
                             f"DESCRIBE <{EX}o1>"]:
        assert canonical(remote.query(sparql)) == canonical(embedded.query(sparql)), sparql
    # Every pattern shape: each position bound or free, in each graph or all of them.
    orange, rdf_type = ox.NamedNode(EX + "Orange"), ox.NamedNode(vocab.RDF_TYPE)
    for pattern in [(None, None, None, None), (None, rdf_type, orange, None),
                    (ox.NamedNode(EX + "o1"), None, None, G1), (None, None, None, G2),
                    (None, None, ox.Literal("orange", language="en"), None),
                    (None, None, ox.Literal("01", datatype=ox.NamedNode(XSD_INTEGER)), G2)]:
        got = sorted(map(str, remote.quads(*pattern)))
        want = sorted(map(str, embedded.quads(*pattern)))
        if not any(isinstance(t, ox.BlankNode) for q in remote.quads(*pattern) for t in q):
            assert got == want, pattern
        assert len(got) == len(want), pattern


def test_a_blank_node_read_back_names_the_same_node(remote):
    loaded(remote)
    restriction = next(q.object for q in remote.quads(
        ox.NamedNode(EX + "Fruit"), ox.NamedNode(vocab.RDFS_SUBCLASS_OF), None, None)
        if isinstance(q.object, ox.BlankNode))
    about = {q.predicate.value: q.object for q in remote.quads(restriction, None, None, None)}
    assert about[vocab.OWL + "someValuesFrom"] == ox.NamedNode(EX + "Plant")
    assert about[vocab.OWL + "onProperty"] == ox.NamedNode(EX + "growsOn")
    # An RDF list walked node by node, as the reasoner's reader does.
    head = next(remote.quads(ox.NamedNode(EX + "list"), None, None, None)).object
    items = []
    while head != ox.NamedNode(vocab.RDF + "nil"):
        items.append(next(remote.quads(head, ox.NamedNode(vocab.RDF + "first"))).object)
        head = next(remote.quads(head, ox.NamedNode(vocab.RDF + "rest"))).object
    assert items == [ox.NamedNode(EX + "o1"), ox.NamedNode(EX + "box1")]


def test_answers_come_in_every_format_the_embedded_store_writes(remote):
    embedded = OxigraphStore(None)
    loaded(remote)
    loaded(embedded)
    select = "SELECT ?c ?d WHERE { ?c rdfs:subClassOf ?d FILTER(isIRI(?d)) } ORDER BY ?c ?d"
    for fmt in ResultFormat:
        got = remote.query_serialized(select, fmt)
        assert got == embedded.query_serialized(select, fmt), fmt
    construct = "CONSTRUCT { ?s a ?c } WHERE { ?s a ?c FILTER(isIRI(?s)) }"
    for syntax in RdfSyntax:
        got = remote.query_serialized(construct, syntax)
        fmt = {RdfSyntax.TURTLE: ox.RdfFormat.TURTLE, RdfSyntax.RDFXML: ox.RdfFormat.RDF_XML,
               RdfSyntax.NTRIPLES: ox.RdfFormat.N_TRIPLES, RdfSyntax.NQUADS:
               ox.RdfFormat.N_QUADS, RdfSyntax.TRIG: ox.RdfFormat.TRIG}[syntax]
        assert {q.triple for q in ox.parse(got, fmt)} == set(embedded.query(construct).triples)
    with pytest.raises(QueryError, match="results, not turtle"):
        remote.query_serialized(select, RdfSyntax.TURTLE)
    # The dataset named by the protocol's parameters: the one graph G2 as the default graph.
    count = "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"
    got = json.loads(remote.query_serialized(count, ResultFormat.JSON,
                                             default_graphs=[G2.value]))
    assert got["results"]["bindings"][0]["n"]["value"] == "1"


def test_export_writes_each_graph_or_all_of_them(remote):
    loaded(remote)
    out = io.BytesIO()
    remote.export(out, RdfSyntax.NQUADS)
    assert {q.graph_name for q in ox.parse(out.getvalue(), ox.RdfFormat.N_QUADS)} == {G1, G2}
    out = io.BytesIO()
    remote.export(out, RdfSyntax.TURTLE, graph=G2)
    assert len(list(ox.parse(out.getvalue(), ox.RdfFormat.TURTLE))) == 1


def test_a_transaction_applies_whole_or_not_at_all(remote):
    loaded(remote)
    before = sorted(map(str, remote.quads()))
    o1, weight = ox.NamedNode(EX + "o1"), ox.NamedNode(EX + "weight")
    # CREATE GRAPH of a graph that exists fails when run, after the steps before it ran: the
    # endpoint says so as a failure of its own (HTTP 500), and undoes them.
    with pytest.raises(EndpointError, match="already exists") as caught:
        with remote.transaction() as tx:
            tx.remove([ox.Quad(o1, weight, ox.Literal("0.2", datatype=ox.NamedNode(
                vocab.XSD + "decimal")), G1)])
            tx.drop_graph(G2)
            tx.add([ox.Quad(o1, weight, ox.Literal("0.3"), G1)])
            tx.update(f"CREATE GRAPH <{G1.value}>")
    assert caught.value.status == 500
    assert sorted(map(str, remote.quads())) == before
    with remote.transaction() as tx:
        tx.drop_graph(G2)
        tx.update(f"INSERT DATA {{ GRAPH <{EX}g3> {{ <{EX}a> <{EX}b> <{EX}c> }} }}")
    assert {g.value for g in remote.graphs()} == {G1.value, EX + "g3"}


def test_semrob_prefixes_need_no_declaring_and_line_numbers_hold(remote):
    loaded(remote)
    assert remote.query("ASK { ?c rdfs:subClassOf ?d }").boolean is True
    with pytest.raises(QueryError, match="unknown prefix 'nope'"):
        remote.query("SELECT * WHERE { ?s nope:p ?o }")
    # The endpoint's positions, counted in the text as written, as the embedded store has them.
    embedded = OxigraphStore(None)
    for broken in ("SELECT * WHERE { ?s rdfs:label ?o . FILTER( }",
                   "SELECT * WHERE { ?s rdfs:label ?o .\n ?s semrob:x ( }",
                   "INSERT DATA { semrob:a semrob:b ( }", "INSERT DATA {\n semrob:a ( }"):
        run = "update" if broken.startswith("INSERT") else "query"
        with pytest.raises(QueryError) as mine:
            getattr(embedded, run)(broken)
        where = re.search(r"at \d+:\d+", str(mine.value)).group()
        with pytest.raises(QueryError, match=where):
            getattr(remote, run)(broken)


def test_blank_nodes_cannot_be_removed_one_by_one(remote):
    loaded(remote)
    before = len(remote)
    restriction = next(q for q in remote.quads() if isinstance(q.object, ox.BlankNode))
    with pytest.raises(CapabilityError, match="blank node"):
        remote.remove([restriction])
    with pytest.raises(CapabilityError, match="blank node"):
        with remote.transaction() as tx:
            tx.add([ox.Quad(G1, G1, G1, G1)])
            tx.remove([restriction])
    assert len(remote) == before
    with pytest.raises(CapabilityError, match="by IRI"):
        remote.load(b"_:g { <http://example.org/a> <http://example.org/b> 1 }",
                    RdfSyntax.TRIG, graph=G1)
    assert len(remote) == before
    remote.clear_graph(G1)  # the way to take them away: their graph
    assert {g.value for g in remote.graphs()} == {G2.value}


def test_failures_are_typed_and_name_the_endpoint(endpoint, remote):
    dead = SparqlEndpointStore(f"http://127.0.0.1:{free_port()}/query")
    with pytest.raises(EndpointError, match="cannot reach") as caught:
        dead.query("ASK {}")
    assert caught.value.where.startswith("http://127.0.0.1:") and caught.value.status is None
    wrong = SparqlEndpointStore(f"http://127.0.0.1:{endpoint.port}/nothing")
    with pytest.raises(EndpointError, match="no SPARQL query endpoint") as caught:
        wrong.query("ASK {}")
    assert caught.value.status == 404
    with pytest.raises(ValidationError, match="http:// or https://"):
        SparqlEndpointStore("ftp://127.0.0.1/query")
    with pytest.raises(ValidationError, match="pyoxigraph NamedNode"):
        list(remote.quads(EX + "o1"))
    with pytest.raises(ValidationError, match="SPARQL is text"):
        remote.query(b"ASK {}")
    with pytest.raises(QueryError, match="use update"):
        remote.query("DROP ALL")
    remote.close()
    remote.close()
    with pytest.raises(StoreClosedError):
        remote.query("ASK {}")


def test_a_connection_the_server_closed_is_opened_again(tmp_path):
    server = OxigraphServer(tmp_path / "data", union=False)
    try:
        store = server.store(transport=HTTPTransport(timeout=30))
        store.add([ox.Quad(G1, G1, G1, G1)])
        server.stop()  # the kept-alive connection dies with the server
        server.start()
        assert len(store) == 1
    finally:
        server.stop()


def test_the_default_graph_reading_is_found_out(endpoint, remote):
    loaded(remote)
    fresh = endpoint.store()
    assert fresh.union_default_graph is endpoint.union
    assert len(list(fresh.quads())) == len(remote)
    if endpoint.union:
        with pytest.raises(CapabilityError, match="union"):
            list(fresh.quads(graph=ox.DefaultGraph()))


# --- a knowledge base on an endpoint ------------------------------------------------------------
def test_a_knowledge_base_on_an_endpoint_reasons_as_one_on_disk(endpoint, remote):
    from semrob.tasks.model import Step, Task
    from semrob.tasks.store import TaskStore
    local = KnowledgeBase.in_memory()
    kb = KnowledgeBase.connect(endpoint.query_url, endpoint.update_url)
    for base in (local, kb):
        base.load_semrob_ontology()
        TaskStore(base).save(Task("Pack_Orange", (
            Step.of("Take", "right_hand", object_in_hand="Orange"),
            Step.of("PutSomethingSomewhere", "right_hand", object_in_hand="Orange",
                    target="Box")), before=((0, 1),)))
    classes = local.descendants("owl:Thing", include_self=True)
    assert kb.descendants("owl:Thing", include_self=True) == classes
    for name in classes[::7]:
        assert kb.ancestors(name) == local.ancestors(name), name
    assert kb.ask("subclass_of(semrob:'Orange', X)").solutions == \
        local.ask("subclass_of(semrob:'Orange', X)").solutions
    remote_tasks, local_tasks = TaskStore(kb), TaskStore(local)
    from dataclasses import replace
    got, want = remote_tasks.get("Pack_Orange"), local_tasks.get("Pack_Orange")
    assert replace(got, saved_at=None) == replace(want, saved_at=None)
    assert remote_tasks.involving("semrob:Fruit") == local_tasks.involving("semrob:Fruit")
    remote_tasks.delete("Pack_Orange")
    assert [t.name for t in TaskStore(KnowledgeBase.connect(endpoint.query_url)).list()] == []
    kb.close()


def test_what_another_writes_is_seen_after_a_refresh(endpoint, remote):
    mine = KnowledgeBase.connect(endpoint.query_url, endpoint.update_url)
    mine.load_semrob_ontology()
    assert not mine.subsumes("semrob:Clementine", "semrob:Fruit")
    assert mine.ask("subclass_of(semrob:'Clementine', semrob:'Fruit')").solutions == []
    theirs = KnowledgeBase.connect(endpoint.query_url, endpoint.update_url)
    theirs.update("INSERT DATA { GRAPH <urn:x:theirs> { semrob:Clementine rdfs:subClassOf "
                  "semrob:Orange } }")
    theirs.close()
    assert not mine.subsumes("semrob:Clementine", "semrob:Fruit")  # computed before, kept
    mine.refresh()
    assert mine.subsumes("semrob:Clementine", "semrob:Fruit")
    assert mine.ask("subclass_of(semrob:'Clementine', semrob:'Fruit')").solutions == [{}]
    mine.close()
    with pytest.raises(StoreClosedError):
        mine.refresh()


def test_init_on_an_endpoint_counts_the_triples_it_holds_as_on_disk(endpoint, remote,
                                                                   tmp_path):
    import re
    on_disk = semrob_cli("init", kb=tmp_path / "kb")
    done = semrob_cli("init", kb=endpoint.query_url)
    assert on_disk.returncode == done.returncode == 0, done.stderr
    count = re.search(r"(\d+) triples", on_disk.stdout)[1]
    assert re.search(r"(\d+) triples", done.stdout)[1] == count == str(len(remote))
    one_error_line(semrob_cli("init", kb=endpoint.query_url), "already holds semrob's ontology")


def test_the_cli_works_on_an_endpoint_and_a_failed_load_changes_nothing(endpoint, remote,
                                                                        tmp_path, knowrob_owl):
    url = endpoint.query_url  # its update endpoint, /update, is found from it
    assert semrob_cli("init", "--empty", kb=url).returncode == 0
    done = semrob_cli("load", str(knowrob_owl), kb=url)
    assert done.returncode == 0, done.stderr
    rows = [line.split("\t") for line in
            shared_file("knowrob", "knowrob_subsumption.tsv").read_text().splitlines()[1:]]
    result = semrob_cli("subsumes", "--pairs",
                        str(shared_file("knowrob", "knowrob_subsumption.tsv")), kb=url)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [r[2].strip() for r in rows]
    before = len(remote)
    bad = tmp_path / "bad.ttl"
    bad.write_text(f"<{EX}a> <{EX}b> <{EX}c> .\n<{EX}a> <{EX}b> .\n")
    one_error_line(semrob_cli("load", str(bad), kb=url), "bad.ttl")
    assert len(remote) == before
    one_error_line(semrob_cli("task", "start", "X", kb=url), "on disk")
    one_error_line(semrob_cli("query", "ASK {}", kb=f"http://127.0.0.1:{free_port()}/query"),
                   "cannot reach")


def test_another_semrob_serve_is_an_endpoint(tmp_path):
    from test_server import Served
    from semrob.tasks.model import Step, Task
    from semrob.tasks.store import TaskStore
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.load_semrob_ontology()
    served = Served(path)
    try:
        url = served.url + "/sparql"
        kb = KnowledgeBase.connect(url, url)
        assert kb.store.union_default_graph is True
        assert kb.subsumes("semrob:Orange", "knowrob:EdibleFruit")
        TaskStore(kb).save(Task("Take_Orange", (
            Step.of("Take", "right_hand", object_in_hand="Orange"),)))
        assert [t.name for t in TaskStore(KnowledgeBase.connect(url)).list()] == ["Take_Orange"]
    finally:
        assert served.stop() == 0
    with KnowledgeBase.open(path) as kb:  # the write went into the served knowledge base
        assert [t.name for t in TaskStore(kb).list()] == ["Take_Orange"]


class Proxy:
    """A reverse proxy on 127.0.0.1 in front of a real endpoint, as an nginx in front of
    Oxigraph: with ``user``, it asks for HTTP Basic credentials first; with ``relabel``, it
    labels the blank nodes of each JSON answer anew (b0, b1, ...), as Jena's Fuseki does."""

    def __init__(self, behind: str, *, user: str | None = None, password: str = "",
                 relabel: bool = False) -> None:
        import base64
        import http.client
        import re
        import threading
        from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
        expected = "Basic " + base64.b64encode(f"{user}:{password}".encode()).decode()
        self.seen: list[str | None] = []
        seen = self.seen

        def relabelled(data: bytes) -> bytes:
            labels: dict[str, str] = {}

            def label(m):
                name = labels.setdefault(m.group(1), f"b{len(labels)}")
                return f'"type":"bnode","value":"{name}"'.encode()
            return re.sub(rb'"type":\s*"bnode",\s*"value":\s*"([^"]+)"', label, data)

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
                seen.append(self.headers.get("Authorization"))
                if user is not None and self.headers.get("Authorization") != expected:
                    self.send_response(401)
                    self.send_header("WWW-Authenticate", 'Basic realm="sparql"')
                    self.send_header("Content-Length", "13")
                    self.end_headers()
                    self.wfile.write(b"who are you?\n")
                    return
                host, port = behind.split(":")
                upstream = http.client.HTTPConnection(host, int(port), timeout=30)
                headers = {k: v for k, v in self.headers.items()
                           if k.lower() in ("content-type", "accept")}
                upstream.request("POST", self.path, body=body, headers=headers)
                answer = upstream.getresponse()
                data = answer.read()
                media = answer.getheader("Content-Type", "text/plain")
                if relabel and "json" in media:
                    data = relabelled(data)
                self.send_response(answer.status)
                self.send_header("Content-Type", media)
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)
                upstream.close()

            def log_message(self, *args) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = self.server.server_address[1]
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def stop(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def test_credentials_in_the_url_go_as_basic_auth_and_never_into_a_message(endpoint, remote):
    loaded(remote)
    proxy = Proxy(f"127.0.0.1:{endpoint.port}", user="robot", password="s3cret:pw")
    try:
        base = f"127.0.0.1:{proxy.port}"
        store = SparqlEndpointStore(f"http://robot:s3cret%3Apw@{base}/query",
                                    f"http://robot:s3cret%3Apw@{base}/update")
        assert store.query_url == f"http://{base}/query"
        assert len(store) == len(remote)
        store.add([ox.Quad(G1, G1, G1, G2)])
        assert len(remote) == len(store)
        wrong = SparqlEndpointStore(f"http://robot:guess@{base}/query")
        with pytest.raises(EndpointError, match="refused access") as caught:
            len(wrong)
        assert caught.value.status == 401 and "guess" not in str(caught.value)
        result = semrob_cli("query", "ASK { ?s ?p ?o }", kb=f"http://robot:guess@{base}/query")
        line = one_error_line(result, "refused access", "HTTP 401")
        assert "guess" not in line
        assert semrob_cli("query", "ASK { ?s ?p ?o }",
                          kb=f"http://robot:s3cret%3Apw@{base}/query").stdout.strip() == "true"
        assert None not in proxy.seen[:2]  # sent with the first request, not after a 401
    finally:
        proxy.stop()


def test_an_endpoint_that_relabels_blank_nodes_in_each_answer_is_refused(endpoint, remote):
    loaded(remote)
    proxy = Proxy(f"127.0.0.1:{endpoint.port}", relabel=True)
    try:
        store = SparqlEndpointStore(f"http://127.0.0.1:{proxy.port}/query",
                                    union_default_graph=endpoint.union)
        assert store.query("ASK { ?s ?p ?o }").boolean is True  # one answer is fine
        with pytest.raises(CapabilityError, match="labels blank nodes anew"):
            list(store.quads())
        result = semrob_cli("classes", "--under", f"<{EX}Food>",
                            kb=f"http://127.0.0.1:{proxy.port}/query")
        one_error_line(result, "labels blank nodes anew")
    finally:
        proxy.stop()
    assert remote._check_blank_labels() is None  # Oxigraph keeps them


class OneShotServer:
    """A real socket server that answers its first request, then reads the second in full
    and closes the connection without an answer (as a server that crashed after applying
    it would), then answers again."""

    def __init__(self) -> None:
        import threading
        self.received: list[bytes] = []
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(4)
        self.port = self.listener.getsockname()[1]
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        answer = (b"HTTP/1.1 200 OK\r\nContent-Type: application/sparql-results+json\r\n"
                  b"Content-Length: 27\r\n\r\n" + b'{"head":{},"boolean":true}\n')
        while True:
            try:
                connection, _ = self.listener.accept()
            except OSError:
                return
            with connection:
                data = b""
                while True:
                    while b"\r\n\r\n" not in data:
                        chunk = connection.recv(65536)
                        if not chunk:
                            break
                        data += chunk
                    if b"\r\n\r\n" not in data:
                        break
                    head, _, rest = data.partition(b"\r\n\r\n")
                    length = int(next(line.split(b":")[1] for line in head.split(b"\r\n")
                                      if line.lower().startswith(b"content-length")))
                    while len(rest) < length:
                        rest += connection.recv(65536)
                    self.received.append(rest[:length])
                    data = rest[length:]
                    if len(self.received) == 2:
                        break  # read in full, never answered
                    connection.sendall(answer)

    def stop(self) -> None:
        self.listener.close()


@pytest.mark.parametrize("kind", ["update", "query"])
def test_an_update_is_never_sent_twice_a_query_may_be(kind):
    server = OneShotServer()
    try:
        url = f"http://127.0.0.1:{server.port}/sparql"
        store = SparqlEndpointStore(url, url, union_default_graph=True)  # nothing to probe
        assert store.query("ASK {}").boolean is True
        if kind == "update":
            with pytest.raises(EndpointError, match="may or may not have been carried out"):
                store.update(f"INSERT DATA {{ <{EX}a> <{EX}b> <{EX}c> }}")
            assert len(server.received) == 2
        else:
            assert store.query("ASK { ?s ?p ?o }").boolean is True
            assert len(server.received) == 3 and server.received[1] == server.received[2]
    finally:
        server.stop()


def test_the_union_probe_is_not_fooled_by_a_triple_in_both(tmp_path):
    server = OxigraphServer(tmp_path / "data", union=False)
    try:
        store = server.store()
        t = f"<{EX}a> <{EX}b> <{EX}c> ."
        store.update(f"INSERT DATA {{ {t} GRAPH <{EX}onto> {{ {t} }} }}")
        store.add([ox.Quad(ox.NamedNode(EX + "task"), ox.NamedNode(vocab.RDF_TYPE),
                           ox.NamedNode(EX + "Task"), ox.NamedNode(EX + "tasks"))])
        fresh = server.store()
        assert fresh.union_default_graph is False
        assert fresh.query(f"ASK {{ <{EX}task> a <{EX}Task> }}").boolean is True
    finally:
        server.stop()


def test_blank_nodes_in_a_transaction_name_one_node_per_label(remote):
    embedded = OxigraphStore(None)
    node = ox.BlankNode("shared")
    first = ox.Quad(node, ox.NamedNode(EX + "p"), ox.Literal("1"), G1)
    second = ox.Quad(node, ox.NamedNode(EX + "q"), ox.Literal("2"), G1)
    for store in (remote, embedded):
        with store.transaction() as tx:
            tx.add([first])
            tx.add([second])
    count = "SELECT (COUNT(DISTINCT ?b) AS ?n) WHERE { ?b ?p ?o FILTER(isBlank(?b)) }"
    assert remote.query(count).rows == embedded.query(count).rows
    assert remote.query(count).rows[0][0].value == "1"
    before = len(remote)
    with pytest.raises(CapabilityError, match="_:shared"):
        with remote.transaction() as tx:
            tx.add([first])
            tx.drop_graph(G2)
            tx.add([second])
    assert len(remote) == before


def test_a_comment_closing_a_queued_update_ends_there(remote):
    for store in (remote, OxigraphStore(None)):
        with store.transaction() as tx:
            tx.update(f"INSERT DATA {{ GRAPH <{G1.value}> {{ <{EX}a> <{EX}b> 1 }} }} # one")
            tx.add([ox.Quad(ox.NamedNode(EX + "a"), ox.NamedNode(EX + "b"), ox.Literal("2"),
                            G1)])
        assert len(store) == 2


def test_what_sparql_11_cannot_carry_is_refused(endpoint, remote):
    loaded(remote)
    before = len(remote)
    term = ox.Triple(ox.NamedNode(EX + "a"), ox.NamedNode(EX + "b"), ox.NamedNode(EX + "c"))
    quad = ox.Quad(ox.NamedNode(EX + "s"), ox.NamedNode(EX + "says"), term, G1)
    for use in (lambda: remote.add([quad]), lambda: remote.remove([quad]),
                lambda: list(remote.quads(None, None, term))):
        with pytest.raises(CapabilityError, match="triple terms"):
            use()
    assert len(remote) == before
    count = "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"
    embedded = OxigraphStore(None)
    loaded(embedded)
    for store in (remote, embedded):  # an empty dataset is empty
        got = json.loads(store.query_serialized(count, ResultFormat.JSON, default_graphs=[]))
        assert got["results"]["bindings"][0]["n"]["value"] == "0"
    if endpoint.union:
        with pytest.raises(CapabilityError, match="union"):
            remote.query(count, union=False)


def test_urls_that_do_not_parse_or_hold_a_token_are_one_clean_line(endpoint):
    for url in ("http://127.0.0.1:abc/query", "http://[::1/query",
                "http://u:pw@127.0.0.1:99999/query"):
        line = one_error_line(semrob_cli("query", "ASK {}", kb=url), "http://")
        assert "pw" not in line
    line = one_error_line(semrob_cli("task", "start", "X",
                                     kb=f"http://s3cr3tT0ken@127.0.0.1:{endpoint.port}/query"),
                          "on disk")
    assert "s3cr3tT0ken" not in line
    done = semrob_cli("query", "ASK {}", kb=f"HTTP://127.0.0.1:{endpoint.port}/query")
    assert done.returncode == 0 and done.stdout.strip() in ("true", "false"), done.stderr


def test_an_endpoint_that_never_answers_is_given_up_after_timeout():
    with socket.socket() as silent:  # accepts connections and never says a word
        silent.bind(("127.0.0.1", 0))
        silent.listen()
        url = f"http://127.0.0.1:{silent.getsockname()[1]}/query"
        started = time.monotonic()
        line = one_error_line(semrob_cli("--timeout", "0.5", "query", "ASK {}", kb=url), "0.5 s")
        assert url in line and time.monotonic() - started < 60
        assert "no answer" in line
        for wrong in ("0", "inf", "nan", "1e12"):  # usage errors, before anything is sent
            done = semrob_cli("--timeout", wrong, "query", "ASK {}", kb=url)
            assert done.returncode == 2 and "--timeout" in done.stderr, (wrong, done.stderr)
            assert "Traceback" not in done.stderr
    for wrong in (0.0, -1.0, float("inf"), float("nan"), 1e12):
        with pytest.raises(ValidationError, match="time limit"):
            HTTPTransport(timeout=wrong)


def test_first_line_columns_are_counted_from_the_callers_text_in_each_wording():
    from semrob.kb.sparql_store import _line_one_columns
    jena = 'Encountered " "(" "( "" at line 1, column 104.'
    assert _line_one_columns(jena, 56) == 'Encountered " "(" "( "" at line 1, column 48.'
    assert _line_one_columns("Line 1, column 70: Variable used when already in-scope",
                             56) == "Line 1, column 14: Variable used when already in-scope"
    assert _line_one_columns("error at 1:104: expected", 56) == "error at 1:48: expected"
    assert _line_one_columns("error at 2:31: expected", 56) == "error at 2:31: expected"
    assert _line_one_columns("error at 1:10: expected", 56) == "error at 1:10: expected"
