"""The task store on the real engines: pyoxigraph on disk, SWI-Prolog, the real CLI."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import semrob_cli, shared_file
from semrob import vocab
from semrob.errors import (BindingError, DuplicateTaskError, UnknownRoleError,
                           UnknownTaskError, ValidationError)
from semrob.tasks.execution import SimulatedExecutor, instantiate
from semrob.tasks.model import Step, Task
from semrob.tasks.rdf import task_from_quads, task_quads
from semrob.tasks.store import TaskStore

S = vocab.SEMROB


@pytest.fixture()
def store(memory_kb):
    """A task store over the module's in-memory knowledge base, emptied after each test."""
    yield TaskStore(memory_kb)
    for row in TaskStore(memory_kb).list():
        TaskStore(memory_kb).delete(row.name)


@pytest.fixture(scope="module")
def packing(tmp_path_factory):
    """A learned activity model and a packing-oranges demonstration (no packing in training)."""
    from semrob.datasets import standin
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.workflows import activity as wa
    root = tmp_path_factory.mktemp("tasks")
    train = [standin.generate("sandwich", root / "s1", seed=1),
             standin.generate("pancake", root / "p1", seed=1)]
    with KnowledgeBase.in_memory() as kb:
        kb.load_semrob_ontology()
        model = wa.learn(kb, train)
    model_path = model.save(root / "model.json")
    demo = standin.generate("packing", root / "packing", seed=1)
    sandwich = standin.generate("sandwich", root / "s3", seed=2)
    return model, model_path, demo, sandwich


PLACE = Task.sequence("Place_Fruit_inBox", [
    Step.of("Take", "right_hand", object_in_hand="Something"),
    Step.of("PutSomethingSomewhere", "right_hand", object_in_hand="Something",
            target="Something"),
    Step.of("Release", "right_hand", object_in_hand="Something")])


# --- the value and its RDF form ------------------------------------------------------------
def test_editing_returns_new_tasks_and_keeps_constraints_consistent():
    shorter = PLACE.without(1)
    assert [s.activity for s in shorter.steps] == [S + "Take", S + "Release"]
    assert shorter.before == ((0, 1),)  # the constraint through the deleted step is bridged
    moved = PLACE.moved(2, 0)
    assert [s.activity.rsplit("#")[1] for s in moved.steps] == ["Release", "Take",
                                                                 "PutSomethingSomewhere"]
    assert moved.before == ((0, 1), (1, 2))
    assert PLACE.relabelled(0, "Reach").steps[0].activity == S + "Reach"
    assert PLACE.steps[0].activity == S + "Take"  # unchanged
    with pytest.raises(ValidationError, match="no step 7"):
        PLACE.without(7)
    with pytest.raises(UnknownRoleError, match="colour"):
        Step.of("Take", colour="red")


ACTIVITIES = st.sampled_from(["Reach", "Take", "PutSomethingSomewhere", "Release", "Cut"])
OBJECTS = st.sampled_from(["Something", "Orange", "Box", "Knife", "Bread"])


@st.composite
def tasks(draw):
    n = draw(st.integers(1, 6))
    steps = tuple(Step.of(draw(ACTIVITIES), draw(st.sampled_from([None, *("left_hand",
                                                                          "right_hand")])),
                          **draw(st.dictionaries(st.sampled_from(["object_in_hand", "acted_on",
                                                                  "target", "tool"]), OBJECTS,
                                                 max_size=3)))
                  for _ in range(n))
    pairs = [(i, j) for i in range(n) for j in range(n) if i < j]
    before = tuple(sorted(draw(st.sets(st.sampled_from(pairs), max_size=4)))) if pairs else ()
    together = tuple(sorted(draw(st.sets(st.sampled_from(pairs), max_size=2)))) if pairs else ()
    return Task(draw(st.sampled_from(["T", "Pick_Fruit", "x-1"])), steps, before, together,
                version=draw(st.integers(1, 5)), saved_at="2026-12-16T00:00:00+00:00")


