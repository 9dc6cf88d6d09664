"""The knowledge base: an ontology store with its taxonomy, Prolog view and reasoner.

A ``KnowledgeBase`` owns one store (the on-disk pyoxigraph backend by default), keeps the
taxonomy in step with every write it makes, hands the Prolog engine the same closure as indexed
facts, and runs the OWL reasoner into the ``inferred`` graph. Storage and reasoning stay apart,
as in KnowRob 2: this class only wires them together.
"""

from __future__ import annotations

import dataclasses
import fcntl
import itertools
import json
import os
import re
from collections.abc import Callable, Iterable, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np
import pyoxigraph as ox

from semrob import vocab
from semrob.errors import (CapabilityError, KnowledgeBaseLockedError, KnowledgeBasePathError,
                           StoreClosedError, StoreError, UnknownTermError, ValidationError)
from semrob.kb.catalog import Catalog
from semrob.kb.inferences import SCHEMA_PREDICATES, is_schema_fact, taken_back
from semrob.kb.loading import Document, LoadReport, load_report, plan_load, write_documents
from semrob.kb.oxigraph_store import OxigraphStore
from semrob.kb.sparql import is_update
from semrob.kb.properties import PropertyHierarchy
from semrob.kb.store import (Capability, QueryResult, RdfSyntax, ResultFormat, Store, quad_list,
                             sparql_text)
from semrob.kb.taxonomy import Taxonomy, taxonomy_triples
from semrob.kb.transport import DEFAULT_TIMEOUT

if TYPE_CHECKING:  # for annotations only: the methods import these when called
    from semrob.kb.reasoner import ReasonerReport
    from semrob.prolog.engine import Answers, PrologEngine

MARKER = "semrob-kb.json"
GENERATION_FILE = "generation"
CACHE_DIR = "cache"
FORMAT_VERSION = 1
LOCK_FILE = "lock"
# The shape of the Prolog fact module (2: kb_cover/2 added; 3: kb_subproperty/2 added, empty
# tables declared); a cached .qlf of another is rebuilt.
PROLOG_FACTS_VERSION = 3
PROLOG_FACT_ARITIES = {"kb_subclass": 2, "kb_cover": 2, "kb_subproperty": 2, "kb_type": 2,
                       "kb_triple": 3, "kb_prefix": 2}
STORE_DIR = "store"
_DROP_INFERRED = f"DROP SILENT GRAPH <{vocab.GRAPH_INFERRED}>"
_INFERRED = ox.NamedNode(vocab.GRAPH_INFERRED)
# SPARQL update operations that can take triples away (a word in an IRI or a literal can match
# too: then the inferred graph is emptied without need, never kept without reason).
_MAY_REMOVE = re.compile(r"\b(DELETE|DROP|CLEAR|MOVE|COPY)\b", re.IGNORECASE)


_SERIALS = itertools.count()


