"""A learned activity model as RDF in its own named graph, so SPARQL can ask what it concludes.

Each rule becomes a ``semrob:ActivityRule`` node with its step, conclusion (the activity class),
training support and errors, and one ``semrob:RuleCondition`` per tested attribute listing the
values it accepts (motion names as literals, object classes as IRIs, ``none`` as a literal).
"""

from __future__ import annotations

from collections.abc import Iterator

import pyoxigraph as ox

from semrob import vocab
from semrob.learn.activity import NONE, ActivityRecogniser, check_fitted

RULE_CLASS = vocab.SEMROB + "ActivityRule"
CONDITION_CLASS = vocab.SEMROB + "RuleCondition"


def model_quads(model: ActivityRecogniser, name: str) -> Iterator[ox.Quad]:
    """The model's rules as quads in ``graph:model/<name>``."""
    check_fitted(model)
    graph = ox.NamedNode(vocab.model_graph(name))
    base = vocab.model_graph(name) + "#"
    p = {k: ox.NamedNode(vocab.SEMROB + k) for k in (
        "hasRule", "ruleStep", "concludes", "ruleSupport", "ruleErrors", "ruleIndex",
        "hasCondition", "onAttribute", "acceptsClass", "acceptsValue", "learnedFrom")}
    rdf_type = ox.NamedNode(vocab.RDF_TYPE)
    double = ox.NamedNode(vocab.XSD + "double")
    integer = ox.NamedNode(vocab.XSD + "integer")
    model_node = ox.NamedNode(base + "model")
    yield ox.Quad(model_node, rdf_type, ox.NamedNode(vocab.SEMROB + "ActivityModel"), graph)
    if model.source_:
        yield ox.Quad(model_node, p["learnedFrom"], ox.Literal(model.source_), graph)
    # The demonstrations people labelled taught it too (active learning).
    learned = set(model.source_.split(", ")) | {model.source_}  # how `learn` joins folders
    for source in sorted({label.source for label in model.labels_} - learned):
        yield ox.Quad(model_node, p["learnedFrom"], ox.Literal(source), graph)
    for index, rule in enumerate(model.rules_):
        node = ox.NamedNode(f"{base}rule{index}")
        yield ox.Quad(model_node, p["hasRule"], node, graph)
        yield ox.Quad(node, rdf_type, ox.NamedNode(RULE_CLASS), graph)
        yield ox.Quad(node, p["ruleIndex"], ox.Literal(str(index), datatype=integer), graph)
        yield ox.Quad(node, p["ruleStep"], ox.Literal(rule.step), graph)
        yield ox.Quad(node, p["concludes"], ox.NamedNode(vocab.expand(rule.activity)), graph)
        yield ox.Quad(node, p["ruleSupport"], ox.Literal(repr(rule.support), datatype=double),
                      graph)
        yield ox.Quad(node, p["ruleErrors"], ox.Literal(repr(rule.errors), datatype=double),
                      graph)
        for attribute, values in rule.conditions.items():
            cond = ox.NamedNode(f"{base}rule{index}-{attribute}")
            yield ox.Quad(node, p["hasCondition"], cond, graph)
            yield ox.Quad(cond, rdf_type, ox.NamedNode(CONDITION_CLASS), graph)
            yield ox.Quad(cond, p["onAttribute"], ox.Literal(attribute), graph)
            for value in values:
                if attribute != "motion" and value != NONE:
                    yield ox.Quad(cond, p["acceptsClass"], ox.NamedNode(value), graph)
                else:
                    yield ox.Quad(cond, p["acceptsValue"], ox.Literal(value), graph)
