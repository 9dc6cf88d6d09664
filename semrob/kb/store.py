"""The ``Store`` protocol every triple-store backend implements, with declared capabilities.

Terms crossing this seam are pyoxigraph's term types (``NamedNode``, ``BlankNode``, ``Literal``,
``Quad``): light, immutable and spoken by every backend semrob has. A backend says what it can do
through ``capabilities`` (as rdflib's stores do), and callers check before they rely on it.
"""

from __future__ import annotations

import enum
import re
from collections.abc import Iterable, Iterator, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Protocol, runtime_checkable

from pyoxigraph import BlankNode, DefaultGraph, Literal, NamedNode, Quad, Triple

from semrob.errors import QueryError, ValidationError
from semrob.nesting import nesting_past

Term = NamedNode | BlankNode | Literal
GraphName = NamedNode | BlankNode | DefaultGraph


class Capability(enum.Flag):
    """What a backend offers; operations that need a missing one raise ``CapabilityError``."""

    QUERY = enum.auto()
    UPDATE = enum.auto()
    NAMED_GRAPHS = enum.auto()
    TRANSACTIONS = enum.auto()
    BULK_LOAD = enum.auto()
    PERSISTENT = enum.auto()
    EXPORT = enum.auto()


class ResultFormat(str, enum.Enum):
    """SPARQL result serialisations (for SELECT/ASK) and RDF ones (for CONSTRUCT/DESCRIBE)."""

    JSON = "json"
    XML = "xml"
    CSV = "csv"
    TSV = "tsv"


class RdfSyntax(str, enum.Enum):
    """RDF document syntaxes semrob reads and writes."""

    TURTLE = "turtle"
    RDFXML = "rdfxml"
    NTRIPLES = "ntriples"
    NQUADS = "nquads"
    TRIG = "trig"


@dataclass(frozen=True)
class QueryResult:
    """A materialised SPARQL answer: SELECT rows, an ASK boolean, or CONSTRUCT triples."""

    kind: str  # "select" | "ask" | "graph"
    variables: tuple[str, ...] = ()
    rows: tuple[tuple[Term | None, ...], ...] = ()
    boolean: bool | None = None
    triples: tuple[Triple, ...] = field(default=())

    def __len__(self) -> int:
        return len(self.rows) if self.kind == "select" else len(self.triples)

    def bindings(self) -> list[dict[str, Term]]:
        """Rows as dicts from variable name to term, unbound variables left out."""
        return [{v: t for v, t in zip(self.variables, row) if t is not None} for row in self.rows]


@runtime_checkable
class Store(Protocol):
    """A quad store: the only place that touches stored RDF data."""

    capabilities: Capability

    def add(self, quads: Iterable[Quad]) -> None:
        """Add quads atomically."""

    def remove(self, quads: Iterable[Quad]) -> None:
        """Remove quads atomically."""

    def quads(self, subject: Term | None = None, predicate: NamedNode | None = None,
              obj: Term | None = None, graph: GraphName | None = None) -> Iterator[Quad]:
        """Quads matching a pattern (``None`` matches anything; graph ``None`` means all)."""

    def query(self, sparql: str, *, union: bool = True) -> QueryResult:
        """Evaluate a SPARQL 1.1 query; ``union`` makes the default graph the union of all."""

    def query_serialized(self, sparql: str, fmt: ResultFormat | RdfSyntax, *,
                         union: bool = True, default_graphs: Sequence[str] | None = None,
                         named_graphs: Sequence[str] | None = None) -> bytes:
        """Evaluate a query and serialise its answer in a standard result format; the
        dataset, when either is given, is the merge of ``default_graphs`` and the
        ``named_graphs`` (by IRI; the one not given is empty), as SPARQL's protocol has it."""

    def update(self, sparql: str) -> None:
        """Apply a SPARQL 1.1 update atomically."""

    def load(self, source: Path | bytes, syntax: RdfSyntax, *, graph: NamedNode,
             base_iri: str | None = None) -> None:
        """Parse a document into one named graph, atomically."""

    def export(self, out: IO[bytes], syntax: RdfSyntax, *, graph: GraphName | None = None) -> None:
        """Serialise one graph, or the union of all graphs as triples."""

    def graphs(self) -> list[NamedNode | BlankNode]:
        """The named graphs present."""

    def transaction(self) -> AbstractContextManager["Transaction"]:
        """A unit of work whose adds and removes apply all together or not at all."""

    def __len__(self) -> int: ...

    def close(self) -> None:
        """Release the store and any lock on it."""


