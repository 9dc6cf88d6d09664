"""Which of the reasoner's conclusions a removal takes back.

``graph:inferred`` holds what HermiT concluded at the last ``semrob reason``: class subsumptions
and equivalences (the TBox's), and the types of individuals, with ``--property-values`` their
property assertions too (the ABox's). Taking a schema fact away (a class or property axiom, a
restriction, a declaration) can take any conclusion back, so it empties ``graph:inferred``.
Taking a fact about individuals away cannot change the class hierarchy (short of nominals,
it does not follow from individuals), but it can take conclusions about individuals back:
``bob eats cake1`` and the domain of ``eats`` gave bob the type Eater.

Which conclusions may depend on such a fact is bounded by the ABox's connections. Without
nominals (``owl:hasValue`` or ``owl:oneOf`` naming individuals), keys (``owl:hasKey``, which
join individuals through equal values) and the universal property, a conclusion about an
individual follows from the facts of the individuals connected to it through property
assertions alone (the locality ABox partitioning rests on: Wandelt and Möller, 2012). So the
conclusions about every individual connected to a removed fact, in the ABox as it was before
the removal, are taken back; a class used as a value (punning) is an individual there too.
With nominals, keys or the universal property, facts about individuals bear on classes too
({ann} ⊑ Eater follows from ``ann eats pie``), and every conclusion is taken back. That takes
back more than may be needed, never less: what still follows returns at the next
``semrob reason``, and until then the knowledge base only knows less.
"""

from __future__ import annotations

from collections.abc import Iterable

import pyoxigraph as ox

from semrob import vocab
from semrob.kb.store import Store

_INFERRED = ox.NamedNode(vocab.GRAPH_INFERRED)
_TYPE = ox.NamedNode(vocab.RDF_TYPE)
# The predicates of OWL's and RDFS's axioms and class expressions (RDF lists among them, which
# hold their operands); a triple with one is a schema fact.
SCHEMA_PREDICATES = frozenset(
    [vocab.RDFS + p for p in ("subClassOf", "subPropertyOf", "domain", "range")]
    + [vocab.RDF + p for p in ("first", "rest")]
    + [vocab.OWL + p for p in (
        "equivalentClass", "equivalentProperty", "inverseOf", "disjointWith",
        "propertyDisjointWith", "propertyChainAxiom", "hasKey", "disjointUnionOf", "members",
        "onProperty", "onProperties", "onClass", "onDataRange", "someValuesFrom",
        "allValuesFrom", "hasValue", "hasSelf", "cardinality", "minCardinality",
        "maxCardinality", "qualifiedCardinality", "minQualifiedCardinality",
        "maxQualifiedCardinality", "intersectionOf", "unionOf", "complementOf", "oneOf",
        "onDatatype", "withRestrictions", "datatypeComplementOf", "imports")])
# Typing a node with one of these declares a class, property or axiom, not an individual.
_INDIVIDUAL_TYPES = frozenset(vocab.OWL + t for t in (
    "NamedIndividual", "Thing", "AllDifferent", "NegativePropertyAssertion"))
_SCHEMA_NAMESPACES = (vocab.OWL, vocab.RDFS, vocab.RDF)
_NON_LOCAL = (ox.NamedNode(vocab.OWL + "hasKey"), ox.NamedNode(vocab.OWL + "topObjectProperty"),
              ox.NamedNode(vocab.OWL + "topDataProperty"))
_HAS_VALUE = ox.NamedNode(vocab.OWL + "hasValue")
_ONE_OF = ox.NamedNode(vocab.OWL + "oneOf")
_FIRST = ox.NamedNode(vocab.RDF + "first")


def is_schema_fact(quad: ox.Quad) -> bool:
    """Whether a quad states part of an axiom, class expression or declaration (the TBox and
    the properties' axioms) rather than a fact about individuals."""
    p = quad.predicate.value
    if p in SCHEMA_PREDICATES:
        return True
    if p == vocab.RDF_TYPE and isinstance(quad.object, ox.NamedNode):
        cls = quad.object.value
        return cls.startswith(_SCHEMA_NAMESPACES) and cls not in _INDIVIDUAL_TYPES
    return False


def taken_back(store: Store, removed: Iterable[ox.Quad]) -> list[ox.Quad]:
    """The quads of ``graph:inferred`` that may no longer follow once ``removed`` (facts
    about individuals, no schema facts) goes; ``removed`` is read only when there are
    inferences at all."""
    if next(iter(store.quads(None, None, None, _INFERRED)), None) is None:
        return []
    removed = [q for q in removed if q.graph_name != _INFERRED]
    if not removed:
        return []
    if _non_local(store):
        return list(store.quads(None, None, None, _INFERRED))
    reached = _connected(store, {t for q in removed for t in (q.subject, q.object)
                                 if isinstance(t, (ox.NamedNode, ox.BlankNode))})
    return [q for node in reached for q in store.quads(node, None, None, _INFERRED)
            if not is_schema_fact(q)]


def _connected(store: Store, start: set) -> set:
    """The nodes connected to ``start`` through property assertions outside graph:inferred
    (a class used as a value among them; its axioms and typings connect nothing)."""
    reached, todo = set(start), list(start)
    while todo:
        node = todo.pop()
        for q in (*store.quads(node, None, None, None), *store.quads(None, None, node, None)):
            if q.graph_name == _INFERRED or q.predicate == _TYPE or is_schema_fact(q):
                continue
            other = q.object if q.subject == node else q.subject
            if other not in reached and isinstance(other, (ox.NamedNode, ox.BlankNode)):
                reached.add(other)
                todo.append(other)
    return reached


def _non_local(store: Store) -> bool:
    """Whether a class axiom names individuals, a key joins them, or the universal property
    appears (a value of a data property, as KnowRob's ``hasValue 120``, names no
    individual)."""
    if any(not isinstance(q.object, ox.Literal) for q in store.quads(None, _HAS_VALUE, None, None)):
        return True
    for q in store.quads(None, _ONE_OF, None, None):
        first = next(iter(store.quads(q.object, _FIRST, None, None)), None)
        if first is not None and not isinstance(first.object, ox.Literal):
            return True
    return any(q.graph_name != _INFERRED and q.predicate != _TYPE
               for term in _NON_LOCAL
               for q in (*store.quads(None, term, None, None),
                         *store.quads(term, None, None, None),
                         *store.quads(None, None, term, None)))
