"""The embedded, on-disk store backend: pyoxigraph (RocksDB underneath).

DESIGN.md chose it for bulk-load speed and complete SPARQL 1.1. Loads and updates are
transactional in Oxigraph itself; ``transaction()`` gathers several operations into one commit.
"""

from __future__ import annotations

import errno

import io
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO

import pyoxigraph as ox

from semrob import vocab
from semrob.errors import (CapabilityError, KnowledgeBaseLockedError, ParseError, QueryError,
                           StoreClosedError, StoreCorruptError, StoreError, ValidationError)
from semrob.kb.sparql import (answer_format, check_answer_format, check_pattern, check_query,
                              graph_nodes, names_blank_nodes, names_its_dataset, ntriples_term,
                              transaction_update, unknown_prefix_hint)
from semrob.kb.store import (Capability, GraphName, QueryResult, RdfSyntax, ResultFormat, Term,
                             Transaction, quad_list, sparql_text)

RDF_FORMATS: dict[RdfSyntax, ox.RdfFormat] = {
    RdfSyntax.TURTLE: ox.RdfFormat.TURTLE,
    RdfSyntax.RDFXML: ox.RdfFormat.RDF_XML,
    RdfSyntax.NTRIPLES: ox.RdfFormat.N_TRIPLES,
    RdfSyntax.NQUADS: ox.RdfFormat.N_QUADS,
    RdfSyntax.TRIG: ox.RdfFormat.TRIG,
}
RESULT_FORMATS: dict[ResultFormat, ox.QueryResultsFormat] = {
    ResultFormat.JSON: ox.QueryResultsFormat.JSON,
    ResultFormat.XML: ox.QueryResultsFormat.XML,
    ResultFormat.CSV: ox.QueryResultsFormat.CSV,
    ResultFormat.TSV: ox.QueryResultsFormat.TSV,
}
_QUAD_SYNTAXES = {RdfSyntax.NQUADS, RdfSyntax.TRIG}

_WRITING = Capability.UPDATE | Capability.TRANSACTIONS | Capability.BULK_LOAD


