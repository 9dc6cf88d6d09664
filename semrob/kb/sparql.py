"""SPARQL text as the store backends read and write it: what a request is, and data blocks.

Both backends, the embedded one and the remote endpoint, build their SPARQL from here, so that
a quad is written the same way whichever store it goes to (DESIGN.md: the store is the only
place that builds SPARQL that touches data).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence

import pyoxigraph as ox

from semrob.errors import QueryError, ValidationError
from semrob.kb.store import GraphName, RdfSyntax, ResultFormat, Term, Transaction, sparql_text

# A SPARQL request is an update when its first keyword after the prologue is one of these.
_UPDATE_KEYWORDS = re.compile(
    r"^\s*(INSERT|DELETE|LOAD|CLEAR|CREATE|DROP|COPY|MOVE|ADD|WITH)\b", re.IGNORECASE)
_PROLOGUE = re.compile(r"^\s*(?:#[^\n]*\n|PREFIX\s+[^:\s]*:\s*<[^>]*>|BASE\s*<[^>]*>|\s+)",
                       re.IGNORECASE)
# IRIs, literals and comments, which may hold any word; then a dataset clause's keyword.
_STRIPPED = re.compile(r"<[^>\s]*>|\"(?:[^\"\\]|\\.)*\"|'(?:[^'\\]|\\.)*'|#[^\n]*")
_DATASET_CLAUSE = re.compile(r"(?<![\w:?$])FROM\b", re.IGNORECASE)
_QUERY_FORMS = re.compile(r"^\s*(SELECT|ASK|CONSTRUCT|DESCRIBE)\b", re.IGNORECASE)
# Not right after "<": that is an IRI the stripping above did not take whole (one with a
# space in it, which is malformed), whose scheme is no prefix.
_PREFIX_USE = re.compile(r"(?<![\w:?$<])([A-Za-z][\w.-]*)?:")
_PREFIX_DECLARATION = re.compile(r"(?i)\bPREFIX\s+([A-Za-z][\w.-]*)?:")


def after_prologue(sparql: str) -> str:
    """The text after the PREFIX and BASE declarations and comments that open it."""
    text = sparql
    while True:
        m = _PROLOGUE.match(text)
        if not m or not m.group(0):
            return text
        text = text[m.end():]


def is_update(sparql: str) -> bool:
    """True when the SPARQL text is an update rather than a query."""
    return bool(_UPDATE_KEYWORDS.match(after_prologue(sparql)))


def query_form(sparql: str) -> str | None:
    """The form of a SPARQL query ("select", "ask", "construct", "describe"), read from its
    first keyword after the prologue; None for an update or text that is neither."""
    m = _QUERY_FORMS.match(after_prologue(sparql))
    return m.group(1).lower() if m else None


def names_its_dataset(sparql: str) -> bool:
    """True when the query has a FROM or FROM NAMED clause (outside IRIs, strings, comments)."""
    return bool(_DATASET_CLAUSE.search(_STRIPPED.sub(" ", sparql)))


def undeclared_prefixes(sparql: str) -> list[str]:
    """The prefixes the text uses (outside IRIs, strings and comments) without declaring
    them, each once, in the order first used."""
    text = _STRIPPED.sub(" ", sparql)
    declared = set(_PREFIX_DECLARATION.findall(text))
    return list(dict.fromkeys(n for n in _PREFIX_USE.findall(text) if n not in declared))


def unknown_prefix_hint(sparql: str, known: Mapping[str, str]) -> str | None:
    """A message naming the first prefix the text uses that is neither declared nor known,
    or None: the endpoints' own messages for one do not name it."""
    name = next((n for n in undeclared_prefixes(sparql) if n not in known), None)
    if name is None:
        return None
    return (f"unknown prefix {name!r}: declare it (PREFIX {name}: <...>) or use one semrob "
            f"knows ({', '.join(sorted(known))})")


def ntriples_term(term: Term | GraphName) -> str:
    """A term as N-Triples writes it, which SPARQL data blocks read."""
    return str(term)  # pyoxigraph prints terms in N-Triples syntax


def quad_pattern(q: ox.Quad) -> str:
    """One quad as a SPARQL data block statement."""
    triple = f"{ntriples_term(q.subject)} {ntriples_term(q.predicate)} {ntriples_term(q.object)} ."
    if isinstance(q.graph_name, ox.DefaultGraph):
        return triple
    return f"GRAPH {ntriples_term(q.graph_name)} {{ {triple} }}"


def data_block(verb: str, quads: Iterable[ox.Quad]) -> str:
    """``INSERT DATA { ... }`` or ``DELETE DATA { ... }`` for the quads."""
    return f"{verb} {{ " + " ".join(map(quad_pattern, quads)) + " }"