@settings(max_examples=60, deadline=None)
@given(tasks())
def test_rdf_form_round_trips(task):
    assert task_from_quads(task_quads(task)) == task


# --- the store ------------------------------------------------------------------------------
def test_saving_again_keeps_every_earlier_version(store):
    first = store.save(PLACE)
    second = store.save(PLACE.without(2))
    assert (first.version, second.version) == (1, 2)
    assert len(store.get("Place_Fruit_inBox").steps) == 2
    assert len(store.get("Place_Fruit_inBox", version=1).steps) == 3
    assert store.versions("Place_Fruit_inBox") == [1, 2]
    assert [(r.name, r.version, r.steps) for r in store.list()] == [("Place_Fruit_inBox", 2, 2)]
    with pytest.raises(UnknownTaskError, match="no version 5"):
        store.get("Place_Fruit_inBox", version=5)
    assert store.get("Place_Fruit_inBox") == second  # what save returns is what get reads
    assert memory_kb_tasks(store) == {"Place_Fruit_inBox/v1", "Place_Fruit_inBox/v2"}


def memory_kb_tasks(store) -> set[str]:
    """The task individuals the taxonomy knows (archived versions included)."""
    return {t[len(vocab.TASK):] for t in store.kb.instances("semrob:Task")}


def test_rename_and_delete_take_every_version_along(store, memory_kb):
    store.save(PLACE)
    store.save(PLACE.without(0))
    store.save(Task.sequence("Pick_Fruit", [Step.of("Reach", acted_on="Something")]))
    with pytest.raises(DuplicateTaskError):
        store.rename("Place_Fruit_inBox", "Pick_Fruit")
    store.rename("Place_Fruit_inBox", "Pack")
    assert store.versions("Pack") == [1, 2] and not store.exists("Place_Fruit_inBox")
    assert len(store.get("Pack", version=1).steps) == 3
    store.delete("Pack")
    assert [r.name for r in store.list()] == ["Pick_Fruit"]
    assert memory_kb_tasks(store) == {"Pick_Fruit/v1"}  # no stale typing left behind
    leftover = memory_kb.query(f"ASK {{ GRAPH ?g {{ ?s ?p ?o }} FILTER(STRSTARTS(STR(?g), "
                               f"'{vocab.task_graph('Pack')}/')) }}").boolean
    assert not leftover
    with pytest.raises(UnknownTaskError):
        store.delete("Pack")


def test_retrieval_by_an_involved_class_goes_through_subsumption(store):
    store.save(PLACE)  # open roles: Something
    store.save(Task.sequence("Pack_Oranges", [Step.of("Take", object_in_hand="Orange")]))
    store.save(Task.sequence("Any_Fruit", [Step.of("Take", object_in_hand="Fruit")]))
    store.save(Task.sequence("Cut_Bread", [Step.of("Cut", tool="Knife", acted_on="Bread")]))
    assert store.involving("semrob:Fruit") == ["Any_Fruit", "Pack_Oranges"]
    assert store.involving("semrob:Food") == ["Any_Fruit", "Cut_Bread", "Pack_Oranges"]
    assert store.involving("semrob:GranularActivity") == ["Cut_Bread"]
    assert store.involving("semrob:Take") == ["Any_Fruit", "Pack_Oranges", "Place_Fruit_inBox"]
    assert [t.name for t in store.recent(2)] == ["Cut_Bread", "Any_Fruit"]


