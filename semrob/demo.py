"""``semrob demo``: the main job, end to end on a fresh knowledge base.

Today it shows the foundation: create a knowledge base, load semrob's ontology with its KnowRob
alignment, and answer SPARQL and Prolog questions about it, including the one the whole project
turns on — an object never seen in training (Bread) is understood through what it is a kind of.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from semrob import vocab
from semrob.kb.knowledge_base import KnowledgeBase

SPARQL_QUESTIONS = [
    ("Which granular activities does semrob know?",
     "SELECT ?activity WHERE { ?activity rdfs:subClassOf semrob:GranularActivity } ORDER BY ?activity"),
    ("Which KnowRob classes are semrob's basic activities aligned to?",
     "SELECT ?activity ?knowrob WHERE { ?activity rdfs:subClassOf semrob:BasicActivity ; "
     "owl:equivalentClass ?knowrob . FILTER(STRSTARTS(STR(?knowrob), STR(knowrob:))) } "
     "ORDER BY ?activity"),
    ("Is Bread a kind of Something (asked with a property path)?",
     "ASK { semrob:Bread rdfs:subClassOf* semrob:Something }"),
]

PROLOG_QUESTIONS = [
    ("What is an Orange a kind of, within semrob?",
     "subclass_of(semrob:'Orange', C), sub_atom(C, 0, _, _, 'http://semrob.org/')"),
    ("Does KnowRob's Bread fall under semrob's Food (through the alignment)?",
     "subclass_of(knowrob:'Bread', semrob:'Food')"),
    ("Which hands are there?", "instance_of(H, semrob:'Hand')"),
]


def run(path: Path, say: Callable[[str], None]) -> None:
    """Build a knowledge base at ``path`` and print the demo's questions and answers."""
    with KnowledgeBase.open(path, create=True) as kb:
        report = kb.load_semrob_ontology()
        tax = kb.taxonomy
        say(f"knowledge base: {path}")
        say(f"loaded {report.quads} triples from {len(report.documents)} files: "
            + ", ".join(report.ontologies))
        say(f"taxonomy: {len(tax)} classes; Something has "
            f"{len(kb.descendants('semrob:Something'))} kinds below it")
        say("")
        say("SPARQL")
        for question, sparql in SPARQL_QUESTIONS:
            say(f"  ? {question}")
            result = kb.query(sparql)
            if result.kind == "ask":
                say(f"    {str(result.boolean).lower()}")
            for row in result.bindings():
                say("    " + "  ".join(vocab.compact(t.value) for t in row.values()))
        say("")
        say("Prolog")
        for question, goal in PROLOG_QUESTIONS:
            say(f"  ? {question}")
            say(f"    ?- {goal}.")
            answers = kb.ask(goal, limit=20)
            if not answers:
                say("    false")
            for solution in answers:
                say("    " + (", ".join(f"{k} = {vocab.compact(v)}" for k, v in solution.items())
                              or "true"))
        say("")
        # semrob's superclasses of Bread, the most specific first (fewest classes below it)
        chain = sorted((c for c in kb.ancestors("semrob:Bread") if c.startswith(vocab.SEMROB)),
                       key=lambda c: len(kb.descendants(c)))
        say("Bread was never seen in training, yet a rule about Something applies to it:")
        say("  semrob:Bread ⊑ " + " ⊑ ".join(vocab.compact(c) for c in chain))
