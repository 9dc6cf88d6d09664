"""KnowRob plans in and out: the real knowrob.owl and pancake-making.owl, the real store."""

from __future__ import annotations

import itertools
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semrob.errors import OrderingCycleError, PlanNotFoundError, ValidationError
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.tasks.plans import ImportedPlan, plan_classes, plan_rdfxml, read_plan, topological_order
from semrob.vocab import KNOWROB
from tests.conftest import shared_file

PANCAKE = "http://knowrob.org/kb/pancake-making.owl#"
EX = "http://example.org/plans#"

# Every class of knowrob.owl with subAction steps: 10 carry their own restrictions, the rest
# inherit them (AddingAnEgg does both).
OWN_PLANS = {"AddingAnEgg", "AddingSth", "ClosingACupboard", "ClosingACupboardDrawer", "Mixing",
             "OpeningACupboard", "OpeningACupboardDrawer", "PickingUpAnObject",
             "PuttingDownAnObject", "PuttingSomethingSomewhere"}
INHERITED = {  # plan class -> the superclass it takes its steps from
    "ApplyingSomethingToSurface": "PuttingSomethingSomewhere",
    "ApplyingStuffToSurface": "PuttingSomethingSomewhere",
    "LoadingADishwasher": "PuttingSomethingSomewhere",
    "LocatingInIntendedPosition": "PuttingSomethingSomewhere",
    "PuttingIntoARefrigerator": "PuttingSomethingSomewhere",
    "PuttingSomethingIntoSomething": "PuttingSomethingSomewhere",
    "PuttingSomethingOnto": "PuttingSomethingSomewhere",
    "SpreadingOntoSurface": "PuttingSomethingSomewhere",
    "MixingFluids": "Mixing",
    "MixingPowders": "Mixing",
}
PUT_AWAY = ["PickingUpAnObject", "CarryingWhileLocomoting", "PuttingDownAnObject"]


def local(iri: str) -> str:
    return iri.rsplit("#", 1)[-1]


def locals_(iris) -> list[str]:
    return [local(i) for i in iris]


@pytest.fixture(scope="module")
def knowrob_path():
    return shared_file("knowrob", "knowrob.owl")


@pytest.fixture(scope="module")
def knowrob_kb(knowrob_path):
    kb = KnowledgeBase.in_memory()
    kb.load([knowrob_path])
    yield kb
    kb.close()


@pytest.fixture(scope="module")
def pancake_kb(tmp_path_factory, knowrob_path):
    pancake = shared_file("knowrob", "pancake-making.owl")
    # pancake-making.owl imports knowrob.owl by a package:// IRI, which only a catalog resolves.
    catalog = tmp_path_factory.mktemp("catalog") / "catalog-v001.xml"
    catalog.write_text(
        '<?xml version="1.0"?>\n<catalog xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">\n'
        f'  <uri name="package://knowrob_common/owl/knowrob.owl" uri="{knowrob_path.as_uri()}"/>\n'
        "</catalog>\n")
    kb = KnowledgeBase.in_memory()
    kb.load([pancake], catalog=catalog)
    yield kb
    kb.close()


def load_bytes(tmp_path, data: bytes, *also) -> KnowledgeBase:
    """A fresh in-memory knowledge base holding ``data`` (written out as a file) and ``also``."""
    path = tmp_path / "plan.owl"
    path.write_bytes(data)
    kb = KnowledgeBase.in_memory()
    kb.load([*also, path])
    return kb


# --- importing --------------------------------------------------------------------------------
def test_making_pancakes_imports_in_order(pancake_kb):
    plan = read_plan(pancake_kb, PANCAKE + "MakingPancakes")
    assert isinstance(plan, ImportedPlan)
    assert plan.plan == PANCAKE + "MakingPancakes"
    assert locals_(plan.steps) == ["CrackingAnEgg", "MixFlourAndMilk", "MixEggAndDough",
                                   "PourDoughOntoPancakeMaker", "FlippingAPancake"]
    assert plan.total is True
    # The file states every pair (the transitive closure), 10 for 5 steps.
    assert plan.before == tuple(itertools.combinations(range(5), 2))
    assert plan.inherited_from == (PANCAKE + "MakingPancakes",)


