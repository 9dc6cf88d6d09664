"""KnowRob plans as ordered step lists, and step lists back out as KnowRob-style plans.

KnowRob (knowrob_actions) describes a plan as a class: each step is a restriction
``subClassOf (knowrob:subAction some Step)`` and each ordering is a restriction
``subClassOf (knowrob:orderingConstraints value O)`` on an individual ``O`` with
``knowrob:occursBeforeInOrdering A`` and ``knowrob:occursAfterInOrdering B`` (A before B). The
restrictions sit either directly under ``rdfs:subClassOf`` (knowrob.owl) or inside an anonymous
``owl:intersectionOf`` class (pancake-making.owl), and a subclass inherits its superclasses'
steps, as ``owl_class_properties/3`` gives them to KnowRob's own ``plan_subevents/2``.

Only ``someValuesFrom`` is read: a plan that does the same step class twice cannot say so in
this encoding (two identical restrictions are one triple set), so ``steps`` holds each step class
once. That is KnowRob's limitation, kept here rather than papered over.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import pyoxigraph as ox

from semrob import vocab
from semrob.errors import OrderingCycleError, PlanNotFoundError, ValidationError
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.kb.store import Term
from semrob.vocab import KNOWROB

SUB_ACTION = KNOWROB + "subAction"
ORDERING_CONSTRAINTS = KNOWROB + "orderingConstraints"
OCCURS_BEFORE = KNOWROB + "occursBeforeInOrdering"
OCCURS_AFTER = KNOWROB + "occursAfterInOrdering"
PARTIAL_ORDERING_STRICT = KNOWROB + "PartialOrdering-Strict"

# From a class to the restrictions it is a subclass of: directly, or as a member of an
# anonymous intersection (nested intersections too), under subClassOf or equivalentClass.
_RESTRICTION_PATH = ("(rdfs:subClassOf|owl:equivalentClass)"
                     "/(owl:intersectionOf/rdf:rest*/rdf:first)*")

_EXPORT_PREFIXES = {"rdf": vocab.RDF, "rdfs": vocab.RDFS, "owl": vocab.OWL, "xsd": vocab.XSD,
                    "knowrob": KNOWROB, "semrob": vocab.SEMROB}


@dataclass(frozen=True)
class ImportedPlan:
    """A plan class read from a knowledge base as an ordered list of step classes."""

    plan: str                            # plan class IRI
    steps: tuple[str, ...]               # step class IRIs, in a topological order
    before: tuple[tuple[int, int], ...]  # constraints as index pairs into `steps`: i before j
    total: bool                          # the constraints fix exactly one total order
    # The plan classes (self and/or superclasses) whose steps were used, nearest first.
    inherited_from: tuple[str, ...]


# --- reading ----------------------------------------------------------------------------------
def _values(classes: Iterable[str] | None) -> str:
    if classes is None:
        return ""
    return "VALUES ?c { " + " ".join(f"<{c}>" for c in classes) + " }"


def _own_steps(kb: KnowledgeBase, classes: Iterable[str] | None = None) -> dict[str, set[str]]:
    """Named class → the step classes its own subAction restrictions name."""
    rows = kb.query(f"""
        SELECT DISTINCT ?c ?step WHERE {{
          {_values(classes)}
          ?c {_RESTRICTION_PATH} ?r .
          ?r owl:onProperty <{SUB_ACTION}> ; owl:someValuesFrom ?step .
          FILTER(isIRI(?c) && isIRI(?step))
        }}""").bindings()
    # A step given as a class expression (a blank node) has no name to put in a step list.
    out: dict[str, set[str]] = {}
    for row in rows:
        out.setdefault(row["c"].value, set()).add(row["step"].value)
    return out


def _own_orderings(kb: KnowledgeBase, classes: Iterable[str]) -> dict[str, set[tuple[str, str]]]:
    """Named class → (before, after) step-class pairs from its own orderingConstraints values."""
    # The individual's type (PartialOrdering-Strict) is not required: KnowRob's sort reads only
    # the two occurs*InOrdering properties.
    rows = kb.query(f"""
        SELECT DISTINCT ?c ?b ?a WHERE {{
          {_values(classes)}
          ?c {_RESTRICTION_PATH} ?r .
          ?r owl:onProperty <{ORDERING_CONSTRAINTS}> ; owl:hasValue ?o .
          ?o <{OCCURS_BEFORE}> ?b ; <{OCCURS_AFTER}> ?a .
          FILTER(isIRI(?c) && isIRI(?b) && isIRI(?a))
        }}""").bindings()
    out: dict[str, set[tuple[str, str]]] = {}
    for row in rows:
        out.setdefault(row["c"].value, set()).add((row["b"].value, row["a"].value))
    return out


def plan_classes(kb: KnowledgeBase) -> list[str]:
    """Every class that has subAction steps, own or inherited, sorted."""
    tax = kb.taxonomy
    found: set[str] = set()
    for cls in _own_steps(kb):
        found.add(cls)
        found.update(tax.descendants(cls))
    return sorted(found)


def _decomposition_chain(kb: KnowledgeBase, plan: str) -> tuple[list[str], dict[str, set[str]]]:
    """The plan and its superclasses that have steps of their own (nearest first), and those."""
    tax = kb.taxonomy
    own = _own_steps(kb, [plan, *tax.ancestors(plan)])

    def distance(cls: str) -> int:
        return 0 if cls == plan else len(tax.chain(plan, cls)) - 1

    return sorted(own, key=lambda c: (distance(c), c)), own


def read_plan(kb: KnowledgeBase, plan: str) -> ImportedPlan:
    """The plan class ``plan`` as steps in order, its own and its superclasses' steps combined."""
    iri = vocab.expand(plan)
    if iri not in kb.taxonomy:
        raise PlanNotFoundError("no such class in the knowledge base", where=iri)
    chain, own_steps = _decomposition_chain(kb, iri)
    if not chain:
        raise PlanNotFoundError("the class has no subAction steps, own or inherited", where=iri)
    own_orders = _own_orderings(kb, chain)

    # Read order: nearest class first, each class's steps by IRI, so Kahn's tie-break (smallest
    # index) is stable across runs and across an export and re-import.
    read: list[str] = []
    for cls in chain:
        read.extend(s for s in sorted(own_steps[cls]) if s not in read)
    index = {s: i for i, s in enumerate(read)}
    # An ordering naming a class that is not a step of this plan (e.g. a superclass's step the
    # subclass does not have) cannot constrain this plan's steps; it is left out.
    pairs = {(index[b], index[a]) for cls in chain for b, a in own_orders.get(cls, ())
             if b in index and a in index}
    try:
        order, total = topological_order(len(read), pairs, names=read)
    except OrderingCycleError as exc:
        raise OrderingCycleError(exc.message, where=iri) from exc
    position = {old: new for new, old in enumerate(order)}
    return ImportedPlan(
        plan=iri,
        steps=tuple(read[i] for i in order),
        before=tuple(sorted((position[i], position[j]) for i, j in pairs)),
        total=total,
        inherited_from=tuple(chain),
    )


