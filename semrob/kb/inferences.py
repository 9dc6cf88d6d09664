"""Which of the reasoner's conclusions about individuals a removal takes back.

``graph:inferred`` holds what HermiT concluded at the last ``semrob reason``: class subsumptions
and equivalences (the TBox's), and the types of individuals, with ``--property-values`` their
property assertions too (the ABox's, every conclusion whose subject is no class or property). Taking a fact about individuals away cannot change the first kind
(short of nominals, the class hierarchy does not follow from individuals), but it can take the
second back: ``bob eats cake1`` and the domain of ``eats`` gave bob the type Eater.

Which conclusions may depend on a removed fact is bounded by the ABox's connections. Without
nominals (``owl:hasValue`` or ``owl:oneOf`` naming individuals) and the universal property, a
conclusion about an individual follows from the facts of the individuals connected to it
through property assertions alone (the locality ABox partitioning rests on: Wandelt and
Möller, 2012). So the conclusions about every individual connected to a removed fact, in the
ABox as it was before the removal, are taken back. With nominals, facts about individuals bear
on classes too ({ann} ⊑ Eater follows from ``ann eats pie``), and every conclusion is taken
back. That takes back more than may be needed, never less: what still follows returns at the
next ``semrob reason``, and until then the knowledge base only knows less.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import pyoxigraph as ox

from semrob import vocab
from semrob.kb.store import Store

_INFERRED = ox.NamedNode(vocab.GRAPH_INFERRED)
_TYPE = ox.NamedNode(vocab.RDF_TYPE)
# Declaring a node one of these makes it a class or property, which no fact connects through.
_SCHEMA_TYPES = frozenset(vocab.OWL + t for t in (
    "Class", "Restriction", "ObjectProperty", "DatatypeProperty", "AnnotationProperty",
    "TransitiveProperty", "SymmetricProperty", "FunctionalProperty", "InverseFunctionalProperty",
    "ReflexiveProperty", "IrreflexiveProperty", "AsymmetricProperty", "Ontology",
    "AllDisjointClasses", "AllDisjointProperties")) | {vocab.RDFS_CLASS, vocab.RDF + "Property"}
_SCHEMA_PREDICATES = frozenset([
    vocab.RDFS_SUBCLASS_OF, vocab.OWL_EQUIVALENT_CLASS, vocab.RDFS + "subPropertyOf",
    vocab.OWL + "equivalentProperty", vocab.OWL + "inverseOf", vocab.RDFS + "domain",
    vocab.RDFS + "range", vocab.OWL + "disjointWith", vocab.OWL + "propertyChainAxiom",
    vocab.OWL + "imports"])
_UNIVERSAL = ox.NamedNode(vocab.OWL + "topObjectProperty")
_HAS_VALUE = ox.NamedNode(vocab.OWL + "hasValue")
_ONE_OF = ox.NamedNode(vocab.OWL + "oneOf")
_FIRST = ox.NamedNode(vocab.RDF + "first")


def taken_back(store: Store, removed: Iterable[ox.Quad]) -> list[ox.Quad]:
    """The quads of ``graph:inferred`` that may no longer follow once ``removed`` goes, which
    holds no class axioms; ``removed`` is read only when there are inferences at all."""
    if next(iter(store.quads(None, None, None, _INFERRED)), None) is None:
        return []
    removed = [q for q in removed if q.graph_name != _INFERRED]
    if not removed:
        return []
    if _has_nominals(store):
        return list(store.quads(None, None, None, _INFERRED))
    conclusions = [q for q in store.quads(None, None, None, _INFERRED)
                   if not _is_schema(store, q.subject)]
    if not conclusions:
        return []
    reached = _connected(store, _individuals(store, removed))
    return [q for q in conclusions if q.subject in reached]


def _connected(store: Store, start: set) -> set:
    """The individuals connected to ``start`` through facts outside graph:inferred."""
    reached, todo = set(start), list(start)
    while todo:
        node = todo.pop()
        for q in (*store.quads(node, None, None, None), *store.quads(None, None, node, None)):
            if q.graph_name == _INFERRED or q.predicate.value in _SCHEMA_PREDICATES:
                continue
            if q.predicate == _TYPE:
                continue  # a type names a class, which connects no individuals
            other = q.object if q.subject == node else q.subject
            if other not in reached and _is_individual(store, other):
                reached.add(other)
                todo.append(other)
    return reached


def _individuals(store: Store, quads: Sequence[ox.Quad]) -> set:
    nodes = {t for q in quads for t in (q.subject, q.object)}
    return {n for n in nodes if _is_individual(store, n)}


def _is_individual(store: Store, node) -> bool:
    return isinstance(node, (ox.NamedNode, ox.BlankNode)) and not _is_schema(store, node)


def _is_schema(store: Store, node) -> bool:
    """Whether ``node`` is a class or a property: declared so, or in a schema axiom."""
    for q in store.quads(node, None, None, None):
        if q.graph_name == _INFERRED:
            continue
        if q.predicate.value in _SCHEMA_PREDICATES:
            return True
        if q.predicate == _TYPE and q.object.value in _SCHEMA_TYPES:
            return True
    return False


def _has_nominals(store: Store) -> bool:
    """Whether a class axiom names individuals, or the universal property appears (a value of
    a data property, as KnowRob's ``hasValue 120``, names no individual)."""
    if any(not isinstance(q.object, ox.Literal) for q in store.quads(None, _HAS_VALUE, None, None)):
        return True
    for q in store.quads(None, _ONE_OF, None, None):
        first = next(iter(store.quads(q.object, _FIRST, None, None)), None)
        if first is not None and not isinstance(first.object, ox.Literal):
            return True
    return any(q.graph_name != _INFERRED
               for q in (*store.quads(None, None, _UNIVERSAL, None),
                         *store.quads(_UNIVERSAL, None, None, None))
               if q.predicate != _TYPE)