def test_pancake_file_adds_one_plan_to_knowrob(pancake_kb, knowrob_kb):
    assert set(plan_classes(pancake_kb)) == set(plan_classes(knowrob_kb)) | {
        PANCAKE + "MakingPancakes"}


def test_plan_classes_of_knowrob(knowrob_kb):
    found = plan_classes(knowrob_kb)
    assert found == sorted(found)
    assert set(found) == {KNOWROB + c for c in OWN_PLANS | set(INHERITED)}
    assert len(found) == 20


def test_every_knowrob_plan_imports(knowrob_kb):
    inherited = []
    for iri in plan_classes(knowrob_kb):
        plan = read_plan(knowrob_kb, iri)
        assert plan.plan == iri
        assert plan.steps and len(set(plan.steps)) == len(plan.steps)
        assert plan.inherited_from
        for i, j in plan.before:
            assert 0 <= i < j < len(plan.steps)  # `steps` is already in a topological order
        if iri not in plan.inherited_from:
            inherited.append(local(iri))
    assert set(inherited) == set(INHERITED)


@pytest.mark.parametrize("sub", sorted(INHERITED))
def test_inherited_decompositions(knowrob_kb, sub):
    plan = read_plan(knowrob_kb, KNOWROB + sub)
    sup = read_plan(knowrob_kb, KNOWROB + INHERITED[sub])
    assert plan.inherited_from == (KNOWROB + INHERITED[sub],)
    assert (plan.steps, plan.before, plan.total) == (sup.steps, sup.before, sup.total)


def test_putting_something_onto_inherits_the_ordered_put_away(knowrob_kb):
    # Two levels down from PuttingSomethingSomewhere, through PuttingSomethingOnto.
    plan = read_plan(knowrob_kb, "knowrob:SpreadingOntoSurface")
    assert locals_(plan.steps) == PUT_AWAY
    assert plan.before == ((0, 1), (1, 2))
    assert plan.total is True
    assert locals_(plan.inherited_from) == ["PuttingSomethingSomewhere"]


def test_adding_an_egg_adds_steps_to_the_inherited_ones(knowrob_kb):
    plan = read_plan(knowrob_kb, KNOWROB + "AddingAnEgg")
    # Its own two steps first (by IRI), then AddingSth's; nothing orders them.
    assert locals_(plan.steps) == ["Cracking", "Pouring-PourFromOneContainerIntoAnother",
                                   "PickingUpAnObject"]
    assert locals_(plan.inherited_from) == ["AddingAnEgg", "AddingSth"]
    assert plan.before == ()
    assert plan.total is False


def test_picking_up_is_ordered_and_mixing_is_not(knowrob_kb):
    picking = read_plan(knowrob_kb, KNOWROB + "PickingUpAnObject")
    assert locals_(picking.steps) == ["Reaching", "TakingSomething"]
    assert (picking.before, picking.total) == (((0, 1),), True)
    mixing = read_plan(knowrob_kb, KNOWROB + "MixingFluids")
    assert locals_(mixing.steps) == ["AddingSth", "Stirring"]
    assert (mixing.before, mixing.total) == ((), False)


def test_unknown_plan_raises(pancake_kb):
    missing = PANCAKE + "MakingWaffles"
    with pytest.raises(PlanNotFoundError) as info:
        read_plan(pancake_kb, missing)
    assert info.value.where == missing


def test_class_without_steps_raises(pancake_kb):
    with pytest.raises(PlanNotFoundError) as info:
        read_plan(pancake_kb, KNOWROB + "PreparingFoodOrDrink")
    assert info.value.where == KNOWROB + "PreparingFoodOrDrink"
    assert "no subAction steps" in info.value.message