class Transaction:
    """Adds, removes and updates in the order queued, applied together when the block ends."""

    def __init__(self) -> None:
        self.operations: list[tuple[str, list[Quad] | str | NamedNode]] = []

    def add(self, quads: Iterable[Quad]) -> None:
        """Queue quads to add."""
        self.operations.append(("add", quad_list(quads, "add")))

    def remove(self, quads: Iterable[Quad]) -> None:
        """Queue quads to remove."""
        self.operations.append(("remove", quad_list(quads, "remove")))

    def drop_graph(self, graph: NamedNode) -> None:
        """Queue the removal of every quad of one named graph (as SPARQL's DROP SILENT GRAPH,
        but undone with the rest should a later step fail)."""
        if type(graph) is not NamedNode:
            raise ValidationError(f"a graph to drop is a pyoxigraph NamedNode, not "
                                  f"{type(graph).__name__}", where="drop_graph")
        self.operations.append(("drop", graph))

    def update(self, sparql: str) -> None:
        """Queue a SPARQL update to run inside the same commit."""
        self.operations.append(("update", sparql_text(sparql, "update")))

    @property
    def empty(self) -> bool:
        """True when nothing was queued."""
        return not self.operations

    def quads(self, kind: str) -> list[Quad]:
        """Every quad queued for ``kind`` ("add" or "remove")."""
        return [q for k, payload in self.operations if k == kind for q in payload]


def quad_list(quads: Iterable[Quad], where: str) -> list[Quad]:
    """``quads`` as a list, or ValidationError naming the first item that is not a Quad."""
    if isinstance(quads, (str, bytes, Quad)):  # one quad, or text: not a collection of quads
        raise _not_quads(quads, where)
    try:
        quads = list(quads)
    except TypeError:
        raise _not_quads(quads, where) from None
    for i, q in enumerate(quads):
        if type(q) is not Quad:
            raise ValidationError(f"item {i} is a {type(q).__name__}, not a pyoxigraph Quad",
                                  where=where)
    return quads


def _not_quads(value: object, where: str) -> ValidationError:
    return ValidationError(f"expects an iterable of pyoxigraph Quads, not "
                           f"{type(value).__name__}", where=where)


# How deep brackets may nest in SPARQL text. Oxigraph's parser recurses on the stack, and a
# few thousand levels end the process without a word; no query written by hand comes close.
MAX_SPARQL_NESTING = 500
# IRIs, literals and comments, whose brackets are not the query's.
_NOT_BRACKETS = re.compile(r"<[^>\s]*>|\"(?:[^\"\\]|\\.)*\"|'(?:[^'\\]|\\.)*'|#[^\n]*")


def sparql_text(sparql: object, where: str) -> str:
    """``sparql`` itself when it is text and nests no deeper than the parser can take;
    ValidationError (not text) or QueryError (too deep) otherwise."""
    if not isinstance(sparql, str):
        raise ValidationError(f"SPARQL is text, not {type(sparql).__name__}", where=where)
    deepest = nesting_past(sparql, MAX_SPARQL_NESTING, _NOT_BRACKETS)
    if deepest is not None:
        raise QueryError(f"brackets nest {deepest} deep; at most {MAX_SPARQL_NESTING} "
                         "are taken", where=where)
    return sparql