# --- ordering ---------------------------------------------------------------------------------
def topological_order(n: int, before: Iterable[tuple[int, int]],
                      names: Sequence[str] | None = None) -> tuple[list[int], bool]:
    """Kahn's order of ``range(n)`` under (i before j) pairs, and whether it is the only one."""
    if names is not None and len(names) != n:
        raise ValidationError(f"{len(names)} names given for {n} steps", where="ordering")
    successors: list[set[int]] = [set() for _ in range(n)]
    for i, j in before:
        if not (0 <= i < n and 0 <= j < n):
            raise ValidationError(f"ordering constraint ({i}, {j}) is outside 0..{n - 1}",
                                  where="ordering")
        successors[i].add(j)
    indegree = [0] * n
    for succ in successors:
        for j in succ:
            indegree[j] += 1
    # Smallest index first among ready nodes keeps the answer deterministic.
    ready = [i for i in range(n) if indegree[i] == 0]
    heapq.heapify(ready)
    order: list[int] = []
    total = True
    while ready:
        if len(ready) > 1:
            total = False
        node = heapq.heappop(ready)
        order.append(node)
        for j in sorted(successors[node]):
            indegree[j] -= 1
            if indegree[j] == 0:
                heapq.heappush(ready, j)
    if len(order) < n:
        cycle = _find_cycle(n, successors, set(range(n)) - set(order))
        label = (lambda i: names[i]) if names is not None else str
        text = " before ".join(label(i) for i in cycle + [cycle[0]])
        raise OrderingCycleError(f"ordering constraints form a cycle: {text}", where="ordering")
    return order, total


def _find_cycle(n: int, successors: list[set[int]], left: set[int]) -> list[int]:
    """One cycle among the nodes Kahn could not place, smallest index first, in forward order."""
    # Every node left over has a predecessor that is also left over, so walking predecessors
    # from any of them must come back round; the nodes merely downstream of it are not named.
    predecessors: list[list[int]] = [[] for _ in range(n)]
    for i in sorted(left):
        for j in successors[i]:
            if j in left:
                predecessors[j].append(i)
    seen: dict[int, int] = {}
    path: list[int] = []
    node = min(left)
    while node not in seen:
        seen[node] = len(path)
        path.append(node)
        node = min(predecessors[node])
    cycle = path[seen[node]:][::-1]  # walked backwards; reverse to "i before j" order
    start = cycle.index(min(cycle))
    return cycle[start:] + cycle[:start]


