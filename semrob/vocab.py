"""Every namespace, prefix and well-known term IRI semrob uses, in one registry.

``expand`` turns what a user types (a full IRI, ``prefix:local``, or a bare local name, which
means the semrob namespace) into a full IRI; ``compact`` goes the other way for display.
"""

from __future__ import annotations

import re

import pyoxigraph as ox

from semrob.errors import InvalidNameError, UnknownPrefixError

RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"
OWL = "http://www.w3.org/2002/07/owl#"
XSD = "http://www.w3.org/2001/XMLSchema#"
DCTERMS = "http://purl.org/dc/terms/"
SKOS = "http://www.w3.org/2004/02/skos/core#"
SEMROB = "http://semrob.org/ontology/semrob.owl#"
KNOWROB = "http://knowrob.org/kb/knowrob.owl#"
GRAPH = "http://semrob.org/graph/"
CY101 = "http://semrob.org/data/cy101#"
TASK = "http://semrob.org/task/"  # task individuals, one IRI space per saved version

SEMROB_ONTOLOGY = "http://semrob.org/ontology/semrob.owl"
SEMROB_ALIGNMENT = "http://semrob.org/ontology/semrob-knowrob.owl"

PREFIXES: dict[str, str] = {
    "rdf": RDF,
    "rdfs": RDFS,
    "owl": OWL,
    "xsd": XSD,
    "dcterms": DCTERMS,
    "skos": SKOS,
    "semrob": SEMROB,
    "knowrob": KNOWROB,
    "graph": GRAPH,
    "cy101": CY101,
    "task": TASK,
}

# Terms used by code (not by the ontology files, which spell them out themselves).
RDF_TYPE = RDF + "type"
RDFS_SUBCLASS_OF = RDFS + "subClassOf"
RDFS_SUBPROPERTY_OF = RDFS + "subPropertyOf"
RDFS_LABEL = RDFS + "label"
RDFS_CLASS = RDFS + "Class"
OWL_CLASS = OWL + "Class"
OWL_THING = OWL + "Thing"
OWL_NOTHING = OWL + "Nothing"
OWL_EQUIVALENT_CLASS = OWL + "equivalentClass"
OWL_IMPORTS = OWL + "imports"
OWL_ONTOLOGY = OWL + "Ontology"
OWL_DISJOINT_WITH = OWL + "disjointWith"
OWL_NAMED_INDIVIDUAL = OWL + "NamedIndividual"

SOMETHING = SEMROB + "Something"
ACTION = SEMROB + "Action"  # what every activity is a kind of
CY101_CATEGORY = SEMROB + "cy101Category"
HEAVIER_THAN = SEMROB + "heavierThan"
TALLER_THAN = SEMROB + "tallerThan"
RECOGNITION_CONFIDENCE = SEMROB + "recognitionConfidence"
RECOGNISED_BY = SEMROB + "recognisedBy"

# Named graphs of a knowledge base.
GRAPH_ASSERTED = GRAPH + "asserted"
GRAPH_INFERRED = GRAPH + "inferred"
GRAPH_MODEL = GRAPH + "model/"
GRAPH_TASK = GRAPH + "task/"


def model_graph(name: str) -> str:
    """The named graph holding one learned model."""
    return GRAPH_MODEL + _graph_local(name)


def task_graph(name: str) -> str:
    """Where a task's graphs live: version N of it is the named graph ``<this>/vN``."""
    return GRAPH_TASK + _graph_local(name)


# Characters RFC 3987 forbids anywhere in an IRI (plus whitespace and controls).
_FORBIDDEN = re.compile(r'[\x00-\x20<>"{}|^`\\\x7f]')
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.\-]*:")
_PREFIXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_.\-]*)?:(.*)$")


# In an IRI's path '[' and ']' may not stand, nor '%' but before two hex digits; '?' would
# begin a query.
_NOT_IN_PATH = re.compile(r"[\[\]?]|%(?![0-9A-Fa-f]{2})")


def _graph_local(name: str) -> str:
    if not name:
        raise InvalidNameError("an empty name cannot name a graph (give it a name)",
                               where="graph name")
    if _FORBIDDEN.search(name) or _NOT_IN_PATH.search(name) or "/" in name or "#" in name:
        raise InvalidNameError(f"{name!r} cannot name a graph (no spaces, '/', '#', '?', '[', "
                               "']', a '%' but before two hex digits, or <>\"{}|^`\\)",
                               where=name)
    try:  # the store's own test, for the rarer code points an IRI may not hold
        ox.NamedNode(GRAPH + name)
    except ValueError as exc:
        raise InvalidNameError(f"{name!r} cannot name a graph ({exc})", where=name) from None
    return name


# Schemes taken as absolute IRIs without angle brackets; anything else before a colon is a prefix,
# so that a typo such as ``knowrb:Bread`` is reported instead of silently becoming an IRI.
IRI_SCHEMES = frozenset({"http", "https", "urn", "file", "package", "mailto", "tag", "ftp", "data"})


def is_full_iri(text: str) -> bool:
    """True when ``text`` is an absolute IRI rather than a prefixed or bare name."""
    m = _SCHEME.match(text)
    if not m:
        return False
    scheme = m.group(0)[:-1].lower()
    return scheme in IRI_SCHEMES or text[m.end():].startswith("//")


def expand(name: str, prefixes: dict[str, str] | None = None) -> str:
    """Full IRI for a full IRI, ``<IRI>``, ``prefix:local`` or a bare local name (semrob's)."""
    table = PREFIXES if prefixes is None else prefixes
    if not isinstance(name, str):
        raise InvalidNameError(f"a name is text, not {type(name).__name__}", where=repr(name))
    text = name.strip()
    if text.startswith("<") and text.endswith(">"):
        text = text[1:-1]
        iri = text
    elif is_full_iri(text):
        iri = text
    else:
        m = _PREFIXED.match(text)
        if m:
            prefix = m.group(1) or ""
            if prefix not in table:
                raise UnknownPrefixError(
                    f"unknown prefix {prefix!r} in {name!r}; known: {', '.join(sorted(table))}",
                    where=name)
            iri = table[prefix] + m.group(2)
        else:
            iri = SEMROB + text
    if not text or _FORBIDDEN.search(iri):
        raise InvalidNameError(f"{name!r} is not a valid IRI or name", where=name or "''")
    return iri


def compact(iri: str, prefixes: dict[str, str] | None = None) -> str:
    """``prefix:local`` for an IRI under a known namespace, else the IRI itself."""
    table = PREFIXES if prefixes is None else prefixes
    best = ""
    best_prefix = None
    for prefix, namespace in table.items():
        if iri.startswith(namespace) and len(namespace) > len(best):
            best, best_prefix = namespace, prefix
    if best_prefix is None:
        return iri
    local = iri[len(best):]
    if not local or not re.fullmatch(r"[A-Za-z0-9_.\-]*", local) or local.endswith("."):
        return iri
    return f"{best_prefix}:{local}"


def sparql_prefixes(prefixes: dict[str, str] | None = None) -> dict[str, str]:
    """The prefix table to hand to a SPARQL parser as default prefixes."""
    return dict(PREFIXES if prefixes is None else prefixes)