def test_tasks_answer_sparql_and_prolog(store, memory_kb):
    store.save(PLACE)
    store.save(PLACE.without(2))  # version 2; version 1 is kept but not current
    rows = memory_kb.query(f"""SELECT ?i ?activity WHERE {{
          ?t a <{S}Task> ; rdfs:label "Place_Fruit_inBox" ; <{S}hasStep> ?s .
          FILTER NOT EXISTS {{ ?t <{S}supersededBy> ?newer }}
          ?s <{S}stepIndex> ?i ; <{S}stepActivity> ?activity
        }} ORDER BY ?i""").bindings()
    assert [r["activity"].value for r in rows] == [S + "Take", S + "PutSomethingSomewhere"]
    assert memory_kb.subsumes(S + "Task", S + "Plan")
    assert [a["N"] for a in memory_kb.ask("task(N)")] == ["Place_Fruit_inBox"]
    steps = sorted((a["I"], a["A"]) for a in memory_kb.ask("task_step('Place_Fruit_inBox', I, A)"))
    assert steps == [(0, S + "Take"), (1, S + "PutSomethingSomewhere")]
    assert memory_kb.ask("task_role('Place_Fruit_inBox', 1, target, semrob:'Something')")
    assert memory_kb.ask("task_before('Place_Fruit_inBox', 0, 1)")
    assert memory_kb.ask("task_role('Place_Fruit_inBox', 0, hand, semrob:'RightHand')")


# --- recording, instantiation, execution ----------------------------------------------------
def _segment_marks(memory_kb, model, demo):
    from semrob.workflows import activity as wa
    segs = wa.recognise(memory_kb, model, demo, perceived=True, online=True).segments
    return [s for s in segs["right_hand"] if s.activity != "Idle"]


def test_the_packing_tasks_of_the_paper_are_recorded_bound_and_run(packing, memory_kb, store):
    from semrob.workflows.tasks import record_demonstration, scene_of
    model, _, demo, _ = packing
    segs = _segment_marks(memory_kb, model, demo)
    reach, take, release = segs[0], segs[1], segs[3]
    assert [s.activity for s in segs[:4]] == ["Reach", "Take", "PutSomethingSomewhere",
                                              "Release"]
    pick = record_demonstration(memory_kb, model, demo, "Pick_Fruit", start=reach.start,
                                end=reach.end)
    place = record_demonstration(memory_kb, model, demo, "Place_Fruit_inBox",
                                 start=take.start, end=release.end)
    assert [(s.activity, s.roles) for s in pick.steps] == [(S + "Reach",
                                                            (("acted_on", S + "Something"),))]
    assert [s.activity.rsplit("#")[1] for s in place.steps] == [
        "Take", "PutSomethingSomewhere", "Release"]
    assert place.provenance.demonstration == str(demo)
    assert place.provenance.start == pytest.approx(take.start)
    kept = store.save(place)
    scene = scene_of(memory_kb, demo)
    plan = instantiate(memory_kb, kept, {"something": "orange_1", "somewhere": "box_1"},
                       scene=scene)
    assert [a.text() for a in plan.actions] == [
        "grasp(object_in_hand=orange_1) on right_hand",
        "place(object_in_hand=orange_1, target=box_1) on right_hand",
        "release(object_in_hand=orange_1) on right_hand"]
    log = SimulatedExecutor().run(plan)
    assert log.ok
    assert [(e.step, e.state) for e in log.events] == [
        (s, state) for s in range(3) for state in ("initialised", "running", "finished")]
    # Bound to the classes, as METHODS.md writes it: something = Orange, somewhere = Box.
    by_class = instantiate(memory_kb, kept, {"something": "semrob:Orange",
                                             "somewhere": "semrob:Box"})
    assert by_class.actions[1].arguments == (("object_in_hand", S + "Orange"),
                                             ("target", S + "Box"))


def test_bindings_must_fit_the_roles_class(memory_kb):
    fruit = Task.sequence("Take_Fruit", [Step.of("Take", object_in_hand="Fruit"),
                                         Step.of("PutSomethingSomewhere", object_in_hand="Fruit",
                                                 target="Container")])
    scene = {"hammer_1": S + "HammerTool", "orange_2": S + "Orange", "box_1": S + "Box"}
    with pytest.raises(BindingError, match="hammer_1 .HammerTool. does not fit role "
                                           "object_in_hand of step 0 .Take., which needs a Fruit"):
        instantiate(memory_kb, fruit, {"something": "hammer_1"}, scene=scene)
    with pytest.raises(BindingError, match="somewhere=OBJECT"):
        instantiate(memory_kb, fruit, {"something": "orange_2"},
                    scene={"orange_2": S + "Orange"})
    with pytest.raises(UnknownRoleError, match="colour"):
        instantiate(memory_kb, fruit, {"colour": "red"})
    # From the perceived scene alone: the first object (by name) of each role's class.
    plan = instantiate(memory_kb, fruit, scene=scene)
    assert plan.actions[1].arguments == (("object_in_hand", "orange_2"), ("target", "box_1"))


