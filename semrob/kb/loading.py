"""Ontology loading: RDF/XML, Turtle, N-Triples, N-Quads, TriG and OWL/XML, with owl:imports
followed through XML catalogs.

Every document of a load (the files named and everything they import) is parsed and checked
before anything is written, so a malformed file, a missing import or an import cycle leaves the
knowledge base exactly as it was.
"""

from __future__ import annotations

import enum
import hashlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import pyoxigraph as ox

from semrob import vocab
from semrob.errors import ImportCycleError, OntologyImportError, ParseError, UnresolvableImportError
from semrob.kb.catalog import Catalog, local_file
from semrob.kb.oxigraph_store import RDF_FORMATS
from semrob.kb.store import Capability, RdfSyntax, Store

# Above this many quads a load goes through the bulk path (no single transaction, far faster);
# the documents were all parsed and checked first, so only an I/O failure can interrupt it.
BULK_THRESHOLD = 50_000
CATALOG_FILE = "catalog-v001.xml"


class DocumentSyntax(str, enum.Enum):
    """Every syntax a document may be read in."""

    TURTLE = "turtle"
    RDFXML = "rdfxml"
    NTRIPLES = "ntriples"
    NQUADS = "nquads"
    TRIG = "trig"
    OWLXML = "owlxml"


_EXTENSIONS = {".ttl": DocumentSyntax.TURTLE, ".nt": DocumentSyntax.NTRIPLES,
               ".nq": DocumentSyntax.NQUADS, ".trig": DocumentSyntax.TRIG,
               ".owx": DocumentSyntax.OWLXML}


@dataclass
class Document:
    """One parsed document of a load."""

    path: Path
    syntax: DocumentSyntax
    quads: list[ox.Quad]
    ontology_iri: str | None
    imports: list[str]
    resolved_imports: list[Path] = field(default_factory=list)


@dataclass(frozen=True)
class LoadReport:
    """What a load added: the documents in load order and the number of quads."""

    documents: tuple[Path, ...]
    ontologies: tuple[str, ...]
    quads: int
    graph: str
    # Every graph written: ``graph``, and the named graphs a TriG or N-Quads file gives its own.
    graphs: tuple[str, ...] = ()
    # Ontologies ``graph`` held already whose files now say something they did not: their
    # earlier triples stay beside the new ones (a load with ``replace`` takes them away).
    changed: tuple[str, ...] = ()


def detect_syntax(path: Path) -> DocumentSyntax:
    """The syntax of a document, from its extension and, for XML, its root element."""
    ext = path.suffix.lower()
    if ext in _EXTENSIONS:
        return _EXTENSIONS[ext]
    try:
        with path.open("rb") as fh:
            head = fh.read(4096).decode("utf-8", "replace")
    except OSError as exc:
        raise ParseError(f"cannot read: {exc.strerror}", where=str(path)) from exc
    # .owl files are RDF/XML, OWL/XML or, not rarely, Turtle: the first character tells.
    if head.lstrip("\ufeff \t\r\n").startswith("<"):
        return DocumentSyntax.OWLXML if _looks_like_owlxml(head) else DocumentSyntax.RDFXML
    return DocumentSyntax.TURTLE


def _looks_like_owlxml(head: str) -> bool:
    body = head.split("?>", 1)[-1] if head.lstrip().startswith("<?xml") else head
    for chunk in body.split("<")[1:]:
        if chunk.startswith(("!", "?")):
            continue
        name = chunk.split()[0].rstrip(">") if chunk.split() else ""
        return name.split(":")[-1] == "Ontology" and 'www.w3.org/2002/07/owl#"' in chunk
    return False


def parse_document(path: Path, graph: ox.NamedNode,
                   syntax: DocumentSyntax | None = None) -> Document:
    """Parse one document into quads of ``graph`` and read its ontology IRI and imports."""
    if path.is_dir():
        raise ParseError("is a directory, not an ontology file", where=str(path))
    if not path.is_file():
        raise ParseError("file not found", where=str(path))
    syntax = syntax or detect_syntax(path)
    blanks = _DocumentBlankNodes(path)
    if syntax is DocumentSyntax.OWLXML:
        quads = _parse_owlxml(path, graph, blanks)
    else:
        quads = _parse_rdf(path, RdfSyntax(syntax.value), graph, blanks)
    imports, ontology_iri = [], None
    for q in quads:
        p = q.predicate.value
        if p == vocab.OWL_IMPORTS and isinstance(q.object, ox.NamedNode):
            imports.append(q.object.value)
        elif (p == vocab.RDF_TYPE and q.object.value == vocab.OWL_ONTOLOGY
              and isinstance(q.subject, ox.NamedNode) and ontology_iri is None):
            ontology_iri = q.subject.value
    return Document(path, syntax, quads, ontology_iri, imports)