class KnowledgeBase:
    """Triples, taxonomy, Prolog and reasoner over one store."""

    def __init__(self, store: Store, *, path: Path | None = None, lock: IO | None = None) -> None:
        if not isinstance(store, Store):
            raise CapabilityError(f"a {type(store).__name__} is no Store: it lacks methods of "
                                  "the protocol (semrob.kb.store.Store)", where="store")
        self.store = store
        self.path = path
        self._lock = lock
        self._taxonomy: Taxonomy | None = None
        self._changes = 0  # writes made through this object, for the Prolog facts' freshness
        # Which knowledge base the engine's facts are of: not id(self), which a new object
        # takes over once an old one is freed (its facts were then taken for the new one's).
        self._serial = next(_SERIALS)
        self._saved_tag: str | None = None  # the generation the taxonomy cache on disk is of
        self._generation, self._last_generation = self._read_generation()
        # Derived indexes of other parts (name → [index, generation tag its cache was saved at]).
        self._derived: dict[str, list] = {}
        self._dirty = False  # the generation file says "dirty" (writes made, not yet closed)
        self._closed = False

    @property
    def read_only(self) -> bool:
        """Opened to read only (its store lacks UPDATE): other readers may have it open too, so
        the caches it writes are written under the cache lock (:meth:`_writing_caches`)."""
        return not Capability.UPDATE & self.store.capabilities

    # --- opening -------------------------------------------------------------------------------
    @classmethod
    def open(cls, path: Path | str, *, create: bool = False,
             read_only: bool = False) -> "KnowledgeBase":
        """Open the on-disk knowledge base at ``path`` (creating it when ``create``).

        One process at a time may open it to write; any number may open it ``read_only`` at
        once, while none writes. Writing to one opened read-only raises CapabilityError.
        """
        path = Path(path)
        if read_only and create:
            raise CapabilityError("a knowledge base opened read-only cannot be created",
                                  where=str(path))
        if path.exists() and not path.is_dir():
            raise KnowledgeBasePathError("is a file, not a knowledge-base directory", where=str(path))
        marker = path / MARKER
        if not marker.is_file():
            if not create:
                raise KnowledgeBasePathError(
                    "no knowledge base here (create one with `semrob init`)", where=str(path))
            if path.exists() and any(path.iterdir()):
                raise KnowledgeBasePathError(
                    "directory is not empty and holds no semrob knowledge base", where=str(path))
        if not read_only:
            try:
                path.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise KnowledgeBasePathError(f"cannot create: {exc.strerror}",
                                             where=str(path)) from exc
        lock = _acquire_lock(path, shared=read_only)
        try:
            created = not marker.is_file()
            if created:
                (path / GENERATION_FILE).write_text("clean 0\n")
                marker.write_text(json.dumps({"format": "semrob-kb", "version": FORMAT_VERSION}) + "\n")
            else:
                _check_marker(marker)
                # Its caches would answer for triples that are gone, and a new, empty store
                # would hide the loss: a base without its store is refused.
                store_dir = path / STORE_DIR
                if not store_dir.is_dir() or not any(store_dir.iterdir()):
                    raise KnowledgeBasePathError(
                        f"its triple store ({STORE_DIR}/) is missing or empty; restore it, or "
                        "create a new knowledge base", where=str(path))
            store = OxigraphStore(path / STORE_DIR, existing=not created, read_only=read_only)
        except BaseException:
            lock.close()
            raise
        return cls(store, path=path, lock=lock)

    @classmethod
    def connect(cls, query_url: str, update_url: str | None = None, *,
                union_default_graph: bool | None = None,
                timeout: float = DEFAULT_TIMEOUT) -> "KnowledgeBase":
        """A knowledge base on a remote SPARQL 1.1 endpoint (``update_url`` None: read only).

        The taxonomy and the Prolog facts are computed from the endpoint on first use and kept
        in this process only; writes made by others after that are seen once :meth:`refresh`
        is called (or it is opened again). See :class:`semrob.kb.sparql_store.SparqlEndpointStore`.
        """
        from semrob.kb.sparql_store import SparqlEndpointStore
        return cls(SparqlEndpointStore(query_url, update_url,
                                       union_default_graph=union_default_graph,
                                       timeout=timeout))

    @classmethod
    def in_memory(cls) -> "KnowledgeBase":
        """A throw-away knowledge base in memory (tests, quick experiments)."""
        return cls(OxigraphStore(None))

    def close(self) -> None:
        """Save the taxonomy and derived indexes if they moved on, flush, release the lock;
        closing again does nothing (after the first, every use raises StoreClosedError)."""
        if self._closed:
            return
        self._closed = True
        with self._writing_caches() as may:
            if may:
                self._save_taxonomy()
                self._save_derived()
        self.store.close()
        self._mark_clean()
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def _check_open(self) -> None:
        # What the knowledge base holds in memory (the taxonomy, the indexes) is closed too.
        if self._closed:
            raise StoreClosedError("the knowledge base is closed; open it again to use it",
                                   where=str(self.path or "knowledge base in memory"))

    def __enter__(self) -> "KnowledgeBase":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- generations: what derived data (the taxonomy cache) was computed from ----------------
    # The file holds "clean N" while no session has written since it was closed, and "dirty" from
    # a session's first write to its close, so a crash (mid-write on the bulk path, which is not
    # one transaction, or anywhere after a write) can never pass an old cache off as current.
    def _read_generation(self) -> tuple[int | None, int]:
        """(current generation or None when unknown, highest number ever used)."""
        if self.path is None:
            return 0, 0
        try:
            state, number = (self.path / GENERATION_FILE).read_text().split()
            return (int(number) if state == "clean" else None), int(number)
        except (OSError, ValueError):
            return None, 0

    def _write_generation(self, state: str, number: int) -> None:
        if self.path is not None:
            tmp = self.path / (GENERATION_FILE + ".part")
            tmp.write_text(f"{state} {number}\n")
            tmp.replace(self.path / GENERATION_FILE)

    @contextmanager
    def _writing_caches(self):
        """Whether this process may write the caches now: always when it opened the base to
        write (no one else has it open); opened read-only, when it holds the cache lock, which
        one reader at a time takes (the others then keep what they computed to themselves)."""
        if not self.read_only or self.path is None:  # in memory or remote: no cache files
            yield True
            return
        try:
            (self.path / CACHE_DIR).mkdir(exist_ok=True)
            lock = (self.path / CACHE_DIR / LOCK_FILE).open("a")
        except OSError:  # a base on a file system this process may only read
            yield False
            return
        try:
            fcntl.flock(lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            yield False
            return
        try:
            yield True
        finally:
            lock.close()

    @contextmanager
    def _writing(self):
        """Number one write with a generation never used before.

        The file says "dirty" from the first write of a session until :meth:`close` writes
        "clean" with the last generation: a crash in between leaves it dirty, so no cache is
        ever taken for current, while a session of many small writes (task saves) touches the
        file once, not twice a write.
        """
        self._check_open()  # before the generation file, which is no longer this process's
        if self.read_only:
            raise CapabilityError("the knowledge base is open read-only: it cannot be written",
                                  where=str(self.path))
        self._last_generation += 1
        if not self._dirty:
            self._write_generation("dirty", self._last_generation)
            self._dirty = True
        yield
        self._generation = self._last_generation

    def _mark_clean(self) -> None:
        if self._dirty and self._generation is not None:
            self._write_generation("clean", self._generation)
            self._dirty = False

    def _taxonomy_cache(self) -> Path | None:
        return None if self.path is None else self.path / CACHE_DIR / "taxonomy.npz"

    # --- changes -------------------------------------------------------------------------------
    def _changed(self, added: Sequence[ox.Quad] | None = None,
                 removed: Sequence[ox.Quad] = ()) -> None:
        """Keep the taxonomy and the derived indexes in step with one committed write.

        ``added`` None means a write they cannot follow quad by quad (a SPARQL update): they
        are dropped and rebuilt on next use. Removed quads that hold no class or subclass
        facts (a task's individuals) are followed in place too.
        """
        self._changes += 1
        if added is None:
            self._derived.clear()
            self._retire_taxonomy()
            return
        for entry in self._derived.values():
            entry[0].changed(self, removed, added)
        if self._taxonomy is None:
            return
        if removed:
            edges, classes, types = taxonomy_triples(removed)
            if edges or classes:
                self._retire_taxonomy()
                return
            still = {(q.subject.value, q.object.value) for q in added
                     if q.predicate.value == vocab.RDF_TYPE}
            self._taxonomy.remove_instances(
                [t for t in types if t not in still and not self._typed_elsewhere(*t)])
        self._taxonomy.add_quads(added)

    def refresh(self) -> None:
        """Forget what was computed from the store (the taxonomy, the Prolog facts, other
        parts' indexes), so that the next use reads it again: for an endpoint others write to."""
        self._check_open()
        self._changed(None)

    def _retire_taxonomy(self) -> None:
        # Rebuilt on next use; whoever compiled something from the old one can tell it is stale.
        if self._taxonomy is not None:
            self._taxonomy.retired_ = True
        self._taxonomy = None

    def _typed_elsewhere(self, individual: str, cls: str) -> bool:
        return next(iter(self.store.quads(ox.NamedNode(individual), ox.NamedNode(vocab.RDF_TYPE),
                                          ox.NamedNode(cls), None)), None) is not None

    # --- derived indexes of other parts ----------------------------------------------------------
    def derived(self, name: str, kind: type) -> Any:
        """The index ``kind`` (a :class:`~semrob.kb.derived.DerivedIndex`) of this knowledge base:
        from its cache when current, else built; kept up to date from then on."""
        self._check_open()
        entry = self._derived.get(name)
        if entry is not None:
            return entry[0]
        tag = f"facts {PROLOG_FACTS_VERSION}, generation {self._generation}"
        cache = self._derived_cache(name)
        index = saved = None
        if cache is not None and self._generation is not None:
            index = kind.load(cache, tag=tag)
            saved = tag if index is not None else None
        if index is None:
            index = kind.build(self)
        self._derived[name] = [index, saved]
        return index

    def _derived_cache(self, name: str) -> Path | None:
        return None if self.path is None else self.path / CACHE_DIR / f"{name}.index"

    def _save_derived(self) -> None:
        if self._generation is None:
            return
        tag = f"facts {PROLOG_FACTS_VERSION}, generation {self._generation}"
        for name, entry in self._derived.items():
            cache = self._derived_cache(name)
            if cache is not None and entry[1] != tag:
                cache.parent.mkdir(exist_ok=True)
                entry[0].save(cache, tag=tag)
                entry[1] = tag

    def load(self, paths: Iterable[Path | str], *, catalog: Path | str | Catalog | None = None,
             graph: str = vocab.GRAPH_ASSERTED, replace: bool = False,
             progress: Callable[[int, int], None] | None = None) -> LoadReport:
        """Load ontology files and their imports; all or nothing (one path, or several).

        ``replace``: make ``graph`` hold exactly what the files and their imports say, so that
        an edited file loaded again takes the place of its earlier version there (without it,
        its triples join the old ones). Imports that other graphs hold are not read again.
        """
        if isinstance(paths, (str, Path)):  # one file, not the characters of its name
            paths = [paths]
        if not isinstance(graph, str):
            raise ValidationError(f"a graph is named by its IRI as text, not a "
                                  f"{type(graph).__name__}", where="graph")
        graph = vocab.expand(graph)
        if replace and graph == vocab.GRAPH_ASSERTED:
            raise ValidationError("graph:asserted holds semrob's ontology (and KnowRob's), "
                                  "which replacing it would take away: load what you replace "
                                  "into a graph of its own (--graph NAME)", where="--replace")
        if catalog is not None and not isinstance(catalog, Catalog):
            catalog = Catalog.from_file(catalog)
        known = self.ontologies(outside=graph) if replace else self.ontologies()
        documents = plan_load([Path(p) for p in paths], catalog=catalog, graph=graph,
                              known_ontologies=known)
        if replace:
            return self._replace_with(documents, graph, progress)
        changed = self._changed_versions(documents, graph)
        total = sum(len(d.quads) for d in documents)
        done = 0

        def step(n: int) -> None:
            nonlocal done
            done += n
            if progress:
                progress(done, total)

        with self._writing():
            report = write_documents(self.store, documents, graph=graph, progress=step)
        self._changed([q for d in documents for q in d.quads])
        return dataclasses.replace(report, changed=changed)

    def _changed_versions(self, documents: list[Document], graph: str) -> tuple[str, ...]:
        """The ontologies ``graph`` holds already whose documents say something it lacks."""
        held = {q.subject.value for q in self.store.quads(
            None, ox.NamedNode(vocab.RDF_TYPE), ox.NamedNode(vocab.OWL_ONTOLOGY),
            ox.NamedNode(graph))}
        return tuple(doc.ontology_iri for doc in documents if doc.ontology_iri in held
                     and any(next(iter(self.store.quads(q.subject, q.predicate, q.object,
                                                        q.graph_name)), None) is None
                             for q in doc.quads))

    def _replace_with(self, documents: list[Document], graph: str,
                      progress: Callable[[int, int], None] | None) -> LoadReport:
        quads = [q for d in documents for q in d.quads]
        for doc in documents:
            other = next((q.graph_name for q in doc.quads if q.graph_name.value != graph), None)
            if other is not None:
                raise ValidationError(f"the file puts triples in graph {other} of its own, and "
                                      f"replacing fills one graph, <{graph}>", where=str(doc.path))
        self.replace_graph(graph, quads)
        if progress:
            progress(len(quads), len(quads))
        return load_report(documents, graph)

    def load_semrob_ontology(self) -> LoadReport:
        """Load semrob's own ontology and its KnowRob alignment."""
        from semrob.resources import catalog_file, ontology_files
        return self.load(ontology_files(), catalog=catalog_file())

    def add(self, quads: Iterable[ox.Quad]) -> None:
        """Add quads in one transaction."""
        quads = quad_list(quads, "add")
        with self._writing():
            self.store.add(quads)
        self._changed(quads)

    def remove(self, quads: Iterable[ox.Quad]) -> None:
        """Remove quads in one transaction."""
        self.apply(quads, [])

    def update(self, sparql: str) -> None:
        """Apply a SPARQL 1.1 update atomically.

        One that may take something away (DELETE, DROP, CLEAR, MOVE, COPY) empties the
        ``inferred`` graph too, in the same request: which of its conclusions still follow
        is not known until :meth:`reason` runs again (see :attr:`has_inferences`).
        """
        with self._writing(), self.store.transaction() as tx:
            tx.update(sparql)
            if _MAY_REMOVE.search(sparql):
                tx.update(_DROP_INFERRED)
        self._changed(None)

    def clear_graph(self, graph: str) -> None:
        """Empty one named graph; the ``inferred`` one too if it held schema facts, else the
        conclusions about the individuals its facts bear on."""
        iri = vocab.expand(graph)
        with self._writing(), self.store.transaction() as tx:
            if self._holds_schema_facts(iri):
                tx.drop_graph(_INFERRED)
            else:
                self._take_back(tx, self.store.quads(None, None, None, ox.NamedNode(iri)))
            tx.drop_graph(ox.NamedNode(iri))
        self._changed(None)

    # Inferred triples follow from what was asserted when `reason` ran. Adding never takes a
    # conclusion back (OWL is monotonic); taking away a schema fact (a class or property axiom,
    # a restriction, a declaration) can, so a write that does empties the inferred graph in
    # the same transaction, and `reason` fills it again. Taking away facts about individuals
    # (the task store does at every edit) leaves the class hierarchy, which cannot depend on
    # them without nominals, and takes back the conclusions about the individuals they bear
    # on (semrob.kb.inferences).
    def _take_back(self, tx, removed: Iterable[ox.Quad]) -> list[ox.Quad]:
        stale = taken_back(self.store, removed)
        if stale:
            tx.remove(stale)
        return stale

    def _removes_schema_facts(self, quads: Sequence[ox.Quad]) -> bool:
        return any(is_schema_fact(q) for q in quads if q.graph_name != _INFERRED)

    def _holds_schema_facts(self, graph_iri: str) -> bool:
        if graph_iri == vocab.GRAPH_INFERRED:
            return False
        graph = ox.NamedNode(graph_iri)
        if any(next(iter(self.store.quads(None, ox.NamedNode(p), None, graph)), None)
               for p in SCHEMA_PREDICATES):
            return True
        return any(is_schema_fact(q) for q in self.store.quads(
            None, ox.NamedNode(vocab.RDF_TYPE), None, graph))

    @property
    def has_inferences(self) -> bool:
        """Whether the ``inferred`` graph holds the reasoner's conclusions: none before
        :meth:`reason` runs, nor after a write that took class axioms away emptied it."""
        return next(iter(self.store.quads(None, None, None,
                                          ox.NamedNode(vocab.GRAPH_INFERRED))), None) is not None

    def replace_graph(self, graph: str, quads: Iterable[ox.Quad]) -> None:
        """Make one named graph hold exactly ``quads`` (given in that graph), in one transaction."""
        iri = vocab.expand(graph)
        quads = quad_list(quads, "replace_graph")
        stray = next((q for q in quads if str(q.graph_name.value) != iri), None)
        if stray is not None:
            raise ValidationError(f"quad is in graph {stray.graph_name}, not <{iri}>",
                                  where=str(stray.subject))
        with self._writing(), self.store.transaction() as tx:
            if self._holds_schema_facts(iri):
                tx.drop_graph(_INFERRED)
            else:
                kept = set(quads)
                self._take_back(tx, (q for q in self.store.quads(None, None, None,
                                                                 ox.NamedNode(iri))
                                     if q not in kept))
            tx.drop_graph(ox.NamedNode(iri))
            tx.add(quads)
        self._changed(None)

    def apply(self, remove: Iterable[ox.Quad], add: Iterable[ox.Quad]) -> None:
        """Remove some quads and add others in one transaction (all or nothing)."""
        remove, add = quad_list(remove, "remove"), quad_list(add, "add")
        stale: list[ox.Quad] = []
        with self._writing(), self.store.transaction() as tx:
            if self._removes_schema_facts(remove):
                tx.drop_graph(_INFERRED)
            else:
                stale = self._take_back(tx, remove)
            tx.remove(remove)
            tx.add(add)
        self._changed(add, remove + stale)

    # --- asking --------------------------------------------------------------------------------
    def query(self, sparql: str) -> QueryResult:
        """Evaluate a SPARQL query (the default graph is the union of all graphs)."""
        return self.store.query(sparql)

    def query_serialized(self, sparql: str, fmt: ResultFormat | RdfSyntax, *,
                         default_graphs: Sequence[str] | None = None,
                         named_graphs: Sequence[str] | None = None) -> bytes:
        """Evaluate a SPARQL query and serialise its answer (over the union of every graph,
        or over the dataset ``default_graphs`` and ``named_graphs`` name)."""
        return self.store.query_serialized(sparql, fmt, default_graphs=default_graphs,
                                           named_graphs=named_graphs)

    def sparql(self, text: str) -> QueryResult | None:
        """Run a query or an update, whichever the text is (an update answers None)."""
        if is_update(sparql_text(text, "sparql")):
            self.update(text)
            return None
        return self.query(text)

    def annotated(self, prop: str) -> dict[str, list[str]]:
        """Literal value → the IRIs that carry it for one (annotation) property, sorted."""
        iri = vocab.expand(prop)
        out: dict[str, list[str]] = {}
        for row in self.store.query(
                f"SELECT DISTINCT ?s ?v WHERE {{ ?s <{iri}> ?v FILTER(isIRI(?s) && isLiteral(?v)) }}"
        ).bindings():
            out.setdefault(row["v"].value, []).append(row["s"].value)
        return {k: sorted(v) for k, v in sorted(out.items())}

    def ontologies(self, *, outside: str | None = None) -> list[str]:
        """IRIs of the ontologies loaded (``outside``: declared in some other graph than it)."""
        owl_ontology = ox.NamedNode(vocab.OWL_ONTOLOGY)
        return sorted({q.subject.value for q in self.store.quads(
            None, ox.NamedNode(vocab.RDF_TYPE), owl_ontology, None)
            if isinstance(q.subject, ox.NamedNode) and q.graph_name.value != outside})

    def __len__(self) -> int:
        return len(self.store)

    @property
    def taxonomy(self) -> Taxonomy:
        """The class closure, computed on first use and kept up to date."""
        self._check_open()
        if self._taxonomy is None:
            cache = self._taxonomy_cache()
            tag = f"facts {PROLOG_FACTS_VERSION}, generation {self._generation}"
            if cache is not None and self._generation is not None:
                self._taxonomy = Taxonomy.load(cache, tag=tag)
                self._saved_tag = tag if self._taxonomy is not None else None
            if self._taxonomy is None:
                self._taxonomy = Taxonomy.from_store(self.store)
                self._save_taxonomy()
        return self._taxonomy

    def _save_taxonomy(self) -> None:
        cache = self._taxonomy_cache()
        if cache is None or self._taxonomy is None or self._generation is None:
            return
        tag = f"facts {PROLOG_FACTS_VERSION}, generation {self._generation}"
        if self._saved_tag != tag:
            cache.parent.mkdir(exist_ok=True)
            self._taxonomy.save(cache, tag=tag)
            self._saved_tag = tag

    def subsumes(self, sub: str, sup: str) -> bool:
        """True when class ``sub`` is ``sup`` or below it (names may be prefixed)."""
        return self.taxonomy.subsumes(vocab.expand(sub), vocab.expand(sup))

    def subsumes_pairs(self, pairs: Iterable[tuple[str, str]]) -> np.ndarray:
        """The batch form over (sub, super) name pairs."""
        pairs = list(pairs)
        odd = next((p for p in pairs if isinstance(p, str) or len(p) != 2), None)
        if odd is not None:
            raise ValidationError(f"{odd!r} is not a (sub, super) pair of names",
                                  where="subsumes_pairs")
        tax = self.taxonomy
        subs = tax.ids(vocab.expand(s) for s, _ in pairs)
        sups = tax.ids(vocab.expand(p) for _, p in pairs)
        return tax.subsumes_batch(subs, sups)

    @property
    def properties(self) -> PropertyHierarchy:
        """The property closure (rdfs:subPropertyOf, equivalences both ways), kept up to date."""
        return self.derived("properties", PropertyHierarchy)

    def subproperty(self, sub: str, sup: str) -> bool:
        """True when property ``sub`` is ``sup`` or a sub-property of it (names may be prefixed)."""
        return self.properties.subsumes(vocab.expand(sub), vocab.expand(sup))

    def require_class(self, name: str, *, kind_of: str | None = None) -> str:
        """The IRI of a class the taxonomy knows, or ``UnknownTermError``.

        With ``kind_of`` the class must also be subsumed by that one (``ValidationError``), as
        an activity must be a kind of semrob:Action.
        """
        iri = vocab.expand(name)
        if iri not in self.taxonomy:
            raise UnknownTermError(f"no class {vocab.compact(iri)} in the knowledge base",
                                   where=name)
        if kind_of is not None and not self.taxonomy.subsumes(iri, vocab.expand(kind_of)):
            raise ValidationError(f"{vocab.compact(iri)} is not a kind of "
                                  f"{vocab.compact(vocab.expand(kind_of))}", where=name)
        return iri

    def ancestors(self, name: str) -> list[str]:
        """Named superclasses of a class."""
        return self.taxonomy.ancestors(self.require_class(name))

    def descendants(self, name: str, *, include_self: bool = False) -> list[str]:
        """Named subclasses of a class."""
        return self.taxonomy.descendants(self.require_class(name), strict=not include_self)

    def instances(self, name: str) -> list[str]:
        """Individuals of a class, its subclasses included."""
        return self.taxonomy.instances(self.require_class(name))

    # --- Prolog --------------------------------------------------------------------------------
    @property
    def prolog(self) -> PrologEngine:
        """The process's Prolog engine, with semrob's rules and this knowledge base's facts."""
        self._check_open()
        from semrob.prolog.engine import get_engine
        from semrob.resources import rules_dir

        engine = get_engine()
        # One SWI-Prolog per process: the fact module is rewritten whenever another knowledge
        # base, or this one after a change, asks next.
        owner = (self._serial, self._changes)
        if engine.tags.get("semrob_kb") != owner:
            self._load_prolog_facts(engine)
            engine.tags["semrob_kb"] = owner
        if "rules" not in engine.tags:
            report = engine.consult(rules_dir() / "semrob.pl")
            if not report.ok:
                raise StoreError(f"rules library failed to load: {report.errors[0].message}",
                                 where=report.path)
            engine.tags["rules"] = True
        return engine

    def _load_prolog_facts(self, engine) -> None:
        # On disk the facts are kept compiled (.qlf) under the generation they were made from:
        # a later process loads them in a fraction of a second instead of rebuilding them.
        header = "Facts of a semrob knowledge base, written by semrob; regenerated on change."
        if self.path is None or self._generation is None:
            engine.load_facts("semrob_kb", prolog_facts(self), header=header,
                              arities=PROLOG_FACT_ARITIES)
            return
        source = self.path / CACHE_DIR / "prolog-facts.pl"
        compiled, tag_file = source.with_suffix(".qlf"), source.with_suffix(".tag")
        tag = f"facts {PROLOG_FACTS_VERSION}, generation {self._generation}"
        if compiled.is_file() and tag_file.is_file() and tag_file.read_text() == tag:
            if engine.load_compiled_facts("semrob_kb", compiled):
                return
        with self._writing_caches() as may:
            if not may:
                engine.load_facts("semrob_kb", prolog_facts(self), header=header,
                                  arities=PROLOG_FACT_ARITIES)
                return
            source.parent.mkdir(exist_ok=True)
            tag_file.unlink(missing_ok=True)
            engine.load_facts("semrob_kb", prolog_facts(self), header=header, path=source,
                              compile=True, arities=PROLOG_FACT_ARITIES)
            tag_file.write_text(tag)
            source.unlink(missing_ok=True)  # the .qlf is what later processes load

    def write_prolog_facts(self, out: IO[str]) -> None:
        """Write this knowledge base's facts as the ``semrob_kb`` Prolog module (the closure,
        typings and triples semrob's Prolog reads), for a plain swipl beside exported rules."""
        from semrob.prolog.engine import write_fact_module

        header = (f"Facts of the semrob knowledge base {self.path or '(in memory)'}, written by "
                  "`semrob export`.\nLoad beside an exported rules module: "
                  "swipl -g \"use_module(facts), use_module(rules)\"")
        write_fact_module(out, "semrob_kb", prolog_facts(self), header=header,
                          arities=PROLOG_FACT_ARITIES)

    def ask(self, goal: str, *, limit: int = 100, time_limit: float | None = 10.0,
            safe: bool = False) -> Answers:
        """Solutions of a Prolog goal over this knowledge base, JSON-shaped."""
        return self.prolog.ask(goal, limit=limit, time_limit=time_limit, safe=safe)

    # --- export and reasoning ------------------------------------------------------------------
    def export(self, out: IO[bytes], syntax: RdfSyntax, *, graph: str | None = None) -> None:
        """Serialise one named graph, or every graph's triples together."""
        if graph is not None and vocab.expand(graph) not in {g.value for g in self.store.graphs()}:
            raise ValidationError("no such graph in the knowledge base", where=graph)
        self.store.export(out, syntax, graph=ox.NamedNode(vocab.expand(graph)) if graph else None)

    def reason(self, *, timeout: float = 300.0, memory_mb: int = 2000,
               property_values: bool = False) -> ReasonerReport:
        """Classify with HermiT and replace the ``inferred`` graph with what it infers
        (``property_values``: the property assertions between individuals too)."""
        from semrob.kb.reasoner import classify

        report = classify(self.store, self.taxonomy, timeout=timeout, memory_mb=memory_mb,
                          property_values=property_values)
        graph = ox.NamedNode(vocab.GRAPH_INFERRED)
        with self._writing(), self.store.transaction() as tx:
            tx.drop_graph(_INFERRED)
            tx.add(ox.Quad(t.subject, t.predicate, t.object, graph) for t in report.triples)
        self._changed(None)
        return report


def prolog_facts(kb: KnowledgeBase) -> dict[str, list[tuple[Any, ...]]]:
    """The knowledge base as Prolog fact rows: closure, covers, typings, triples, prefixes."""
    tax = kb.taxonomy
    triples = []
    for q in kb.store.quads(None, None, None, None):
        triples.append((_prolog_node(q.subject), q.predicate.value, _prolog_object(q.object)))
    return {
        "kb_subclass": list(tax.closure_pairs()),
        # How many kinds each class covers: the exported rules' fallback cost, a lookup here
        # instead of a count over the closure per candidate class.
        "kb_cover": list(tax.cover_pairs()),
        "kb_subproperty": kb.properties.closure_pairs(),
        "kb_type": list(tax.instance_pairs()),
        "kb_triple": list(dict.fromkeys(triples)),
        "kb_prefix": sorted(vocab.PREFIXES.items()),
    }


def _prolog_node(term) -> str:
    return term.value if isinstance(term, ox.NamedNode) else "_:" + term.value


def _prolog_object(term):
    from semrob.prolog.terms import compound

    if isinstance(term, ox.Literal):
        if term.language:
            return compound("literal", compound("lang", term.language, term.value))
        if term.datatype.value == vocab.XSD + "string":
            return compound("literal", term.value)
        return compound("literal", compound("type", term.datatype.value, term.value))
    if isinstance(term, ox.Triple):  # an RDF 1.2 triple term, as a compound triple(S, P, O)
        return compound("triple", _prolog_node(term.subject), term.predicate.value,
                        _prolog_object(term.object))
    return _prolog_node(term)


def _acquire_lock(path: Path, *, shared: bool = False) -> IO:
    """The knowledge base's lock: exclusive for the one process that writes (its number
    written in the file), shared among readers."""
    try:
        lock = (path / LOCK_FILE).open("r" if shared else "a+")
    except FileNotFoundError:  # a base of an older semrob, never opened to write since
        lock = (path / LOCK_FILE).open("a+")
    try:
        fcntl.flock(lock.fileno(), (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)
    except OSError:
        raise _locked(lock, path) from None
    if shared:
        return lock
    lock.seek(0)
    lock.truncate()
    lock.write(str(os.getpid()))
    lock.flush()
    return lock


def _locked(lock: IO, path: Path) -> KnowledgeBaseLockedError:
    """What holds the lock another process has: a writer (whose number the file holds), or
    readers only, when a shared lock can still be had. ``lock`` is closed."""
    try:
        fcntl.flock(lock.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
        readers = True
    except OSError:
        readers = False
    lock.seek(0)
    holder = lock.read().strip()
    lock.close()
    if readers:
        return KnowledgeBaseLockedError("is open in another process to read; it can be written "
                                        "once no process reads it", where=str(path))
    return KnowledgeBaseLockedError(
        f"is locked by {f'process {holder}' if holder else 'another process'}, which writes to "
        "it: no other process may read or write it until that one ends", where=str(path))


def _check_marker(marker: Path) -> None:
    try:
        info = json.loads(marker.read_text())
    except (OSError, ValueError) as exc:
        raise KnowledgeBasePathError(f"unreadable marker: {exc}", where=str(marker)) from exc
    if not isinstance(info, dict):
        raise KnowledgeBasePathError("unreadable marker: not a JSON object", where=str(marker))
    if info.get("format") != "semrob-kb" or info.get("version") != FORMAT_VERSION:
        raise KnowledgeBasePathError(
            f"unsupported knowledge-base format {info!r} (this semrob reads version {FORMAT_VERSION})",
            where=str(marker))