def test_both_hands_keep_their_constraints_and_a_failure_keeps_the_log(packing, memory_kb):
    from semrob.workflows.tasks import record_demonstration, scene_of
    model, _, _, sandwich = packing
    task = record_demonstration(memory_kb, model, sandwich, "Sandwich", generalise=False)
    hands = {s.hand for s in task.steps}
    assert hands == {"left_hand", "right_hand"} and task.together
    cross = [(i, j) for i, j in task.before if task.steps[i].hand != task.steps[j].hand]
    assert cross
    plan = instantiate(memory_kb, task, scene=scene_of(memory_kb, sandwich))
    executor = SimulatedExecutor()
    times = executor.schedule(plan)
    for i, j in task.before:
        assert times[i][1] <= times[j][0] + 1e-9
    for i, j in task.together:  # overlapping: neither finishes before the other starts
        assert times[i][1] >= times[j][0] - 1e-9 and times[j][1] >= times[i][0] - 1e-9
    assert executor.run(plan).ok
    cut = next(i for i, s in enumerate(task.steps) if s.activity == S + "Cut")
    failed = SimulatedExecutor(fail=[cut]).run(plan)
    assert failed.failed == [cut] and failed.skipped
    assert {e.step for e in failed.events} == set(range(len(task.steps)))  # nothing lost
    after = {j for i, j in task.before if i == cut}
    assert after <= set(failed.skipped)
    finished = {e.step for e in failed.events if e.state == "finished"}
    assert finished and cut not in finished


# --- KnowRob plans --------------------------------------------------------------------------
def _catalog(tmp_path: Path, knowrob_owl: Path) -> Path:
    catalog = tmp_path / "catalog-v001.xml"
    catalog.write_text(
        '<?xml version="1.0"?>\n<catalog xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">\n'
        f'  <uri name="package://knowrob_common/owl/knowrob.owl" uri="{knowrob_owl.as_uri()}"/>\n'
        "</catalog>\n")
    return catalog


PANCAKE = "http://knowrob.org/kb/pancake-making.owl#"


def test_making_pancakes_imports_in_order_and_round_trips_through_a_plan(
        tmp_path, kb_dir, knowrob_owl):
    catalog = _catalog(tmp_path, knowrob_owl)
    pancake = shared_file("knowrob", "pancake-making.owl")
    out = semrob_cli("task", "import-plan", str(pancake), "--plan", PANCAKE + "MakingPancakes",
                     "--catalog", str(catalog), kb=kb_dir)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("order: total")
    # Ten orderings; the four of a step before the next are counted, not listed.
    assert ("constraints: 0 before 2, 0 before 3, 0 before 4, 1 before 3, 1 before 4, 2 before 4"
            " (and 4 of a step before the next on one hand)") in out.stdout
    shown = json.loads(semrob_cli("task", "show", "MakingPancakes", "--format", "json",
                                  kb=kb_dir).stdout)
    assert [s["activity"].rsplit("#")[1] for s in shown["steps"]] == [
        "CrackingAnEgg", "MixFlourAndMilk", "MixEggAndDough", "PourDoughOntoPancakeMaker",
        "FlippingAPancake"]
    assert shown["provenance"]["plan"] == PANCAKE + "MakingPancakes"
    plan_file = tmp_path / "pancakes.owl"
    assert semrob_cli("task", "export-plan", "MakingPancakes", "--out", str(plan_file),
                      kb=kb_dir).returncode == 0
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.tasks.plans import read_plan
    with KnowledgeBase.in_memory() as kb:
        kb.load([plan_file, knowrob_owl])
        again = read_plan(kb, vocab.TASK + "MakingPancakes/plan")
    assert again.total and [kb_step.rsplit("_", 1)[-1] for kb_step in again.steps] == [
        "CrackingAnEgg", "MixFlourAndMilk", "MixEggAndDough", "PourDoughOntoPancakeMaker",
        "FlippingAPancake"]