def _check_well_formed_xml(path: Path) -> None:
    # Oxigraph's RDF/XML reader accepts a document cut short (unclosed elements); expat,
    # with no handlers attached, checks well-formedness at C speed.
    import xml.parsers.expat

    parser = xml.parsers.expat.ParserCreate()
    try:
        with path.open("rb") as fh:
            parser.ParseFile(fh)
    except xml.parsers.expat.ExpatError as exc:
        raise ParseError(f"malformed XML: {exc}", where=f"{path}:{exc.lineno}") from exc


class _DocumentBlankNodes:
    """The blank nodes of one document, named after its content and their order of appearance.

    A parser keeps a label written in the file (``_:b0``, ``rdf:nodeID="genid1"``) and gives
    unlabelled nodes random ones. Kept as they are, two files that both say ``_:b0`` would
    share one node in the store, and every load of a file would add new copies of its
    restrictions and lists. Named from a digest of the file's location (its relative IRIs
    resolve against it) and bytes instead, the nodes of different documents never meet, and
    loading an unchanged file again adds nothing.
    """

    def __init__(self, path: Path) -> None:
        digest = hashlib.blake2b(path.resolve().as_uri().encode() + b"\0", digest_size=8)
        with path.open("rb") as fh:
            while chunk := fh.read(1 << 20):
                digest.update(chunk)
        self._prefix = f"b{digest.hexdigest()}n"
        self._nodes: dict[str, ox.BlankNode] = {}

    def __call__(self, label: str) -> ox.BlankNode:
        """The document's node for a label the parser gave."""
        node = self._nodes.get(label)
        if node is None:
            node = self._nodes[label] = ox.BlankNode(f"{self._prefix}{len(self._nodes)}")
        return node

    def term(self, term):
        """A subject, object or graph name with the document's nodes, inside triple terms too."""
        if type(term) is ox.BlankNode:
            return self(term.value)
        if type(term) is ox.Triple:
            return ox.Triple(self.term(term.subject), term.predicate, self.term(term.object))
        return term


def _parse_rdf(path: Path, syntax: RdfSyntax, graph: ox.NamedNode,
               blanks: _DocumentBlankNodes) -> list[ox.Quad]:
    if syntax is RdfSyntax.RDFXML:
        _check_well_formed_xml(path)
    try:
        parsed = ox.parse(path=str(path), format=RDF_FORMATS[syntax], base_iri=path.resolve().as_uri())
        named_graphs = syntax in (RdfSyntax.NQUADS, RdfSyntax.TRIG)
        quads = []
        named, literal, quad, rename = ox.NamedNode, ox.Literal, ox.Quad, blanks.term
        for q in parsed:
            subject, obj = q.subject, q.object
            if type(subject) is not named:
                subject = rename(subject)
            if type(obj) is not named and type(obj) is not literal:
                obj = rename(obj)
            name = graph
            if named_graphs and not isinstance(q.graph_name, ox.DefaultGraph):
                name = rename(q.graph_name)
            quads.append(quad(subject, q.predicate, obj, name))
        return quads
    except SyntaxError as exc:
        raise ParseError(f"malformed {syntax.value}: {exc}", where=str(path)) from exc
    except (ValueError, OSError, UnicodeDecodeError) as exc:
        raise ParseError(f"cannot parse {syntax.value}: {exc}", where=str(path)) from exc


def _parse_owlxml(path: Path, graph: ox.NamedNode,
                  blanks: _DocumentBlankNodes) -> list[ox.Quad]:
    # owlready2 ships the one maintained OWL/XML reader in Python; its callbacks give plain
    # strings, which we turn into pyoxigraph terms ourselves.
    from owlready2 import owlxml_2_ntriples
    from owlready2.base import OwlReadyOntologyParsingError

    quads: list[ox.Quad] = []
    counter = 0

    def node(text: str) -> ox.NamedNode | ox.BlankNode:
        if text.startswith("_"):
            return blanks(text)
        return ox.NamedNode(text)

    def new_blank() -> str:
        nonlocal counter
        counter += 1
        return f"_:b{counter}"

    def on_obj(s: str, p: str, o: str) -> None:
        quads.append(ox.Quad(node(s), ox.NamedNode(p), node(o), graph))

    def on_data(s: str, p: str, o: object, d: object) -> None:
        if isinstance(d, str) and d.startswith("@"):
            literal = ox.Literal(str(o), language=d[1:])
        elif isinstance(d, str) and d:
            literal = ox.Literal(str(o), datatype=ox.NamedNode(d))
        else:
            literal = ox.Literal(str(o))
        quads.append(ox.Quad(node(s), ox.NamedNode(p), literal, graph))

    try:
        with path.open("rb") as fh:
            owlxml_2_ntriples.parse(fh, on_obj, on_data, new_blank, default_base=path.as_uri())
    except (OwlReadyOntologyParsingError, ValueError) as exc:
        cause = exc.__cause__ or exc
        raise ParseError(f"malformed OWL/XML: {exc} ({cause})", where=str(path)) from exc
    return quads


