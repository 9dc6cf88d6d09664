"""Seeded KnowRob-style ontologies of a chosen size, for benchmarks and property tests.

The shape copies knowrob.owl: a class DAG whose depth grows like log n (a random recursive
tree: each class hangs below a uniformly chosen earlier one, a tenth get a second parent),
labels and comments, existential restrictions as blank nodes, and typed individuals. Sizes are
chosen so the file holds ``n_triples`` within a few percent.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyoxigraph as ox

from semrob import vocab

NS = "http://semrob.org/synthetic/kb.owl#"


@dataclass(frozen=True)
class SyntheticOntology:
    """Where the ontology was written, and its class edges for checking answers."""

    path: Path
    triples: int
    classes: list[str]
    parents: list[list[int]]
    individuals: list[tuple[str, int]]


def generate(n_triples: int, out: Path, *, seed: int = 0,
             syntax: str = "rdfxml") -> SyntheticOntology:
    """Write an ontology of about ``n_triples`` triples to ``out`` and describe it."""
    rng = np.random.default_rng(seed)
    # ~5.1 triples per class (type, label, comment, 1.1 parents, a restriction in 4 of 16 lines
    # a quarter of the time) and 2 per individual.
    n_classes = max(8, n_triples // 10)
    n_individuals = max(4, n_triples // 4)
    nn = ox.NamedNode
    a, sub, label, comment = (nn(vocab.RDF_TYPE), nn(vocab.RDFS_SUBCLASS_OF),
                              nn(vocab.RDFS_LABEL), nn(vocab.RDFS + "comment"))
    owl_class, restriction = nn(vocab.OWL_CLASS), nn(vocab.OWL + "Restriction")
    on_property, some = nn(vocab.OWL + "onProperty"), nn(vocab.OWL + "someValuesFrom")
    part_of = nn(NS + "properPhysicalParts")
    classes = [f"{NS}C{i}" for i in range(n_classes)]
    nodes = [nn(c) for c in classes]
    parents: list[list[int]] = [[]]
    triples: list[ox.Triple] = [ox.Triple(nn(NS.rstrip("#")), a, nn(vocab.OWL_ONTOLOGY)),
                                ox.Triple(part_of, a, nn(vocab.OWL + "ObjectProperty"))]
    for i in range(n_classes):
        c = nodes[i]
        triples += [ox.Triple(c, a, owl_class), ox.Triple(c, label, ox.Literal(f"class {i}")),
                    ox.Triple(c, comment, ox.Literal(f"Synthetic class number {i}."))]
        if i == 0:
            continue
        first = int(rng.integers(0, i))
        ps = [first]
        if i > 2 and rng.random() < 0.1:
            second = int(rng.integers(0, i))
            if second != first:
                ps.append(second)
        parents.append(ps)
        triples += [ox.Triple(c, sub, nodes[p]) for p in ps]
        if rng.random() < 0.25:
            b = ox.BlankNode()
            triples += [ox.Triple(c, sub, b), ox.Triple(b, a, restriction),
                        ox.Triple(b, on_property, part_of),
                        ox.Triple(b, some, nodes[int(rng.integers(0, n_classes))])]
    individuals = []
    for j in range(n_individuals):
        cls = int(rng.integers(0, n_classes))
        ind = f"{NS}i{j}"
        individuals.append((ind, cls))
        triples += [ox.Triple(nn(ind), a, nodes[cls]), ox.Triple(nn(ind), label, ox.Literal(f"i{j}"))]
    fmt = {"rdfxml": ox.RdfFormat.RDF_XML, "turtle": ox.RdfFormat.TURTLE,
           "ntriples": ox.RdfFormat.N_TRIPLES}[syntax]
    out.parent.mkdir(parents=True, exist_ok=True)
    ox.serialize(triples, str(out), fmt, prefixes={"owl": vocab.OWL, "rdfs": vocab.RDFS, "": NS})
    return SyntheticOntology(out, len(triples), classes, parents, individuals)