def test_a_task_doing_one_activity_twice_exports_as_a_plan(tmp_path, memory_kb):
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.tasks.plans import read_plan
    from semrob.workflows.tasks import export_plan
    twice = Task.sequence("Pack_Two", [Step.of(a) for a in ("Reach", "Take", "Reach", "Take")])
    path = tmp_path / "two.owl"
    path.write_bytes(export_plan(twice))
    with KnowledgeBase.in_memory() as kb:
        kb.load_semrob_ontology()
        kb.load([path])
        back = read_plan(kb, vocab.TASK + "Pack_Two/plan")
        assert back.total and len(back.steps) == 4
        assert [kb.subsumes(s, S + a) for s, a in zip(back.steps, ("Reach", "Take", "Reach",
                                                                   "Take"))] == [True] * 4


def test_an_exported_plan_imports_back_as_the_same_task(tmp_path):
    from semrob.workflows.tasks import export_plan, import_plan
    task = Task("Place_Fruit_inBox", (
        Step.of("Take", "right_hand", object_in_hand="Fruit"),
        Step.of("PutSomethingSomewhere", "right_hand", object_in_hand="Fruit", target="Box"),
        Step.of("Release", object_in_hand="Fruit"), Step.of("Reach", "left_hand",
                                                             acted_on="Orange")),
        before=((0, 1), (1, 2), (0, 3)))
    path = tmp_path / "plan.owl"
    path.write_bytes(export_plan(task))
    back, total = import_plan([path], vocab.TASK + "Place_Fruit_inBox/plan", name="Again")
    # Activities (not the plan's minted step classes), roles and hands come back, in order.
    assert back.steps == task.steps and set(back.before) == set(task.before) and not total


