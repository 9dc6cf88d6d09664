"""The property hierarchy: the reflexive-transitive closure of rdfs:subPropertyOf.

DESIGN.md's taxonomy holds the class and the property closure. Properties are few (hundreds
where classes are tens of thousands), so this closure is plain sets, rebuilt whenever a write
touches a sub-property or equivalence axiom or a property declaration, and untouched by every
other write. ``owl:equivalentProperty`` counts as a sub-property edge both ways, so cycles are
allowed and share one set of ancestors.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import pyoxigraph as ox

from semrob import vocab
from semrob.kb.taxonomy import reachable

# Every class of properties RDF, RDFS and OWL 2 define: a property typed with any of them alone
# is declared.
PROPERTY_CLASSES = frozenset(
    [vocab.RDF + "Property", vocab.RDFS + "ContainerMembershipProperty"]
    + [vocab.OWL + c for c in ("ObjectProperty", "DatatypeProperty", "AnnotationProperty",
                               "OntologyProperty", "DeprecatedProperty", "TransitiveProperty",
                               "SymmetricProperty", "AsymmetricProperty", "ReflexiveProperty",
                               "IrreflexiveProperty", "FunctionalProperty",
                               "InverseFunctionalProperty")])
_EDGE_PREDICATES = (vocab.RDFS_SUBPROPERTY_OF, vocab.OWL + "equivalentProperty")


def _named(quad: ox.Quad) -> bool:
    return isinstance(quad.subject, ox.NamedNode) and isinstance(quad.object, ox.NamedNode)


def _relevant(quad: ox.Quad) -> bool:
    p = quad.predicate.value
    return p in _EDGE_PREDICATES or (p == vocab.RDF_TYPE and isinstance(quad.object, ox.NamedNode)
                                     and quad.object.value in PROPERTY_CLASSES)


class PropertyHierarchy:
    """Which properties are sub-properties of which; a derived index of the knowledge base."""

    def __init__(self, edges: Iterable[tuple[str, str]], properties: Iterable[str] = ()) -> None:
        self._close(edges, properties)

    def _close(self, edges: Iterable[tuple[str, str]], properties: Iterable[str]) -> None:
        self.edges_ = sorted(set(edges))
        self.properties_ = sorted(set(properties) | {p for e in self.edges_ for p in e})
        parents: dict[str, set[str]] = {p: set() for p in self.properties_}
        for sub, sup in self.edges_:
            parents[sub].add(sup)
        self._ancestors = {prop: frozenset(reachable(prop, parents)) for prop in self.properties_}

    # --- the DerivedIndex protocol ---------------------------------------------------------------
    @classmethod
    def build(cls, kb) -> "PropertyHierarchy":
        """The hierarchy read from every graph of ``kb``'s store."""
        return cls.from_quads(itertools.chain(
            *(kb.store.quads(None, ox.NamedNode(p), None, None) for p in _EDGE_PREDICATES),
            *(kb.store.quads(None, ox.NamedNode(vocab.RDF_TYPE), ox.NamedNode(c), None)
              for c in sorted(PROPERTY_CLASSES))))

    @classmethod
    def from_quads(cls, quads: Iterable[ox.Quad]) -> "PropertyHierarchy":
        """The hierarchy that sub-property, equivalence and declaration quads state."""
        edges, properties = [], []
        for q in quads:
            if not _named(q):
                continue
            p = q.predicate.value
            if p == vocab.RDFS_SUBPROPERTY_OF:
                edges.append((q.subject.value, q.object.value))
            elif p in _EDGE_PREDICATES:
                edges += [(q.subject.value, q.object.value), (q.object.value, q.subject.value)]
            elif p == vocab.RDF_TYPE and q.object.value in PROPERTY_CLASSES:
                properties.append(q.subject.value)
        return cls(edges, properties)

    @classmethod
    def load(cls, path: Path, *, tag: str) -> "PropertyHierarchy | None":
        """The cached hierarchy if ``path`` holds one made at ``tag``, else None."""
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(data, dict) or data.get("tag") != tag:
            return None
        return cls([tuple(e) for e in data["edges"]], data["properties"])

    def save(self, path: Path, *, tag: str) -> None:
        """Write the hierarchy to ``path`` atomically, marked with ``tag``."""
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps({"tag": tag, "edges": self.edges_,
                                   "properties": self.properties_}), encoding="utf-8")
        os.replace(tmp, path)

    def changed(self, kb, removed: Sequence[ox.Quad], added: Sequence[ox.Quad]) -> None:
        """Rebuild from the store when the write touched the hierarchy; else nothing to do."""
        if any(_relevant(q) for q in itertools.chain(removed, added)):
            fresh = self.build(kb)
            self._close(fresh.edges_, fresh.properties_)

    # --- queries -----------------------------------------------------------------------------
    def __contains__(self, iri: str) -> bool:
        return iri in self._ancestors

    def subsumes(self, sub: str, sup: str) -> bool:
        """True when property ``sub`` is ``sup`` or a sub-property of it (reflexive only for
        properties the hierarchy lists, as Prolog's subproperty_of/2)."""
        return sup in self._ancestors.get(sub, ())

    def ancestors(self, iri: str) -> list[str]:
        """The super-properties of a property, itself excluded."""
        return sorted(self._ancestors.get(iri, frozenset()) - {iri})

    def descendants(self, iri: str) -> list[str]:
        """The sub-properties of a property, itself excluded."""
        return sorted(p for p, above in self._ancestors.items() if iri in above and p != iri)

    def closure_pairs(self) -> list[tuple[str, str]]:
        """Every (sub, super) pair of the reflexive-transitive closure."""
        return [(p, q) for p in self.properties_ for q in sorted(self._ancestors[p])]