# --- ordering ---------------------------------------------------------------------------------
def test_partial_order_is_not_total():
    assert topological_order(3, [(0, 2)]) == ([0, 1, 2], False)
    assert topological_order(3, [(2, 1), (1, 0)]) == ([2, 1, 0], True)
    assert topological_order(0, []) == ([], True)
    assert topological_order(2, []) == ([0, 1], False)


def test_cycle_names_the_steps_on_it():
    names = ["reach", "grasp", "lift", "carry"]
    with pytest.raises(OrderingCycleError) as info:
        topological_order(4, [(0, 1), (1, 2), (2, 1), (2, 3)], names=names)
    text = str(info.value)
    assert "grasp before lift before grasp" in text
    assert "reach" not in text and "carry" not in text  # only the cycle, not what it blocks


def test_self_constraint_is_a_cycle():
    with pytest.raises(OrderingCycleError, match="a before a"):
        topological_order(2, [(0, 0)], names=["a", "b"])


def test_constraint_out_of_range_is_refused():
    with pytest.raises(ValidationError):
        topological_order(2, [(0, 2)])


@st.composite
def dags(draw):
    n = draw(st.integers(0, 7))
    rank = draw(st.permutations(range(n)))  # a hidden order every edge agrees with
    pairs = [(rank[a], rank[b]) for a in range(n) for b in range(a + 1, n)]
    edges = draw(st.lists(st.sampled_from(pairs), unique=True)) if pairs else []
    return n, edges


@settings(max_examples=200, deadline=None)
@given(dags())
def test_order_respects_every_constraint(dag):
    n, edges = dag
    order, total = topological_order(n, edges)
    assert sorted(order) == list(range(n))
    position = {node: k for k, node in enumerate(order)}
    assert all(position[i] < position[j] for i, j in edges)
    # A DAG has a single topological order exactly when each neighbour pair of one is an edge.
    edge_set = set(edges)
    assert total == all((a, b) in edge_set for a, b in zip(order, order[1:]))
    # Smallest index first among ready nodes gives the lexicographically smallest order.
    valid = [list(p) for p in itertools.permutations(range(n))
             if all(p.index(i) < p.index(j) for i, j in edges)]
    assert order == min(valid)


@settings(max_examples=100, deadline=None)
@given(dags(), st.data())
def test_a_back_edge_raises_with_a_real_cycle(dag, data):
    n, edges = dag
    if not edges:
        return
    i, j = data.draw(st.sampled_from(edges))
    names = [f"s{k}" for k in range(n)]
    with pytest.raises(OrderingCycleError) as info:
        topological_order(n, edges + [(j, i)], names=names)
    named = re.search(r"cycle: (.*)$", info.value.message).group(1).split(" before ")
    cycle = [int(s[1:]) for s in named]
    assert cycle[0] == cycle[-1] and len(set(cycle[:-1])) == len(cycle) - 1
    links = set(edges) | {(j, i)}
    assert all((a, b) in links for a, b in zip(cycle, cycle[1:]))


# --- exporting --------------------------------------------------------------------------------
def test_making_pancakes_round_trips(pancake_kb, knowrob_path, tmp_path):
    plan = read_plan(pancake_kb, PANCAKE + "MakingPancakes")
    data = plan_rdfxml(plan.plan, plan.steps, plan.before, label="making pancakes")
    assert data.startswith(b"<?xml")
    assert data == plan_rdfxml(plan.plan, plan.steps, plan.before, label="making pancakes")
    kb = load_bytes(tmp_path, data, knowrob_path)
    try:
        back = read_plan(kb, plan.plan)
        assert (back.steps, back.before, back.total) == (plan.steps, plan.before, plan.total)
        assert back.inherited_from == (plan.plan,)
        assert kb.subsumes(plan.plan, "knowrob:Action")
        rows = kb.query(f"""
            SELECT ?o WHERE {{ <{plan.plan}> rdfs:subClassOf [
                owl:onProperty knowrob:orderingConstraints ; owl:hasValue ?o ] .
              ?o a knowrob:PartialOrdering-Strict }} ORDER BY ?o""").bindings()
        minted = sorted(r["o"].value for r in rows)
        assert minted == sorted(f"{plan.plan}_ordering_{k}" for k in range(1, 11))
        label = kb.query(f"SELECT ?l WHERE {{ <{plan.plan}> rdfs:label ?l }}").bindings()
        assert [r["l"].value for r in label] == ["making pancakes"]
    finally:
        kb.close()


