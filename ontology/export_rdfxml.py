#!/usr/bin/env python3
"""Regenerate the RDF/XML exports (for Protégé) from the Turtle sources.

Reads semrob.ttl and semrob-knowrob.ttl next to this script and writes
semrob.owl and semrob-knowrob.owl beside them, using rdflib's pretty-xml
serializer (``Graph().parse(ttl).serialize(format="pretty-xml")``).
The .ttl files are the sources; the .owl files are committed exactly as this
script writes them.

To make the output byte-for-byte reproducible, the script (1) re-runs itself
with PYTHONHASHSEED=0, because rdflib orders namespace declarations by set
iteration; (2) gives blank nodes canonical labels (rdflib.compare); and
(3) feeds the triples to the serializer in sorted order. None of this changes
the graph. Uses only rdflib.

Usage: python export_rdfxml.py
"""
import os
import sys
import warnings
from pathlib import Path

if os.environ.get("PYTHONHASHSEED") != "0":
    os.environ["PYTHONHASHSEED"] = "0"
    os.execv(sys.executable, [sys.executable, os.path.abspath(__file__), *sys.argv[1:]])

from rdflib import Graph  # noqa: E402
from rdflib.compare import isomorphic, to_canonical_graph  # noqa: E402

HERE = Path(__file__).resolve().parent
PAIRS = [("semrob.ttl", "semrob.owl"), ("semrob-knowrob.ttl", "semrob-knowrob.owl")]


def export(ttl: Path, owl: Path) -> int:
    source = Graph().parse(ttl, format="turtle")
    ordered = Graph()
    for prefix, namespace in sorted(source.namespaces()):
        ordered.bind(prefix, namespace, override=True, replace=True)
    for triple in sorted(to_canonical_graph(source)):
        ordered.add(triple)
    with warnings.catch_warnings():
        # rdflib warns on every rdf:List it writes as parseType="Collection"
        warnings.simplefilter("ignore", UserWarning)
        ordered.serialize(destination=owl, format="pretty-xml", encoding="utf-8")
    if not isomorphic(source, Graph().parse(owl, format="xml")):
        raise SystemExit(f"{owl.name}: RDF/XML does not round-trip to {ttl.name}")
    return len(source)


def main() -> None:
    for ttl, owl in PAIRS:
        n = export(HERE / ttl, HERE / owl)
        print(f"{ttl} -> {owl} ({n} triples)")


if __name__ == "__main__":
    main()