# --- the CLI --------------------------------------------------------------------------------
def test_cli_records_edits_lists_shows_and_runs(packing, kb_dir):
    _, model_path, demo, _ = packing
    assert semrob_cli("task", "start", "Pick_Fruit", kb=kb_dir).returncode == 0
    added = semrob_cli("task", "add", "Reach", "something=semrob:Something", kb=kb_dir)
    assert added.stdout.strip() == "step 0: semrob:Reach(acted_on=semrob:Something)"
    semrob_cli("task", "add", "Idle", kb=kb_dir)
    edited = semrob_cli("task", "edit", "--delete", "1", kb=kb_dir)  # the draft
    assert edited.returncode == 0 and "1:" not in edited.stdout
    stopped = semrob_cli("task", "stop", kb=kb_dir)
    assert stopped.stdout.strip() == "saved Pick_Fruit version 1 (1 step)"
    recorded = semrob_cli("task", "record", "Place_Fruit_inBox", "--from", str(demo),
                          "--model", str(model_path), "--start", "2.6", "--end", "6.2",
                          kb=kb_dir)
    assert recorded.returncode == 0, recorded.stderr
    assert "0: semrob:Take(object_in_hand=semrob:Something)" in recorded.stdout
    # A mark past the end: one line that says where nothing was seen.
    empty = semrob_cli("task", "record", "Nothing", "--from", str(demo), "--model",
                       str(model_path), "--start", "500", kb=kb_dir)
    assert empty.returncode == 1 and empty.stderr.strip().endswith(
        "no activity recognised after 500 s"), empty.stderr
    provenance = json.loads(semrob_cli("task", "show", "Place_Fruit_inBox", "--format", "json",
                                       kb=kb_dir).stdout)["provenance"]
    assert provenance["model"] == str(model_path.resolve())
    assert provenance["demonstration"] == str(demo) and 2.0 < provenance["start"] < 6.2
    listed = semrob_cli("task", "list", kb=kb_dir).stdout.splitlines()
    assert [line.split("\t")[:3] for line in listed] == [["Pick_Fruit", "v1", "1 step"],
                                                         ["Place_Fruit_inBox", "v1", "3 steps"]]
    assert semrob_cli("task", "list", "--involving", "semrob:Reach",
                      kb=kb_dir).stdout.split("\t")[0] == "Pick_Fruit"
    prolog = semrob_cli("task", "show", "Pick_Fruit", "--format", "prolog", kb=kb_dir).stdout
    assert "task_step('Pick_Fruit', 0, 'http://semrob.org/ontology/semrob.owl#Reach')." in prolog
    # Plain swipl loads the facts of a many-step task without a warning.
    facts = kb_dir.parent / "place.pl"
    facts.write_text(semrob_cli("task", "show", "Place_Fruit_inBox", "--format", "prolog",
                                kb=kb_dir).stdout)
    loaded = subprocess.run(["swipl", "-q", "-g", f"consult('{facts}'), halt"],
                            capture_output=True, text=True, timeout=60)
    assert loaded.returncode == 0 and "Warning" not in loaded.stderr, loaded.stderr
    turtle = semrob_cli("task", "show", "Pick_Fruit", "--format", "turtle", kb=kb_dir).stdout
    assert "semrob:Task" in turtle and "semrob:stepActivity semrob:Reach" in turtle
    ran = semrob_cli("task", "run", "Place_Fruit_inBox", "--bind", "something=orange_1",
                     "--bind", "somewhere=box_1", "--scene", str(demo), kb=kb_dir)
    assert ran.returncode == 0, ran.stderr
    assert ran.stdout.count("finished") == 3 and "grasp(object_in_hand=orange_1)" in ran.stdout
    failed = semrob_cli("task", "run", "Place_Fruit_inBox", "--bind", "something=orange_1",
                        "--bind", "somewhere=box_1", "--scene", str(demo), "--fail", "1",
                        kb=kb_dir)
    assert failed.returncode == 1 and "failed" in failed.stdout and "skipped" in failed.stdout
    assert failed.stderr.strip() == ("semrob: error: Place_Fruit_inBox: step 1 failed; 1 "
                                     "step(s) depending on it were skipped")
    assert semrob_cli("task", "edit", "Place_Fruit_inBox", "--relabel", "0=Reach",
                      kb=kb_dir).returncode == 0
    shown = semrob_cli("task", "show", "Place_Fruit_inBox", "--version", "1", kb=kb_dir).stdout
    assert "0: semrob:Take" in shown  # the earlier version is kept
    assert semrob_cli("task", "rename", "Pick_Fruit", "Pick", kb=kb_dir).returncode == 0
    assert semrob_cli("task", "delete", "Pick", kb=kb_dir).returncode == 0


def _nquads(kb_dir: Path) -> str:
    out = semrob_cli("export", "--format", "nquads", "-", kb=kb_dir)
    assert out.returncode == 0, out.stderr
    return out.stdout