# --- writing ----------------------------------------------------------------------------------
def plan_rdfxml(plan: str, steps: Sequence[str], before: Iterable[tuple[int, int]], *,
                label: str | None = None, super_class: str = KNOWROB + "Action",
                step_superclasses: Mapping[str, str] | None = None,
                step_annotations: Mapping[str, Sequence[tuple[str, str]]] | None = None
                ) -> bytes:
    """The plan as a KnowRob-style OWL class in RDF/XML, ready for ``KnowledgeBase.load``.

    ``step_superclasses`` declares step classes minted for this plan as subclasses of their
    activity (how a plan that does one activity twice is written down); ``step_annotations``
    gives them (annotation property IRI, IRI) pairs, which OWL readers and KnowRob ignore.
    """
    plan_iri = vocab.expand(plan)
    step_iris = [vocab.expand(s) for s in steps]
    if len(set(step_iris)) != len(step_iris):
        # someValuesFrom cannot say "twice": a repeated step would silently merge into one.
        dup = next(s for s in step_iris if step_iris.count(s) > 1)
        raise ValidationError("a step class appears twice; KnowRob plans name each step class "
                              "once", where=dup)
    pairs = sorted(set(before))
    topological_order(len(step_iris), pairs, names=step_iris)  # refuse cycles and bad indices
    # Only `before` is written down: OWL restrictions are unordered, so a re-import gives the
    # steps back in read_plan's topological order, which is `steps` when the order is total.

    iri = ox.NamedNode
    rdf_type, sub_class_of = iri(vocab.RDF_TYPE), iri(vocab.RDFS_SUBCLASS_OF)
    owl_class, restriction = iri(vocab.OWL_CLASS), iri(vocab.OWL + "Restriction")
    on_property = iri(vocab.OWL + "onProperty")
    object_property = iri(vocab.OWL + "ObjectProperty")
    plan_node = iri(plan_iri)

    # Grouped by subject, in a fixed order, so the serialiser writes one element per node and
    # the same plan always gives the same bytes (hence the fixed blank-node ids too).
    about: dict[ox.NamedNode | ox.BlankNode, list[tuple[ox.NamedNode, Term]]] = {}

    def say(subject: ox.NamedNode | ox.BlankNode, predicate: ox.NamedNode, obj: Term) -> None:
        about.setdefault(subject, []).append((predicate, obj))

    for prop in (SUB_ACTION, ORDERING_CONSTRAINTS, OCCURS_BEFORE, OCCURS_AFTER):
        say(iri(prop), rdf_type, object_property)
    say(plan_node, rdf_type, owl_class)
    say(plan_node, sub_class_of, iri(vocab.expand(super_class)))
    if label is not None:
        say(plan_node, iri(vocab.RDFS_LABEL), ox.Literal(label))
    for k, step in enumerate(step_iris, start=1):
        node = ox.BlankNode(f"step{k}")
        say(plan_node, sub_class_of, node)
        say(node, rdf_type, restriction)
        say(node, on_property, iri(SUB_ACTION))
        say(node, iri(vocab.OWL + "someValuesFrom"), iri(step))
    for k, (i, j) in enumerate(pairs, start=1):
        # Minted under the plan's IRI: orderings are facts about this plan, not shared ones.
        ordering = iri(f"{plan_iri}_ordering_{k}")
        node = ox.BlankNode(f"ordering{k}")
        say(plan_node, sub_class_of, node)
        say(node, rdf_type, restriction)
        say(node, on_property, iri(ORDERING_CONSTRAINTS))
        say(node, iri(vocab.OWL + "hasValue"), ordering)
        say(ordering, rdf_type, iri(PARTIAL_ORDERING_STRICT))
        say(ordering, rdf_type, iri(vocab.OWL_NAMED_INDIVIDUAL))
        say(ordering, iri(OCCURS_BEFORE), iri(step_iris[i]))
        say(ordering, iri(OCCURS_AFTER), iri(step_iris[j]))
    for step in step_iris:
        if iri(step) not in about:
            say(iri(step), rdf_type, owl_class)  # declared, as pancake-making.owl does
        if step_superclasses and step in step_superclasses:
            say(iri(step), sub_class_of, iri(vocab.expand(step_superclasses[step])))
        for prop, value in (step_annotations or {}).get(step, ()):
            say(iri(step), iri(prop), iri(vocab.expand(value)))
    triples = [ox.Triple(s, p, o) for s, pos in about.items() for p, o in pos]
    return ox.serialize(triples, format=ox.RdfFormat.RDF_XML, prefixes=_EXPORT_PREFIXES)
