"""The remote store backend: any SPARQL 1.1 Query/Update endpoint, over the SPARQL 1.1 Protocol.

DESIGN.md's answer for users who outgrow one machine: Oxigraph server, Fuseki, Virtuoso,
GraphDB, Neptune, or another ``semrob serve``. Everything goes through one ``Transport``
(semrob.kb.transport), queries and updates as the Protocol has them (POSTed bodies), so any
compliant endpoint can serve. It is tested against Oxigraph's server and ``semrob serve``.
What SPARQL 1.1 itself cannot do, the store declares and refuses:

- **Blank nodes.** SPARQL has no way to name a blank node already stored. A blank node written
  here names a new node on the endpoint, one per label throughout a data block; the adds of a
  transaction that follow one another are one block, so an OWL restriction or an RDF list
  stays whole. One label in two adds that other operations part is refused
  (``CapabilityError``), as is removing a quad that holds a blank node: drop or replace its
  graph instead. Reading works when the endpoint keeps its labels from one answer to the next
  (Oxigraph does; Jena's Fuseki, by default, labels each answer anew): a pattern with a blank
  node then matches it by label. An endpoint found to relabel is refused on the first read by
  pattern, since the taxonomy would take two restrictions for one.
- **RDF 1.2 triple terms** do not exist in SPARQL 1.1: writing or matching one is refused.
- **The default graph.** semrob queries the union of all graphs by default. With
  ``union_default_graph=True`` the endpoint's default graph already is that union
  (``semrob serve``, ``oxigraph serve --union-default-graph``); with False (the SPARQL
  default, and plain ``oxigraph serve``) each union query first lists the endpoint's graphs
  (one more request) and names them all as its dataset, leaving out what the endpoint holds in
  its own default graph (semrob writes only into named graphs). With None (the default) the
  store finds out on first need, asking whether the default graph lacks any of the first
  thousand triples of the named graphs. An endpoint with no triple in a named graph is asked
  again later: until one is written the two readings answer alike. On a union endpoint the
  default graph's own triples cannot be read apart (``union=False``, ``DefaultGraph``).
- **Atomicity.** A transaction is one update request; the Protocol leaves its atomicity to the
  endpoint (Oxigraph applies a request all or nothing). Declare ``atomic_updates=False`` for
  one that does not, and TRANSACTIONS is not offered.
"""

from __future__ import annotations

import base64
import io
import re
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO
from urllib.parse import unquote, urlencode, urlsplit, urlunsplit

import pyoxigraph as ox

from semrob import vocab
from semrob.errors import (CapabilityError, EndpointError, ParseError, QueryError, StoreClosedError,
                           ValidationError)
from semrob.kb.sparql import (answer_format, blank_labels, check_answer_format, check_pattern,
                              check_query, data_block, graph_nodes, holds_triple_terms,
                              names_blank_nodes, names_its_dataset, ntriples_term, query_form,
                              transaction_blocks, transaction_update, undeclared_prefixes,
                              unknown_prefix_hint)
from semrob.kb.store import (Capability, GraphName, QueryResult, RdfSyntax, ResultFormat, Term,
                             Transaction, quad_list, sparql_text)
from semrob.kb.transport import (DEFAULT_TIMEOUT, HTTPTransport, Response, Transport,
                                 without_password)

RDF_MEDIA: dict[RdfSyntax, tuple[str, ox.RdfFormat]] = {
    RdfSyntax.TURTLE: ("text/turtle", ox.RdfFormat.TURTLE),
    RdfSyntax.RDFXML: ("application/rdf+xml", ox.RdfFormat.RDF_XML),
    RdfSyntax.NTRIPLES: ("application/n-triples", ox.RdfFormat.N_TRIPLES),
    RdfSyntax.NQUADS: ("application/n-quads", ox.RdfFormat.N_QUADS),
    RdfSyntax.TRIG: ("application/trig", ox.RdfFormat.TRIG),
}
RESULT_MEDIA: dict[ResultFormat, tuple[str, ox.QueryResultsFormat]] = {
    ResultFormat.JSON: ("application/sparql-results+json", ox.QueryResultsFormat.JSON),
    ResultFormat.XML: ("application/sparql-results+xml", ox.QueryResultsFormat.XML),
    ResultFormat.CSV: ("text/csv", ox.QueryResultsFormat.CSV),
    ResultFormat.TSV: ("text/tab-separated-values", ox.QueryResultsFormat.TSV),
}
# What an answer may come back as, by media type (an endpoint may ignore the one asked for).
_RESULTS_READ = {media: fmt for media, fmt in RESULT_MEDIA.values() if media != "text/csv"}
_RESULTS_READ["application/json"] = ox.QueryResultsFormat.JSON
_RDF_READ = {media: fmt for media, fmt in RDF_MEDIA.values()}
_RDF_READ.update({"text/plain": ox.RdfFormat.N_TRIPLES, "application/x-turtle":
                  ox.RdfFormat.TURTLE, "application/xml": ox.RdfFormat.RDF_XML})