CYCLE = """<?xml version="1.0"?>
<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#"
         xmlns:owl="http://www.w3.org/2002/07/owl#"
         xmlns:rdfs="http://www.w3.org/2000/01/rdf-schema#"
         xmlns:knowrob="http://knowrob.org/kb/knowrob.owl#">
  <owl:Class rdf:about="http://example.org/plan#Loop">
    <rdfs:subClassOf><owl:Restriction><owl:onProperty rdf:resource="http://knowrob.org/kb/knowrob.owl#subAction"/>
      <owl:someValuesFrom rdf:resource="http://example.org/plan#A"/></owl:Restriction></rdfs:subClassOf>
    <rdfs:subClassOf><owl:Restriction><owl:onProperty rdf:resource="http://knowrob.org/kb/knowrob.owl#subAction"/>
      <owl:someValuesFrom rdf:resource="http://example.org/plan#B"/></owl:Restriction></rdfs:subClassOf>
    <rdfs:subClassOf><owl:Restriction><owl:onProperty rdf:resource="http://knowrob.org/kb/knowrob.owl#orderingConstraints"/>
      <owl:hasValue rdf:resource="http://example.org/plan#o1"/></owl:Restriction></rdfs:subClassOf>
    <rdfs:subClassOf><owl:Restriction><owl:onProperty rdf:resource="http://knowrob.org/kb/knowrob.owl#orderingConstraints"/>
      <owl:hasValue rdf:resource="http://example.org/plan#o2"/></owl:Restriction></rdfs:subClassOf>
  </owl:Class>
  <owl:Class rdf:about="http://example.org/plan#A"/>
  <owl:Class rdf:about="http://example.org/plan#B"/>
  <rdf:Description rdf:about="http://example.org/plan#o1">
    <knowrob:occursBeforeInOrdering rdf:resource="http://example.org/plan#A"/>
    <knowrob:occursAfterInOrdering rdf:resource="http://example.org/plan#B"/>
  </rdf:Description>
  <rdf:Description rdf:about="http://example.org/plan#o2">
    <knowrob:occursBeforeInOrdering rdf:resource="http://example.org/plan#B"/>
    <knowrob:occursAfterInOrdering rdf:resource="http://example.org/plan#A"/>
  </rdf:Description>
</rdf:RDF>
"""