def transaction_blocks(tx: Transaction) -> list[tuple[str, list[ox.Quad] | str]]:
    """A transaction's operations in the order queued, adds next to adds (and removes next to
    removes) joined into one data block: SPARQL scopes a blank node's label to its block."""
    blocks: list[tuple[str, list[ox.Quad] | str]] = []
    for kind, payload in tx.operations:
        if kind in ("add", "remove"):
            if not payload:
                continue
            if blocks and blocks[-1][0] == kind:
                blocks[-1] = (kind, blocks[-1][1] + payload)
                continue
            payload = list(payload)
        elif kind == "drop":
            payload = f"DROP SILENT GRAPH {ntriples_term(payload)}"
        blocks.append((kind, payload))
    return blocks


def transaction_update(tx: Transaction) -> str:
    """A transaction's operations, in the order queued, as one SPARQL update request (which
    a store applies atomically); empty when nothing is to be done."""
    parts = [data_block("INSERT DATA" if kind == "add" else "DELETE DATA", payload)
             if kind in ("add", "remove") else payload for kind, payload in transaction_blocks(tx)]
    return "\n;\n".join(parts)  # on lines of their own: a text's closing comment ends there


def blank_labels(quads: Iterable[ox.Quad]) -> set[str]:
    """The labels of the blank nodes the quads hold."""
    return {t.value for q in quads for t in (q.subject, q.object, q.graph_name)
            if isinstance(t, ox.BlankNode)}


def holds_triple_terms(quads: Iterable[ox.Quad]) -> bool:
    """True when a quad holds an RDF 1.2 triple term."""
    return any(isinstance(q.object, ox.Triple) for q in quads)


def names_blank_nodes(quads: Iterable[ox.Quad]) -> bool:
    """True when a quad holds a blank node or an RDF 1.2 triple term, which a SPARQL data
    block cannot name as a node already stored."""
    return any(isinstance(t, (ox.BlankNode, ox.Triple))
               for q in quads for t in (q.subject, q.object, q.graph_name))


_PATTERN_TERMS = {
    "subject": (ox.NamedNode, ox.BlankNode),
    "predicate": (ox.NamedNode,),
    "object": (ox.NamedNode, ox.BlankNode, ox.Literal, ox.Triple),
    "graph": (ox.NamedNode, ox.BlankNode, ox.DefaultGraph),
}


def check_pattern(**terms: object) -> None:
    """Each given term is None or of a pyoxigraph type its position takes, else ValidationError
    naming the position (a str is the usual slip: ``NamedNode(iri)`` makes a term of it)."""
    for position, term in terms.items():
        allowed = _PATTERN_TERMS[position]
        if term is not None and type(term) not in allowed:
            names = " or ".join(t.__name__ for t in allowed)
            hint = f" (wrap an IRI as NamedNode({term!r}))" if isinstance(term, str) else ""
            raise ValidationError(f"a {position} must be a pyoxigraph {names}, not "
                                  f"{type(term).__name__}{hint}", where=position)


def graph_nodes(iris: Sequence[str] | None, where: str) -> list[ox.NamedNode]:
    """Graph IRIs as terms, or ValidationError naming the first that is not an IRI."""
    nodes = []
    for iri in iris or ():
        try:
            nodes.append(ox.NamedNode(iri))
        except (TypeError, ValueError) as exc:
            raise ValidationError(f"not a graph IRI: {iri!r} ({exc})", where=where) from None
    return nodes


def answer_format(fmt: ResultFormat | RdfSyntax | str) -> ResultFormat | RdfSyntax:
    """The answer format named (a results format, or an RDF syntax for a graph), or
    ValidationError listing them."""
    if isinstance(fmt, (ResultFormat, RdfSyntax)):
        return fmt
    names = {f.value: f for f in (*ResultFormat, *RdfSyntax)}
    if fmt not in names:
        raise ValidationError(f"no answer format {fmt!r}; semrob writes "
                              f"{', '.join(names)}", where="format")
    return names[fmt]


def check_query(sparql: object) -> str:
    """``sparql`` when it is the text of a query; QueryError for an update."""
    if is_update(sparql_text(sparql, "query")):
        raise QueryError("this is a SPARQL update; use update()", where="query")
    return sparql


def check_answer_format(graph: bool, fmt: ResultFormat | RdfSyntax) -> None:
    """A graph answer (CONSTRUCT, DESCRIBE) needs an RDF syntax, solutions a results format."""
    if graph != isinstance(fmt, RdfSyntax):
        kind = ("a CONSTRUCT or DESCRIBE answer is RDF" if graph
                else "SELECT and ASK answers are results")
        raise QueryError(f"{kind}, not {fmt.value}", where="--format")