_QUAD_SYNTAXES = {RdfSyntax.NQUADS, RdfSyntax.TRIG}
_ACCEPT_RESULTS = ", ".join((RESULT_MEDIA[ResultFormat.JSON][0] + ";q=1.0",
                          RESULT_MEDIA[ResultFormat.XML][0] + ";q=0.9",
                          RESULT_MEDIA[ResultFormat.TSV][0] + ";q=0.8"))
_ACCEPT_GRAPH = ", ".join((RDF_MEDIA[RdfSyntax.NTRIPLES][0] + ";q=1.0",
                        RDF_MEDIA[RdfSyntax.TURTLE][0] + ";q=0.9",
                        RDF_MEDIA[RdfSyntax.RDFXML][0] + ";q=0.8"))
_FORM = "application/x-www-form-urlencoded"
_NO_GRAPH = "urn:semrob:no-graph"  # named as the default graph of a dataset that has none
_POSITIONS = ("s", "p", "o", "g")


class SparqlEndpointStore:
    """A ``Store`` on a remote SPARQL 1.1 endpoint (``update_url`` None: read only)."""

    def __init__(self, query_url: str, update_url: str | None = None, *,
                 union_default_graph: bool | None = None, atomic_updates: bool = True,
                 transport: Transport | None = None,
                 timeout: float = DEFAULT_TIMEOUT) -> None:
        """Talk to the endpoint at ``query_url`` (and write through ``update_url``); see the
        module's text for ``union_default_graph`` and ``atomic_updates``; ``transport``
        replaces the default keep-alive HTTP one (whose time limit is ``timeout``)."""
        # Credentials in a URL (http://user:password@host/...) go as HTTP Basic authorisation,
        # and never into a message: the URLs kept are without them.
        self._authorization: dict[str, str] = {}
        self.query_url = self._endpoint(query_url, "query endpoint")
        self.update_url = self._endpoint(update_url, "update endpoint") if update_url else None
        self._union_default_graph = union_default_graph
        self._blank_labels_kept: bool | None = None  # found out on first need
        self._writes = 0  # update requests sent: the blank-label probe asks again after one
        self._blank_probe_at: int | None = None
        self._transport = transport if transport is not None else HTTPTransport(timeout=timeout)
        if not isinstance(self._transport, Transport):
            raise CapabilityError(f"a {type(self._transport).__name__} is no Transport: it "
                                  "lacks request() or close()", where="transport")
        capabilities = Capability.QUERY | Capability.NAMED_GRAPHS | Capability.EXPORT
        if self.update_url:
            capabilities |= Capability.UPDATE
            if atomic_updates:
                capabilities |= Capability.TRANSACTIONS
        self.capabilities = capabilities
        self._prefixes = vocab.sparql_prefixes()
        self._closed = False

    def _endpoint(self, url: str, where: str) -> str:
        try:
            parts = urlsplit(url) if isinstance(url, str) else None
            if parts is not None:
                parts.port  # noqa: B018 - raises ValueError for a port that is no number
        except ValueError:
            parts = None
        if parts is None or parts.scheme.lower() not in ("http", "https") or not parts.hostname:
            raise ValidationError(f"a SPARQL endpoint is an http:// or https:// URL, not "
                                  f"{without_password(url)!r}", where=where)
        if parts.username is None:
            return url
        bare = urlunsplit(parts._replace(netloc=parts.netloc.rpartition("@")[2]))
        secret = f"{unquote(parts.username)}:{unquote(parts.password or '')}"
        self._authorization[bare] = "Basic " + base64.b64encode(secret.encode()).decode()
        return bare

    @property
    def union_default_graph(self) -> bool:
        """Whether the endpoint's default graph is the union of its named graphs (as given, or
        found out: see the module's text)."""
        if self._union_default_graph is None:
            if not self._ask_boolean("ASK { GRAPH ?g { ?s ?p ?o } }"):
                return False  # nothing in a named graph: both readings give the same answers
            # Not the union when a triple of a named graph is missing from the default graph;
            # the first thousand are asked about, which bounds the cost on a union endpoint.
            self._union_default_graph = not self._ask_boolean(
                "ASK { { SELECT ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } } LIMIT 1000 } "
                "FILTER NOT EXISTS { ?s ?p ?o } }")
        return self._union_default_graph

    def _check_blank_labels(self) -> None:
        """Refuse an endpoint that labels blank nodes anew in each answer (Jena's Fuseki does
        by default): their labels then name different nodes in different reads, and the
        taxonomy would join restrictions that have nothing in common. Asked once two blank
        nodes exist: is the second of two, asked for alone, labelled as it was?"""
        if self._blank_labels_kept is not None:
            if not self._blank_labels_kept:
                raise CapabilityError(
                    "this endpoint labels blank nodes anew in each answer (as Jena's Fuseki "
                    "does by default), so semrob cannot tell them apart from one request to "
                    "the next; use one that keeps its labels (Oxigraph)", where=self.query_url)
            return
        if self._blank_probe_at == self._writes:
            return  # too few blank nodes when last asked, and this store wrote none since
        first = "SELECT DISTINCT ?b WHERE { GRAPH ?g { ?b ?p ?o } FILTER(isBlank(?b)) }"
        two = [row[0] for row in self._select(first + " LIMIT 2")]
        if len(two) < 2:
            self._blank_probe_at = self._writes  # one cannot be taken for another
            return
        again = [row[0] for row in self._select(first + " LIMIT 1 OFFSET 1")]
        self._blank_labels_kept = again == two[1:]
        self._check_blank_labels()

    def _ask_boolean(self, sparql: str) -> bool:
        answer = _read_results(self._post_query(sparql, _ACCEPT_RESULTS, as_written=True),
                               self.query_url)
        if not isinstance(answer, ox.QueryBoolean):
            raise EndpointError("answered an ASK with solutions", where=self.query_url)
        return bool(answer)

    @property
    def path(self) -> str:
        """Where the store is, for messages (the query endpoint's URL)."""
        return self.query_url

    def __repr__(self) -> str:
        return f"SparqlEndpointStore({self.query_url!r}, {self.update_url!r})"

    # --- talking to the endpoint ---------------------------------------------------------------
    def _send(self, url: str, kind: str, text: str, fields: list[tuple[str, str]],
              accept: str | None) -> Response:
        """POST ``text`` as the Protocol's ``kind`` ("query" or "update"): directly as the
        body, or form-encoded when other ``fields`` (the dataset) go with it. The direct
        form spares percent-encoding a large INSERT DATA, which costs more than sending it."""
        if self._closed:
            raise StoreClosedError("the store is closed; open it again to use it", where=url)
        if fields:
            headers = {"Content-Type": _FORM + "; charset=utf-8"}
            body = urlencode([(kind, text), *fields]).encode("utf-8")
        else:
            headers = {"Content-Type": f"application/sparql-{kind}; charset=utf-8"}
            body = text.encode("utf-8")
        if accept:
            headers["Accept"] = accept
        if url in self._authorization:
            headers["Authorization"] = self._authorization[url]
        return self._transport.request("POST", url, headers=headers, body=body,
                                       replayable=kind == "query")

    def _with_prefixes(self, sparql: str) -> str:
        # semrob's prefixes, declared on the first line so that the endpoint's line numbers in
        # a syntax error still match the text as written.
        used = sorted(p for p in undeclared_prefixes(sparql) if p in self._prefixes)
        return "".join(f"PREFIX {p}: <{self._prefixes[p]}> " for p in used) + sparql

    def _check(self, answer: Response, sent: str, where: str, url: str, *,
               written: str | None = None) -> Response:
        """The answer, if the endpoint took the request; else the error it means. ``written``:
        the caller's text, of which ``sent`` is semrob's prefixes and then that text."""
        if 200 <= answer.status < 300:
            return answer
        said = _first_line(answer.body) or f"HTTP {answer.status}"
        if answer.status == 400:  # the endpoint refused the text: malformed, or past its dialect
            hint = unknown_prefix_hint(sent if written is None else written, self._prefixes)
            if written is not None and sent.endswith(written):
                said = _line_one_columns(said, len(sent) - len(written))
            raise QueryError(f"the endpoint refused the SPARQL {where}: {hint or said}",
                             where=where)
        if answer.status in (401, 403):
            raise EndpointError(f"the endpoint refused access (HTTP {answer.status}): {said}",
                                where=url, status=answer.status)
        if answer.status in (404, 405):
            raise EndpointError(f"no SPARQL {where} endpoint here (HTTP {answer.status})",
                                where=url, status=answer.status)
        raise EndpointError(f"the endpoint failed (HTTP {answer.status}): {said}", where=url,
                            status=answer.status)

    def _post_query(self, sparql: str, accept: str,
                    dataset: list[tuple[str, str]] | None = None, *, union: bool = True,
                    as_written: bool = False) -> Response:
        """Send a caller's query, with semrob's prefixes, on the dataset given (protocol
        fields), else a union query naming every graph when the endpoint's default graph is
        not their union already; ``as_written``: semrob's own query (full IRIs, its graphs
        named in it), sent as it is."""
        if as_written:
            text, fields = sparql, []
        else:
            text, fields = self._with_prefixes(sparql), self._dataset(sparql, dataset, union)
        return self._check(self._send(self.query_url, "query", text, fields, accept), text,
                           "query", self.query_url, written=sparql)

    def _dataset(self, sparql: str, dataset: list[tuple[str, str]] | None,
                 union: bool) -> list[tuple[str, str]]:
        """The protocol fields naming a caller's query's dataset (none: the endpoint's)."""
        if dataset is not None:
            if not any(name == "default-graph-uri" for name, _ in dataset):
                # No default graph named: it is empty (an endpoint would take its own).
                return [("default-graph-uri", _NO_GRAPH), *dataset]
            return dataset
        if not union:
            if self.union_default_graph:
                raise CapabilityError("this endpoint's default graph is the union of its "
                                      "graphs: what it holds of its own cannot be queried "
                                      "apart", where=self.query_url)
            return []
        if self.union_default_graph or names_its_dataset(sparql):
            return []
        graphs = [g.value for g in self.graphs() if isinstance(g, ox.NamedNode)]
        return ([("default-graph-uri", g) for g in graphs]
                + [("named-graph-uri", g) for g in graphs])

    def _select(self, sparql: str) -> ox.QuerySolutions:
        answer = self._post_query(sparql, _ACCEPT_RESULTS, as_written=True)
        solutions = _read_results(answer, self.query_url)
        if isinstance(solutions, ox.QueryBoolean):
            raise EndpointError("answered a SELECT with a boolean", where=self.query_url)
        return solutions

    # --- reading -------------------------------------------------------------------------------
    def quads(self, subject: Term | None = None, predicate: ox.NamedNode | None = None,
              obj: Term | None = None, graph: GraphName | None = None) -> Iterator[ox.Quad]:
        """Quads matching a pattern (``None`` matches anything; graph None: every named graph,
        and the default graph when it is the endpoint's own)."""
        check_pattern(subject=subject, predicate=predicate, object=obj, graph=graph)
        if isinstance(obj, ox.Triple):
            raise CapabilityError("RDF 1.2 triple terms cannot go to a SPARQL 1.1 endpoint",
                                  where="object")
        # Asked once (it may cost a probe request), and only when it matters.
        union = (self.union_default_graph if graph is None or isinstance(graph, ox.DefaultGraph)
                 else True)
        if isinstance(graph, ox.DefaultGraph) and union:
            raise CapabilityError("this endpoint's default graph is the union of its graphs: "
                                  "what it holds of its own cannot be read apart",
                                  where=self.query_url)
        self._check_blank_labels()
        terms = (subject, predicate, obj, graph)
        # A blank node cannot be named in a query: its position is a variable, matched here.
        wanted = [(i, t) for i, t in enumerate(terms) if isinstance(t, ox.BlankNode)]
        # A literal is read back as the endpoint stores it ("01"^^xsd:integer may be held as
        # "1", as Oxigraph does): its position is a variable, bound to the literal by VALUES.
        stored_form = isinstance(obj, ox.Literal)
        slots = [("?" + _POSITIONS[i]) if t is None or isinstance(t, ox.BlankNode)
                 or (i == 2 and stored_form) else ntriples_term(t) for i, t in enumerate(terms)]
        s, p, o, g = slots
        inner = f"{s} {p} {o} ."
        if isinstance(graph, ox.DefaultGraph):
            where = inner
        elif graph is None and not union:
            where = f"{{ GRAPH ?g {{ {inner} }} }} UNION {{ {inner} }}"
        else:
            where = f"GRAPH {g} {{ {inner} }}"
        if stored_form:
            where = f"VALUES ?o {{ {ntriples_term(obj)} }} {where}"
        # Outside the GRAPH block, where its variable is bound.
        where += "".join(f" FILTER(isBlank(?{_POSITIONS[i]}))" for i, _ in wanted)
        shown = [v for v in slots if v.startswith("?")]
        if graph is None and "?g" not in shown:
            shown.append("?g")
        solutions = self._select(f"SELECT {' '.join(shown)} WHERE {{ {where} }}")
        names = [v.value for v in solutions.variables]
        index = {name: names.index(name) for name in names}
        fixed = [None if t is None or isinstance(t, ox.BlankNode) or (i == 2 and stored_form)
                 else t for i, t in enumerate(terms)]
        out = []
        for row in solutions:
            quad_terms = [fixed[i] if fixed[i] is not None else row[index[_POSITIONS[i]]]
                          if _POSITIONS[i] in index else None for i in range(4)]
            if quad_terms[3] is None:
                quad_terms[3] = ox.DefaultGraph()
            if all(quad_terms[i] == t for i, t in wanted):
                out.append(ox.Quad(*quad_terms))
        return iter(out)

    def __len__(self) -> int:
        where = "{ GRAPH ?g { ?s ?p ?o } }"
        if not self.union_default_graph:
            where += " UNION { ?s ?p ?o }"
        rows = list(self._select(f"SELECT (COUNT(*) AS ?n) WHERE {{ {where} }}"))
        return int(rows[0][0].value) if rows and rows[0][0] is not None else 0

    def graphs(self) -> list[ox.NamedNode | ox.BlankNode]:
        """The named graphs the endpoint has (asked without reading their triples)."""
        return [row[0] for row in self._select(
            "SELECT DISTINCT ?g WHERE { GRAPH ?g { } }") if row[0] is not None]

    def query(self, sparql: str, *, union: bool = True) -> QueryResult:
        """Evaluate a SPARQL 1.1 query on the endpoint and materialise its answer."""
        check_query(sparql)
        graph = query_form(sparql) in ("construct", "describe")
        answer = self._post_query(sparql, _ACCEPT_GRAPH if graph else _ACCEPT_RESULTS, union=union)
        if graph:
            return QueryResult(kind="graph", triples=tuple(
                q.triple for q in _read_rdf(answer, self.query_url)))
        solutions = _read_results(answer, self.query_url)
        if isinstance(solutions, ox.QueryBoolean):
            return QueryResult(kind="ask", boolean=bool(solutions))
        names = tuple(v.value for v in solutions.variables)
        rows = tuple(tuple(sol[i] for i in range(len(names))) for sol in solutions)
        return QueryResult(kind="select", variables=names, rows=rows)

    def query_serialized(self, sparql: str, fmt: ResultFormat | RdfSyntax, *,
                         union: bool = True, default_graphs: Sequence[str] | None = None,
                         named_graphs: Sequence[str] | None = None) -> bytes:
        """Evaluate a query and give its answer in ``fmt``, as the endpoint wrote it when it
        honoured the Accept header, re-serialised here when it answered in another format."""
        fmt = answer_format(fmt)
        check_query(sparql)
        graph = query_form(sparql) in ("construct", "describe")
        check_answer_format(graph, fmt)
        dataset = None
        if default_graphs is not None or named_graphs is not None:
            dataset = ([("default-graph-uri", g.value)
                        for g in graph_nodes(default_graphs, "default-graph-uri")]
                       + [("named-graph-uri", g.value)
                          for g in graph_nodes(named_graphs, "named-graph-uri")])
        media = (RDF_MEDIA[fmt] if graph else RESULT_MEDIA[fmt])[0]
        fallback = _ACCEPT_GRAPH if graph else _ACCEPT_RESULTS
        answer = self._post_query(sparql, f"{media}, {fallback.replace('q=1.0', 'q=0.5')}", dataset,
                           union=union)
        if answer.media_type == media:
            return answer.body
        if graph:
            out = io.BytesIO()
            ox.serialize(_read_rdf(answer, self.query_url), out, RDF_MEDIA[fmt][1],
                         prefixes=vocab.PREFIXES)
            return out.getvalue()
        return _read_results(answer, self.query_url).serialize(format=RESULT_MEDIA[fmt][1])

    # --- writing -------------------------------------------------------------------------------
    def _check_writable(self) -> str:
        if self.update_url is None:
            raise CapabilityError("the store has no update endpoint: it cannot be written",
                                  where=self.query_url)
        return self.update_url

    def update(self, sparql: str) -> None:
        """Apply a SPARQL 1.1 update on the endpoint (in one request)."""
        written = sparql_text(sparql, "update")
        self._post_update(self._with_prefixes(written), written=written)

    def _post_update(self, text: str, *, written: str | None = None) -> None:
        url = self._check_writable()
        self._writes += 1
        self._check(self._send(url, "update", text, [], None), text, "update", url,
                    written=written)

    def add(self, quads: Iterable[ox.Quad]) -> None:
        """Add quads in one request (blank nodes make new nodes: see the module's text)."""
        self._check_writable()
        quads = quad_list(quads, "add")
        _check_graph_names(quads)
        if quads:  # full IRIs only: no prefixes to declare
            self._post_update(data_block("INSERT DATA", quads))

    def remove(self, quads: Iterable[ox.Quad]) -> None:
        """Remove quads in one request; quads that hold a blank node are refused."""
        self._check_writable()
        quads = quad_list(quads, "remove")
        self._check_removable(quads)
        if quads:
            self._post_update(data_block("DELETE DATA", quads))

    def _check_removable(self, quads: Sequence[ox.Quad]) -> None:
        _refuse_triple_terms(quads)
        if names_blank_nodes(quads):
            raise CapabilityError("SPARQL cannot name a stored blank node, so a quad that holds "
                                  "one cannot be removed from a remote endpoint; drop or "
                                  "replace its graph instead", where=self.query_url)

    def load(self, source: Path | bytes, syntax: RdfSyntax, *, graph: ox.NamedNode,
             base_iri: str | None = None) -> None:
        """Parse a document here and add it into one named graph, in one request."""
        self._check_writable()
        check_pattern(graph=graph)
        where = str(source) if isinstance(source, Path) else "input"
        syntax = _syntax(syntax)
        fmt = RDF_MEDIA[syntax][1]
        try:
            kwargs = {"path": str(source)} if isinstance(source, Path) else {"input": source}
            quads = [q if not isinstance(q.graph_name, ox.DefaultGraph)
                     else ox.Quad(q.subject, q.predicate, q.object, graph)
                     for q in ox.parse(format=fmt, base_iri=base_iri, **kwargs)]
        except SyntaxError as exc:
            raise ParseError(f"malformed {syntax.value}: {exc}", where=where) from exc
        except (ValueError, OSError) as exc:
            raise ParseError(f"cannot load {syntax.value}: {exc}", where=where) from exc
        self.add(quads)

    @contextmanager
    def transaction(self) -> Iterator[Transaction]:
        """Gather adds, removes, drops and updates; send them as one update request when the
        block ends cleanly (the endpoint applies it atomically: ``atomic_updates``)."""
        self._check_writable()
        if not Capability.TRANSACTIONS & self.capabilities:
            raise CapabilityError("the endpoint was declared not to apply an update request "
                                  "atomically (atomic_updates=False)", where=self.query_url)
        tx = Transaction()
        yield tx
        if tx.empty:
            return
        self._check_removable(tx.quads("remove"))
        _check_graph_names(tx.quads("add"))
        _check_blank_node_scopes(tx)
        update = transaction_update(tx)
        if any(kind == "update" for kind, _ in tx.operations):
            update = self._with_prefixes(update)  # a caller's text may use semrob's prefixes
        if update:
            self._post_update(update)

    def clear_graph(self, graph: ox.NamedNode) -> None:
        """Remove every quad of one named graph."""
        self._check_writable()
        check_pattern(graph=graph)
        self.update(f"DROP SILENT GRAPH {ntriples_term(graph)}")

    # --- export --------------------------------------------------------------------------------
    def export(self, out: IO[bytes], syntax: RdfSyntax, *, graph: GraphName | None = None) -> None:
        """Serialise one graph, or all graphs (quads syntaxes) / their union as triples."""
        syntax = _syntax(syntax)
        check_pattern(graph=graph)
        fmt = RDF_MEDIA[syntax][1]
        quads = self.quads(None, None, None, graph)
        if syntax in _QUAD_SYNTAXES:
            ox.serialize(quads, out, fmt, prefixes=vocab.PREFIXES)
        else:
            ox.serialize(list(dict.fromkeys(q.triple for q in quads)), out, fmt,
                         prefixes=vocab.PREFIXES)

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run (every other method then raises StoreClosedError)."""
        return self._closed

    def close(self) -> None:
        """Close the connection; closing again does nothing (the endpoint keeps its data)."""
        if not self._closed:
            self._closed = True
            self._transport.close()


def _refuse_triple_terms(quads: Sequence[ox.Quad]) -> None:
    if holds_triple_terms(quads):
        raise CapabilityError("RDF 1.2 triple terms cannot go to a SPARQL 1.1 endpoint",
                              where="quads")


def _check_blank_node_scopes(tx: Transaction) -> None:
    """A blank node's label names one node within one data block only: one label in two adds
    that other operations part would make two nodes, where the embedded store makes one."""
    seen: set[str] = set()
    for kind, payload in transaction_blocks(tx):
        if kind == "add":
            labels = blank_labels(payload)
            shared = labels & seen
            if shared:
                raise CapabilityError(f"the blank node _:{min(shared)} is written by two adds "
                                      "that other operations part: SPARQL would make two "
                                      "nodes of it; add its quads together", where="transaction")
            seen |= labels


def _check_graph_names(quads: Sequence[ox.Quad]) -> None:
    _refuse_triple_terms(quads)
    blank = next((q for q in quads if isinstance(q.graph_name, ox.BlankNode)), None)
    if blank is not None:
        raise CapabilityError(f"SPARQL names a graph to write by IRI, not by the blank node "
                              f"{blank.graph_name}", where="add")


def _syntax(syntax: RdfSyntax | str) -> RdfSyntax:
    try:
        return RdfSyntax(syntax)
    except ValueError:
        raise ValidationError(f"no RDF syntax {syntax!r}; semrob writes "
                              f"{', '.join(s.value for s in RdfSyntax)}", where="syntax") from None


# Where a syntax error's message gives a position on the first line: Oxigraph's "at 1:45",
# Jena's "line 1, column 45" and "Line 1, column 45" (others give a line alone, or nothing).
_LINE_ONE_COLUMN = re.compile(r"(\bat 1:|\b[Ll]ine 1, column )(\d+)")


def _line_one_columns(message: str, shift: int) -> str:
    """An endpoint's message with its first-line columns counted from where the caller's
    text begins, not from the prefixes semrob declared before it on that line."""
    def back(match: re.Match) -> str:
        column = int(match.group(2))
        return match.group(1) + str(column - shift if column > shift else column)
    return _LINE_ONE_COLUMN.sub(back, message) if shift else message


def _first_line(body: bytes) -> str:
    text = body.decode("utf-8", "replace").strip()
    return text.splitlines()[0][:300] if text else ""


def _read_results(answer: Response, url: str) -> ox.QuerySolutions | ox.QueryBoolean:
    fmt = _RESULTS_READ.get(answer.media_type)
    if fmt is None:
        raise EndpointError(f"answered with {answer.media_type or 'no Content-Type'}, not "
                            "SPARQL results", where=url)
    try:
        return ox.parse_query_results(answer.body, fmt)
    except (SyntaxError, ValueError) as exc:
        raise EndpointError(f"its SPARQL results do not parse: {exc}", where=url) from exc


def _read_rdf(answer: Response, url: str) -> list[ox.Quad]:
    fmt = _RDF_READ.get(answer.media_type)
    if fmt is None:
        raise EndpointError(f"answered with {answer.media_type or 'no Content-Type'}, not RDF",
                            where=url)
    try:
        return list(ox.parse(answer.body, fmt))
    except (SyntaxError, ValueError) as exc:
        raise EndpointError(f"its RDF answer does not parse: {exc}", where=url) from exc