BAD = {
    "unknown task": (["task", "show", "Nope"], "no task named 'Nope'"),
    "unknown task to run": (["task", "run", "Nope"], "no task named 'Nope'"),
    "duplicate name": (["task", "rename", "Pick_Fruit", "Place_Fruit_inBox"],
                       "a task named 'Place_Fruit_inBox' exists already"),
    "duplicate start": (["task", "start", "Pick_Fruit"], "exists already"),
    "unknown role": (["task", "run", "Place_Fruit_inBox", "--bind", "colour=red"],
                     "unknown role 'colour'"),
    "hammer for a fruit": (["task", "run", "Place_Fruit_inBox", "--bind",
                            "something=semrob:HammerTool"], ": HammerTool does not fit role"),
    "unknown object": (["task", "run", "Place_Fruit_inBox", "--bind", "something=unicorn_9"],
                       "unknown object 'unicorn_9'"),
    "plan not in the file": (["task", "import-plan", "{cycle}", "--plan",
                              "http://example.org/plan#Absent"], "plan#Absent"),
    "ordering cycle": (["task", "import-plan", "{cycle}", "--plan",
                        "http://example.org/plan#Loop"], "cycle"),
    "bad binding syntax": (["task", "run", "Place_Fruit_inBox", "--bind", "something"],
                           "expected ROLE=VALUE"),
    "bad edit": (["task", "edit", "Place_Fruit_inBox", "--delete", "9"], "no step 9"),
    "stop without start": (["task", "stop"], "no task is being recorded"),
    "bad task name": (["task", "start", "two words"], "cannot name a graph"),
    "empty task name": (["task", "start", ""], "empty name"),
    "empty imported name": (["task", "import-plan", "{cycle}", "--plan",
                             "http://example.org/plan#Absent", "--name", ""], "empty name"),
    "edit to no steps": (["task", "edit", "Place_Fruit_inBox", "--delete", "0"],
                         "would have no steps"),
    "edit nothing": (["task", "edit", "Place_Fruit_inBox"], "nothing to edit"),
    "delete one step twice": (["task", "edit", "Pick_Fruit", "--delete", "0", "--delete", "0"],
                              "step 0 is given twice"),
    "role given twice": (["task", "run", "Place_Fruit_inBox", "--bind", "something=orange_1",
                          "--bind", "something=orange_2"], "role 'something' is given twice"),
    "start at no time": (["task", "record", "T", "--from", "x", "--model", "m.json", "--start",
                          "nan"], "--start: nan is not a time"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_cli_bad_input_is_one_line_and_leaves_the_store_unchanged(case, kb_dir, tmp_path):
    fruit = Task.sequence("Place_Fruit_inBox", [Step.of("Take", object_in_hand="Fruit")])
    from semrob.kb.knowledge_base import KnowledgeBase
    with KnowledgeBase.open(kb_dir) as kb:
        TaskStore(kb).save(fruit)
        TaskStore(kb).save(Task.sequence("Pick_Fruit", [Step.of("Reach", acted_on="Fruit")]))
    cycle = tmp_path / "cycle.owl"
    cycle.write_text(CYCLE)
    args, message = BAD[case]
    before = _nquads(kb_dir)
    out = semrob_cli(*[a.format(cycle=cycle) for a in args], kb=kb_dir)
    assert out.returncode == 1, out.stdout
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("semrob: error:") and message in lines[0], \
        out.stderr
    assert _nquads(kb_dir) == before


def test_the_task_index_follows_every_write_and_survives_reopening(tmp_path):
    from semrob.kb.knowledge_base import KnowledgeBase
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.load_semrob_ontology()
        store = TaskStore(kb)
        store.save(PLACE)
        store.save(Task.sequence("Pack_Oranges", [Step.of("Take", object_in_hand="Orange")]))
        assert [t.name for t in store.list()] == ["Pack_Oranges", "Place_Fruit_inBox"]
    assert (path / "cache" / "tasks.index").is_file()
    with KnowledgeBase.open(path) as kb:  # the index comes from its cache, of this generation
        store = TaskStore(kb)
        assert store.involving("semrob:Fruit") == ["Pack_Oranges"]
        # A write the index cannot follow quad by quad (a SPARQL update) makes it rebuild.
        kb.update(f"DROP GRAPH <{vocab.task_graph('Pack_Oranges')}/v1>")
        assert [t.name for t in store.list()] == ["Place_Fruit_inBox"]
        assert store.involving("semrob:Fruit") == []
        store.save(PLACE.without(0))
    with KnowledgeBase.open(path) as kb:
        assert [(t.name, t.version, t.steps) for t in TaskStore(kb).list()] == [
            ("Place_Fruit_inBox", 2, 2)]


def test_every_role_of_a_step_is_bound_and_checked_not_only_the_primitive_s(memory_kb):
    cut = Task.sequence("Cut_Bread", [Step.of("Cut", tool="Knife", acted_on="Bread",
                                              object_in_hand="Knife")])
    scene = {"bread_1": S + "Bread", "knife_1": S + "Knife", "spoon_1": S + "Spoon"}
    plan = instantiate(memory_kb, cut, scene=scene)
    assert dict(plan.actions[0].arguments) == {"object_in_hand": "knife_1",
                                                "acted_on": "bread_1", "tool": "knife_1"}
    with pytest.raises(BindingError, match="spoon_1 .Spoon. does not fit role tool"):
        instantiate(memory_kb, cut, {"tool": "spoon_1"}, scene=scene)
    # A scene object already filling one role of the step is not taken for another.
    put = Task.sequence("Put", [Step.of("PutSomethingSomewhere", object_in_hand="Something",
                                        target="Something")])
    plan = instantiate(memory_kb, put, {"something": "orange_1"},
                       scene={"orange_1": S + "Orange", "plate_1": S + "Plate"})
    assert dict(plan.actions[0].arguments) == {"object_in_hand": "orange_1",
                                                "target": "plate_1"}


def test_a_step_that_is_not_there_is_named_with_the_steps_that_are():
    from semrob.errors import ValidationError
    from semrob.tasks.model import Step, Task
    for steps, held in [((), "no steps yet"), ((Step.of("Reach"),), "step 0 only"),
                        ((Step.of("Reach"), Step.of("Take")), "steps 0-1")]:
        with pytest.raises(ValidationError, match=f"no step 9; the task has {held}"):
            Task("T", steps).moved(9, 0)