class OxigraphStore:
    """A ``Store`` on a pyoxigraph database directory (or in memory when ``path`` is None)."""

    capabilities = (Capability.QUERY | Capability.UPDATE | Capability.NAMED_GRAPHS
                    | Capability.TRANSACTIONS | Capability.BULK_LOAD | Capability.PERSISTENT
                    | Capability.EXPORT)

    def __init__(self, path: Path | None = None, *, existing: bool = False,
                 read_only: bool = False) -> None:
        """Open (or create) the database at ``path``; ``existing``: refuse to create one;
        ``read_only``: open an existing one to read only (without UPDATE, TRANSACTIONS or
        BULK_LOAD), which other readers may do at the same time."""
        self.path = path
        if path is None:
            self.capabilities = self.capabilities & ~Capability.PERSISTENT
        if read_only:
            if path is None:
                raise CapabilityError("a store in memory cannot be opened read-only",
                                      where="store")
            existing = True
            self.capabilities = self.capabilities & ~_WRITING
        # RocksDB makes a new, empty database wherever it finds no CURRENT file, even beside
        # the files of an old one: a store that should exist is checked first, so that its
        # loss is reported and nothing is written over what is left of it.
        if existing and path is not None and not (path / "CURRENT").is_file():
            raise StoreCorruptError(
                "the triple store is damaged (its CURRENT file is missing); restore the "
                "knowledge base from a copy, or create a new one", where=str(path))
        try:
            if read_only:
                self._database = ox.Store.read_only(str(path))
            else:
                self._database = ox.Store(str(path)) if path is not None else ox.Store()
        except OSError as exc:
            if "lock" in str(exc).lower():
                raise KnowledgeBaseLockedError(
                    "the store is open in another process", where=str(path)) from exc
            if isinstance(exc, FileNotFoundError):  # a file the database lists is gone
                raise _corrupt(exc, path) from exc
            raise StoreError(f"cannot open the store: {exc}", where=str(path)) from exc
        except RuntimeError as exc:  # RocksDB's "Corruption: ..." (a torn or overwritten file)
            raise _corrupt(exc, path) from exc
        self._prefixes = vocab.sparql_prefixes()

    @property
    def _store(self) -> ox.Store:
        if self._database is None:
            raise StoreClosedError("the store is closed; open it again to use it",
                                   where=str(self.path or "store in memory"))
        return self._database

    # --- reading -------------------------------------------------------------------------------
    def quads(self, subject: Term | None = None, predicate: ox.NamedNode | None = None,
              obj: Term | None = None, graph: GraphName | None = None) -> Iterator[ox.Quad]:
        """Quads matching a pattern (``None`` matches anything)."""
        check_pattern(subject=subject, predicate=predicate, object=obj, graph=graph)
        return self._store.quads_for_pattern(subject, predicate, obj, graph)

    def __len__(self) -> int:
        return len(self._store)

    def graphs(self) -> list[ox.NamedNode | ox.BlankNode]:
        """The named graphs present."""
        return list(self._store.named_graphs())

    def _run_query(self, sparql: str, union: bool, default_graphs: Sequence[str] | None = None,
                   named_graphs: Sequence[str] | None = None):
        dataset = {}
        if union and names_its_dataset(sparql):
            union = False  # FROM names the default graph; the union would overrule it
        if default_graphs is not None or named_graphs is not None:
            dataset = {"default_graph": graph_nodes(default_graphs, "default-graph-uri"),
                       "named_graphs": graph_nodes(named_graphs, "named-graph-uri")}
            union = False
        try:
            return self._store.query(sparql, prefixes=self._prefixes,
                                     use_default_graph_as_union=union, **dataset)
        except SyntaxError as exc:
            raise QueryError(f"SPARQL syntax error: {self._syntax(sparql, exc)}",
                             where="query") from exc
        except (ValueError, OSError, RuntimeError) as exc:
            raise QueryError(f"SPARQL evaluation failed: {exc}", where="query") from exc

    def _syntax(self, sparql: str, exc: SyntaxError) -> str:
        """oxigraph's message, or for an undeclared prefix the prefix by name (Oxigraph reports
        one as a list of the characters it expected, or, in a subject, as a keyword it
        expected instead)."""
        return unknown_prefix_hint(sparql, self._prefixes) or str(exc)

    def query(self, sparql: str, *, union: bool = True) -> QueryResult:
        """Evaluate a SPARQL 1.1 query and materialise its answer."""
        check_query(sparql)
        answer = self._run_query(sparql, union)
        if isinstance(answer, ox.QueryBoolean):
            return QueryResult(kind="ask", boolean=bool(answer))
        if isinstance(answer, ox.QuerySolutions):
            names = tuple(v.value for v in answer.variables)
            try:
                rows = tuple(tuple(sol[i] for i in range(len(names))) for sol in answer)
            except (ValueError, OSError, RuntimeError) as exc:
                raise QueryError(f"SPARQL evaluation failed: {exc}", where="query") from exc
            return QueryResult(kind="select", variables=names, rows=rows)
        try:
            return QueryResult(kind="graph", triples=tuple(answer))
        except (ValueError, OSError, RuntimeError) as exc:
            raise QueryError(f"SPARQL evaluation failed: {exc}", where="query") from exc

    def query_serialized(self, sparql: str, fmt: ResultFormat | RdfSyntax, *,
                         union: bool = True, default_graphs: Sequence[str] | None = None,
                         named_graphs: Sequence[str] | None = None) -> bytes:
        """Evaluate a query and serialise the answer (results formats, or RDF for graphs);
        ``default_graphs``/``named_graphs`` name the dataset (the one not given is empty)."""
        fmt = answer_format(fmt)
        check_query(sparql)
        answer = self._run_query(sparql, union, default_graphs, named_graphs)
        graph = isinstance(answer, ox.QueryTriples)
        check_answer_format(graph, fmt)
        try:
            if graph:
                return answer.serialize(format=RDF_FORMATS[fmt])
            return answer.serialize(format=RESULT_FORMATS[fmt])
        except (ValueError, OSError, RuntimeError) as exc:
            raise QueryError(f"SPARQL evaluation failed: {exc}", where="query") from exc

    # --- writing -------------------------------------------------------------------------------
    def _check_writable(self) -> None:
        if not Capability.UPDATE & self.capabilities:
            raise CapabilityError("the store is open read-only: it cannot be written",
                                  where=str(self.path))

    def update(self, sparql: str) -> None:
        """Apply a SPARQL 1.1 update atomically."""
        self._check_writable()
        sparql_text(sparql, "update")
        try:
            self._store.update(sparql, prefixes=self._prefixes)
        except SyntaxError as exc:
            raise QueryError(f"SPARQL update syntax error: {self._syntax(sparql, exc)}",
                             where="update") from exc
        except (ValueError, OSError, RuntimeError) as exc:
            raise QueryError(f"SPARQL update failed: {exc}", where="update") from exc

    def add(self, quads: Iterable[ox.Quad]) -> None:
        """Add quads in one transaction."""
        self._check_writable()
        if isinstance(quads, (str, bytes, ox.Quad)):
            quad_list(quads, "add")  # one quad, or text: names what it is
        try:
            self._store.extend(quads)
        except TypeError as exc:  # Oxigraph checks every item before it commits any
            if isinstance(quads, list):
                quad_list(quads, "add")  # names the item
            raise ValidationError(f"expects pyoxigraph Quads: {exc}", where="add") from None
        except OSError as exc:
            raise StoreError(f"adding quads failed: {exc}", where=str(self.path)) from exc

    def bulk_extend(self, quads: Iterable[ox.Quad]) -> None:
        """Add many quads fast, outside a single transaction (callers validate first)."""
        self._check_writable()
        try:
            self._store.bulk_extend(quads)
        except OSError as exc:
            raise StoreError(f"bulk insertion failed: {exc}", where=str(self.path)) from exc

    def remove(self, quads: Iterable[ox.Quad]) -> None:
        """Remove quads in one transaction."""
        self._check_writable()
        quads = quad_list(quads, "remove")
        with self.transaction() as tx:
            tx.remove(quads)

    def load(self, source: Path | bytes, syntax: RdfSyntax, *, graph: ox.NamedNode,
             base_iri: str | None = None, bulk: bool = False) -> None:
        """Parse a document into one named graph; atomic unless ``bulk`` (faster, for staging)."""
        self._check_writable()
        check_pattern(graph=graph)
        where = str(source) if isinstance(source, Path) else "input"
        kwargs = {"format": _rdf_format(syntax), "base_iri": base_iri, "to_graph": graph}
        if isinstance(source, Path):
            kwargs["path"] = str(source)
        else:
            kwargs["input"] = source
        try:
            (self._store.bulk_load if bulk else self._store.load)(**kwargs)
        except SyntaxError as exc:
            raise ParseError(f"malformed {syntax.value}: {exc}", where=where) from exc
        except (ValueError, OSError) as exc:
            raise ParseError(f"cannot load {syntax.value}: {exc}", where=where) from exc

    @contextmanager
    def transaction(self) -> Iterator[Transaction]:
        """Gather adds, removes and updates; commit them together when the block ends cleanly."""
        self._check_writable()
        tx = Transaction()
        yield tx
        if not tx.empty:
            self._commit(tx)

    def _commit(self, tx: Transaction) -> None:
        if all(kind == "add" for kind, _ in tx.operations):
            self.add(tx.quads("add"))
            return
        if not names_blank_nodes(tx.quads("add") + tx.quads("remove")):
            # One SPARQL update, operations in the order queued: Oxigraph applies it atomically.
            update = transaction_update(tx)
            if update:
                self.update(update)
            return
        # SPARQL data blocks cannot name existing blank nodes, and Oxigraph's update parser
        # takes no RDF 1.2 triple terms: apply step by step, undoing the quad changes made so
        # far if a later step fails (a dropped graph's quads too; an update's text cannot be).
        undo: list[tuple[str, list[ox.Quad]]] = []
        try:
            for kind, payload in tx.operations:
                if kind == "update":
                    self.update(payload)
                elif kind == "drop":
                    present = list(self._store.quads_for_pattern(None, None, None, payload))
                    self.update(f"DROP SILENT GRAPH {ntriples_term(payload)}")
                    undo.append(("add", present))
                elif kind == "add":
                    fresh = [q for q in payload if q not in self._store]
                    self.add(fresh)
                    undo.append(("remove", fresh))
                else:
                    present = [q for q in payload if q in self._store]
                    for q in present:
                        self._store.remove(q)
                    undo.append(("add", present))
        except Exception:
            for kind, quads in reversed(undo):
                if kind == "add":
                    self._store.extend(quads)
                else:
                    for q in quads:
                        self._store.remove(q)
            raise

    # --- export --------------------------------------------------------------------------------
    def export(self, out: IO[bytes], syntax: RdfSyntax, *, graph: GraphName | None = None) -> None:
        """Serialise one graph, or all graphs (quads syntaxes) / their union as triples."""
        fmt = _rdf_format(syntax)
        syntax = RdfSyntax(syntax)
        check_pattern(graph=graph)
        try:
            if graph is not None and syntax in _QUAD_SYNTAXES:
                # A quads syntax names the graph: the quads of that one graph, with its name.
                ox.serialize(self._store.quads_for_pattern(None, None, None, graph), out, fmt,
                             prefixes=vocab.PREFIXES)
            elif graph is not None:
                self._store.dump(out, fmt, from_graph=graph, prefixes=vocab.PREFIXES)
            elif syntax in _QUAD_SYNTAXES:
                self._store.dump(out, fmt, prefixes=vocab.PREFIXES)
            else:
                ox.serialize(self._union_triples(), out, fmt, prefixes=vocab.PREFIXES)
        except BrokenPipeError:
            raise  # the reader went away (``| head``): not a store failure
        except (ValueError, OSError) as exc:
            if getattr(exc, "errno", None) == errno.EPIPE:
                raise BrokenPipeError(errno.EPIPE, "broken pipe") from exc
            raise StoreError(f"export failed: {exc}", where=str(self.path)) from exc

    def _union_triples(self) -> Iterator[ox.Triple]:
        seen: set[ox.Triple] = set()
        single_graph = len(self.graphs()) <= 1
        for quad in self._store.quads_for_pattern(None, None, None, None):
            triple = quad.triple
            if single_graph:
                yield triple
            elif triple not in seen:
                seen.add(triple)
                yield triple

    def clear_graph(self, graph: ox.NamedNode) -> None:
        """Remove every quad of one named graph."""
        self._check_writable()
        check_pattern(graph=graph)
        if self._store.contains_named_graph(graph):
            self._store.remove_graph(graph)

    def flush(self) -> None:
        """Make sure every write is on disk."""
        if Capability.UPDATE & self.capabilities:
            self._store.flush()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run (every other method then raises StoreClosedError)."""
        return self._database is None

    def close(self) -> None:
        """Flush and release the database (RocksDB frees its lock when the object goes); closing
        again does nothing."""
        if self._database is not None:
            try:
                self.flush()
            except OSError:
                pass
            self._database = None


def _corrupt(exc: Exception, path: Path | None) -> StoreCorruptError:
    # Opening never repairs: RocksDB's repair drops what it cannot read, silently.
    return StoreCorruptError(f"the triple store is corrupt ({exc}); restore the knowledge base "
                             "from a copy, or create a new one", where=str(path))


def _rdf_format(syntax: RdfSyntax | str) -> ox.RdfFormat:
    """Oxigraph's format for an RDF syntax (or its name), or ValidationError naming them all."""
    try:
        return RDF_FORMATS[RdfSyntax(syntax)]
    except ValueError:
        raise ValidationError(f"no RDF syntax {syntax!r}; semrob writes "
                              f"{', '.join(s.value for s in RdfSyntax)}", where="syntax") from None


def serialize_triples(triples: Iterable[ox.Triple], syntax: RdfSyntax) -> bytes:
    """Serialise triples (a CONSTRUCT answer, say) in an RDF syntax."""
    buf = io.BytesIO()
    ox.serialize(triples, buf, _rdf_format(syntax), prefixes=vocab.PREFIXES)
    return buf.getvalue()