def test_partial_plan_round_trips_without_knowrob(knowrob_kb, tmp_path):
    plan = read_plan(knowrob_kb, KNOWROB + "OpeningACupboardDrawer")
    kb = load_bytes(tmp_path, plan_rdfxml(EX + "OpenDrawer", plan.steps, plan.before))
    try:
        back = read_plan(kb, EX + "OpenDrawer")
        assert (back.steps, back.before, back.total) == (plan.steps, plan.before, False)
    finally:
        kb.close()


def test_exported_subplan_adds_steps_to_a_knowrob_plan(knowrob_path, tmp_path):
    steps = [KNOWROB + s for s in ("OpeningADoor", "PickingUpAnObject", "PuttingDownAnObject",
                                   "ClosingADoor")]
    data = plan_rdfxml(EX + "PuttingAwayBehindADoor", steps, [(0, 1), (2, 3)],
                       super_class="knowrob:PuttingSomethingSomewhere")
    kb = load_bytes(tmp_path, data, knowrob_path)
    try:
        plan = read_plan(kb, EX + "PuttingAwayBehindADoor")
        assert locals_(plan.steps) == ["OpeningADoor", *PUT_AWAY, "ClosingADoor"]
        assert plan.total is True
        assert locals_(plan.inherited_from) == ["PuttingAwayBehindADoor",
                                                "PuttingSomethingSomewhere"]
        assert EX + "PuttingAwayBehindADoor" in plan_classes(kb)
    finally:
        kb.close()


def test_two_exported_plans_keep_their_own_steps_in_one_knowledge_base(tmp_path):
    # Every exported plan names its restrictions rdf:nodeID="step1", "ordering1", ...: loaded
    # together, the two files' nodes must stay apart, or each plan would gain the other's steps.
    steps = {"A": [KNOWROB + "OpeningADoor", KNOWROB + "ClosingADoor"],
             "B": [KNOWROB + "PickingUpAnObject", KNOWROB + "PuttingDownAnObject"]}
    files = []
    for name, plan_steps in steps.items():
        files.append(tmp_path / f"{name}.owl")
        files[-1].write_bytes(plan_rdfxml(EX + name, plan_steps, [(0, 1)]))
    kb = KnowledgeBase.in_memory()
    try:
        kb.load(files)
        for name, plan_steps in steps.items():
            plan = read_plan(kb, EX + name)
            assert (list(plan.steps), list(plan.before)) == (plan_steps, [(0, 1)])
    finally:
        kb.close()


def test_inherited_orderings_can_close_a_cycle(knowrob_path, tmp_path):
    # Putting down before picking up contradicts the put-away it inherits.
    steps = [KNOWROB + "PuttingDownAnObject", KNOWROB + "PickingUpAnObject"]
    data = plan_rdfxml(EX + "Backwards", steps, [(0, 1)],
                       super_class=KNOWROB + "PuttingSomethingSomewhere")
    kb = load_bytes(tmp_path, data, knowrob_path)
    try:
        with pytest.raises(OrderingCycleError) as info:
            read_plan(kb, EX + "Backwards")
        assert info.value.where == EX + "Backwards"
        for name in PUT_AWAY:
            assert KNOWROB + name in info.value.message
    finally:
        kb.close()


def test_export_refuses_repeated_steps_and_cycles():
    with pytest.raises(ValidationError):
        plan_rdfxml(EX + "Twice", [KNOWROB + "Reaching", KNOWROB + "Reaching"], [])
    with pytest.raises(OrderingCycleError):
        plan_rdfxml(EX + "Loop", [KNOWROB + "Reaching", KNOWROB + "TakingSomething"],
                    [(0, 1), (1, 0)])
