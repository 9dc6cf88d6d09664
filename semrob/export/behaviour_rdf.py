"""What the behaviour-grounded learners found, as RDF for the knowledge base (method §4).

Recognised objects become individuals typed with the ontology class aligned with their
recognised category, with the recogniser's confidence; learned orderings become
``semrob:heavierThan`` / ``semrob:tallerThan`` relations. Every quad goes into the model's own
named graph, so replacing a model replaces exactly what it said.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping

import pyoxigraph as ox

from semrob import vocab
from semrob.errors import UnknownTermError

ORDERING_PROPERTIES = {"weight": vocab.HEAVIER_THAN, "height": vocab.TALLER_THAN}


def object_iri(name: str) -> str:
    """The IRI of a CY101 object individual."""
    return vocab.expand(f"cy101:{name}")  # refuses names that cannot be an IRI


def category_quads(recognised: Iterable[tuple[str, str, float]], class_of: Mapping[str, str],
                   graph: str) -> Iterator[ox.Quad]:
    """(object, category, confidence) → the object typed with its category's class."""
    g = ox.NamedNode(vocab.expand(graph))
    rdf_type = ox.NamedNode(vocab.RDF_TYPE)
    for name, category, confidence in recognised:
        if category not in class_of:
            raise UnknownTermError(f"category {category!r} is aligned with no ontology class "
                                   "(semrob:cy101Category)", where=name)
        node = ox.NamedNode(object_iri(name))
        yield ox.Quad(node, rdf_type, ox.NamedNode(vocab.OWL_NAMED_INDIVIDUAL), g)
        yield ox.Quad(node, rdf_type, ox.NamedNode(class_of[category]), g)
        yield ox.Quad(node, ox.NamedNode(vocab.RDFS_LABEL), ox.Literal(name), g)
        yield ox.Quad(node, ox.NamedNode(vocab.RECOGNITION_CONFIDENCE),
                      ox.Literal(repr(float(confidence)),
                                 datatype=ox.NamedNode(vocab.XSD + "double")), g)
        yield ox.Quad(node, ox.NamedNode(vocab.RECOGNISED_BY), g, g)


def ordering_quads(relations: Iterable[tuple[str, str]], prop: str, graph: str
                   ) -> Iterator[ox.Quad]:
    """(a, b) pairs, a having more of ``prop`` (weight or height) → heavierThan / tallerThan."""
    if prop not in ORDERING_PROPERTIES:
        raise UnknownTermError(f"no ordering property for {prop!r}; known: "
                               + ", ".join(ORDERING_PROPERTIES), where="ordering")
    g = ox.NamedNode(vocab.expand(graph))
    p = ox.NamedNode(ORDERING_PROPERTIES[prop])
    for a, b in relations:
        yield ox.Quad(ox.NamedNode(object_iri(a)), p, ox.NamedNode(object_iri(b)), g)