class _Resolver:
    """Follows owl:imports depth first, mapping IRIs to files and catching cycles."""

    def __init__(self, catalog: Catalog | None, graph: ox.NamedNode,
                 known_ontologies: set[str]) -> None:
        self.catalog = catalog
        self.graph = graph
        self.in_kb = frozenset(known_ontologies)
        self.known = set(known_ontologies)
        self.documents: dict[Path, Document] = {}
        self.order: list[Document] = []

    def add_roots(self, paths: Iterable[Path]) -> None:
        roots = []
        for path in paths:
            key = path.resolve()
            if key not in self.documents:
                doc = parse_document(key, self.graph)
                self.documents[key] = doc
                roots.append(doc)
                if doc.ontology_iri:
                    self.known.add(doc.ontology_iri)
        for doc in roots:
            self._visit(doc, [])

    def _visit(self, doc: Document, chain: list[Path]) -> None:
        if doc in self.order:
            return
        chain = chain + [doc.path]
        catalog = self._catalog_for(doc.path)
        for iri in doc.imports:
            if iri in self.in_kb:
                # An import already loaded is not read again: under another name or from an
                # edited file its blank nodes (restrictions, lists) would be new copies.
                continue
            target = local_file(iri, catalog, doc.path)
            if target is None:
                if iri in self.known:
                    continue  # already in the knowledge base, or named in this load
                raise UnresolvableImportError(
                    f"cannot resolve owl:imports <{iri}>: no catalog entry maps it to a local file "
                    "(semrob never fetches ontologies from the network; pass --catalog)",
                    where=str(doc.path))
            target = target.resolve()
            if target in chain:
                cycle = " -> ".join(p.name for p in chain[chain.index(target):] + [target])
                raise ImportCycleError(f"import cycle: {cycle}", where=str(doc.path))
            if not target.is_file():
                raise OntologyImportError(
                    f"owl:imports <{iri}> maps to {target}, which does not exist", where=str(doc.path))
            child = self.documents.get(target)
            if child is None:
                child = parse_document(target, self.graph)
                self.documents[target] = child
            if child.ontology_iri in self.in_kb:
                continue  # imported by another name (package://...): the same ontology
            doc.resolved_imports.append(target)
            self._visit(child, chain)
        self.order.append(doc)

    def _catalog_for(self, path: Path) -> Catalog | None:
        # Protégé's convention: a catalog-v001.xml beside a document applies to its imports.
        beside = path.parent / CATALOG_FILE
        if beside.is_file():
            local = Catalog.from_file(beside)
            return self.catalog.merge(local) if self.catalog else local
        return self.catalog


def plan_load(paths: Iterable[Path], *, catalog: Catalog | None = None,
              graph: str = vocab.GRAPH_ASSERTED,
              known_ontologies: Iterable[str] = ()) -> list[Document]:
    """Parse the documents and their imports closure; imported documents come first."""
    resolver = _Resolver(catalog, ox.NamedNode(graph), set(known_ontologies))
    resolver.add_roots([Path(p) for p in paths])
    return resolver.order


def write_documents(store: Store, documents: list[Document], *, graph: str,
                    progress: Callable[[int], None] | None = None) -> LoadReport:
    """Write planned documents into the store: one transaction, or the bulk path when large."""
    total = sum(len(d.quads) for d in documents)

    def all_quads() -> Iterable[ox.Quad]:
        for doc in documents:
            step = 50_000
            for start in range(0, len(doc.quads), step):
                chunk = doc.quads[start:start + step]
                yield from chunk
                if progress:
                    progress(len(chunk))

    bulk_extend = getattr(store, "bulk_extend", None)
    if total > BULK_THRESHOLD and Capability.BULK_LOAD in store.capabilities and bulk_extend:
        bulk_extend(all_quads())
    else:
        store.add(list(all_quads()))
    return load_report(documents, graph)


def load_report(documents: list[Document], graph: str) -> LoadReport:
    """What loading ``documents`` into ``graph`` wrote."""
    graphs = {graph}
    for doc in documents:
        if doc.syntax in (DocumentSyntax.TRIG, DocumentSyntax.NQUADS):
            graphs.update(q.graph_name.value for q in doc.quads
                          if isinstance(q.graph_name, ox.NamedNode))
    return LoadReport(tuple(d.path for d in documents),
                      tuple(d.ontology_iri for d in documents if d.ontology_iri),
                      sum(len(d.quads) for d in documents), graph, tuple(sorted(graphs)))
