"""``semrob demo``: the main job, end to end on a fresh knowledge base.

1. A knowledge base with semrob's ontology and its KnowRob alignment.
2. Stand-in demonstrations (sandwich, pancake, packing oranges), generated from a seed.
3. The two-step activity recogniser learned from three of them, objects generalised to
   Something; its rules exported as a Prolog module and stored as RDF in the knowledge base.
4. Held-out demonstrations recognised online from perceived states, and the packing-oranges
   transfer with no retraining; the accuracy table beside the published figures.
5. The rules, one explanation (an object never seen in training, understood through the
   taxonomy), the Prolog path agreeing with the compiled one, and the figures.
6. The packing-oranges tasks recorded, bound (something = orange, somewhere = box) and run.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from semrob import vocab
from semrob.errors import PrologError, ValidationError
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.staging import staged_for

TRAIN = (("sandwich", "s1-normal"), ("sandwich", "s2-normal"), ("pancake", "s1-normal"))
# With the published figure of the same protocol, where there is one: the stand-in pancake
# recording holds both a pour (published 84.42) and a flip (79.18), and the four published
# packing figures are of other demonstrations, so packing compares as an average (83.15).
HELD_OUT = (("sandwich", "s3-normal", 0.9064), ("sandwich", "s1-rolling", 0.9432),
            ("sandwich", "s2-left", 0.7541), ("pancake", "s2-normal", None),
            ("packing", "s1-normal", None), ("packing", "s2-normal", None),
            ("packing", "s3-normal", None))
PACKING_PUBLISHED_AVERAGE = 0.8315
MODEL_NAME = "demo-activities"


# What a demo folder holds. The stamp marks a folder the demo made: only such a folder is ever
# cleared, so a knowledge base of the user's is never mistaken for the demo's.
DEMO_ENTRIES = frozenset({"kb", "demonstrations", "figures", "model.json", "rules.pl"})
STAMP = ".semrob-demo"


def prepare(path: Path) -> None:
    """Make ``path`` ready for a fresh run: create it, or clear what an earlier demo wrote.

    An empty or new folder is stamped as the demo's; a folder without the stamp that holds
    anything is refused, so nothing of the user's is ever removed or overwritten.
    """
    import shutil
    if path.exists() and not path.is_dir():
        raise ValidationError("is a file, not a folder for the demo", where=str(path))
    if path.is_dir() and any(path.iterdir()):
        if not (path / STAMP).is_file():
            raise ValidationError("holds files an earlier demo did not write (no "
                                  f"{STAMP}); give another --out", where=str(path))
        foreign = sorted(e.name for e in path.iterdir()
                         if e.name not in DEMO_ENTRIES | {STAMP}
                         and staged_for(e.name) not in DEMO_ENTRIES)
        if foreign:
            raise ValidationError(f"holds {foreign[0]!r}, which the demo did not write; give "
                                  "another --out", where=str(path))
        if (path / "kb").exists():
            shutil.rmtree(path / "kb")
    path.mkdir(parents=True, exist_ok=True)
    (path / STAMP).write_text("written by `semrob demo`: it may clear this folder's kb\n",
                              encoding="utf-8")


def run(path: Path, say: Callable[[str], None]) -> None:
    """Build a knowledge base under ``path`` and run the whole job, printing as it goes."""
    from semrob.datasets import standin
    from semrob.export.activity_rdf import model_quads
    from semrob.export.prolog_rules import MODULE, to_prolog
    from semrob.infer.comanipulation import DependencyDisplay, dependency_table
    from semrob.infer.displays import RecognitionTimelineDisplay, confusion_figure
    from semrob.infer.online import explain, rule_text
    from semrob.infer.recognise import CompiledRecogniser, recognise_prolog
    from semrob.workflows import activity as wa

    path.mkdir(parents=True, exist_ok=True)
    data_dir, figures = path / "demonstrations", path / "figures"
    with KnowledgeBase.open(path / "kb", create=True) as kb:
        report = kb.load_semrob_ontology()
        say(f"knowledge base: {path / 'kb'} ({len(kb)} triples: "
            + ", ".join(report.ontologies) + ")")
        # semrob's superclasses of Bread, the most specific first (fewest classes below it).
        chain = sorted((c for c in kb.ancestors("semrob:Bread") if c.startswith(vocab.SEMROB)),
                       key=lambda c: len(kb.descendants(c)))
        say("what the ontology knows of bread: semrob:Bread ⊑ "
            + " ⊑ ".join(vocab.compact(c) for c in chain))
        sets: dict[str, dict[str, Path]] = {}
        for scenario in sorted({s for s, *_ in TRAIN + HELD_OUT}):
            sets[scenario] = {f.name: f for f in standin.generate_set(
                scenario, data_dir / scenario, seed=1)}
        say(f"demonstrations: {sum(map(len, sets.values()))} stand-in recordings in {data_dir}")

        model = wa.learn(kb, [sets[s][n] for s, n in TRAIN])
        model.save(path / "model.json")
        rules_path = path / "rules.pl"
        rules_path.write_text(to_prolog(model), encoding="utf-8")
        kb.replace_graph(vocab.model_graph(MODEL_NAME), model_quads(model, MODEL_NAME))
        say(f"learned from {', '.join(f'{s}/{n}' for s, n in TRAIN)}; rules in {rules_path}, "
            f"RDF in {vocab.compact(vocab.model_graph(MODEL_NAME))}")
        say("")
        say("Rules (objects generalised to Something before training)")
        for rule in model.rules_:
            say(f"  {rule.step:<8} {rule_text(rule)}")
        say("")

        say("Online recognition of held-out demonstrations (perceived states, both hands)")
        say(f"  {'demonstration':<22} {'semrob':>7}  {'published':>9}")
        truth, recognised, timeline, packing = [], [], None, []
        for scenario, name, paper in HELD_OUT:
            result = wa.recognise(kb, model, sets[scenario][name], perceived=True, online=True)
            note = ("  (transfer, no retraining)" if scenario == "packing" else
                    "  (pour and flip)" if scenario == "pancake" else "")
            published = "—" if paper is None else f"{100 * paper:.2f}"
            say(f"  {scenario + '/' + name:<22} {100 * result.overall_accuracy:7.2f}  "
                f"{published:>9}{note}")
            if scenario == "packing":
                packing.append(result.overall_accuracy)
            for hand in result.activities:
                truth.append(result.labels[hand])
                recognised.append(result.activities[hand])
            timeline = timeline or (f"{scenario}/{name}", result)
        say(f"  {'packing average':<22} {100 * float(np.mean(packing)):7.2f}  "
            f"{100 * PACKING_PUBLISHED_AVERAGE:9.2f}")
        say("")

        compiled = CompiledRecogniser(model, kb.taxonomy)
        bread, knife = vocab.SEMROB + "Bread", vocab.SEMROB + "Knife"
        orange, maker = vocab.SEMROB + "Orange", vocab.SEMROB + "PancakeMaker"
        pitcher, cup, spoon = (vocab.SEMROB + c for c in ("Pitcher", "Cup", "Spoon"))
        say("Why? (an orange, a pitcher, a cup and a spoon were never seen in training)")
        say("  " + explain(compiled, "move", orange, "none").text())
        say("  " + explain(compiled, "tool_use", bread, knife).text())
        say("  " + explain(compiled, "tool_use", maker, pitcher).text())
        say("  " + explain(compiled, "tool_use", cup, spoon).text())
        rows = [("move", orange, "none"), ("not_move", "none", orange),
                ("move", "none", orange), ("move", "none", "none"),
                ("tool_use", bread, knife), ("tool_use", maker, pitcher),
                ("tool_use", cup, spoon)]
        engine = kb.prolog
        loaded = engine.consult(rules_path)
        if not loaded.ok:
            raise PrologError(loaded.errors[0].message, where=str(rules_path))
        by_prolog = recognise_prolog(engine, MODULE, *zip(*rows))
        by_arrays = compiled.recognise(*map(list, zip(*rows))).activity
        say("  Prolog and compiled paths agree on "
            f"{int(np.sum(by_prolog == by_arrays))}/{len(rows)} states: "
            + ", ".join(str(a) for a in by_prolog))
        say("")

        figures.mkdir(parents=True, exist_ok=True)
        name, result = timeline
        table = dependency_table(result.segments)
        before = [line for line in table.lines() if line.startswith("constraint before")]
        say(f"Execution constraints from {name}'s dependency table ({len(table.steps)} steps, "
            f"{len(table.constraints)} constraints; `activity recognise --dependencies` lists "
            "them all), those that order the hands:")
        for line in before:
            say("  " + line.split(": ", 1)[1])
        say("")
        written = [
            RecognitionTimelineDisplay.from_recognition(
                result.times, result.labels, result.activities,
                title=f"{name}: annotated against recognised").savefig(figures / "timeline.png"),
            _save(confusion_figure(np.concatenate(truth), np.concatenate(recognised)),
                  figures / "confusion.png"),
            DependencyDisplay.from_table(table).savefig(figures / "dependencies.png"),
        ]
        say("figures: " + ", ".join(str(p) for p in written))
        say("")
        _tasks(kb, model, sets["packing"]["s1-normal"], say)


def _tasks(kb: KnowledgeBase, model, demo: Path, say: Callable[[str], None]) -> None:
    """Method §1's task generator on the packing demonstration, then the robot runs it."""
    from semrob.tasks.execution import SimulatedExecutor, instantiate
    from semrob.tasks.store import TaskStore
    from semrob.workflows import activity as wa
    from semrob.workflows.tasks import record_demonstration, scene_of

    segments = [s for s in wa.recognise(kb, model, demo, perceived=True,
                                        online=True).segments["right_hand"]
                if s.activity != "Idle"]
    # The user's marks: around the first reach, then from the take to the release.
    reach = next(s for s in segments if s.activity == "Reach")
    take = next(s for s in segments if s.activity == "Take" and s.start >= reach.end)
    release = next(s for s in segments if s.activity == "Release" and s.start >= take.end)
    store = TaskStore(kb)
    say(f"Tasks recorded from {demo.parent.name}/{demo.name} (objects generalised to "
        "Something)")
    for name, start, end in (("Pick_Fruit", reach.start, reach.end),
                             ("Place_Fruit_inBox", take.start, release.end)):
        saved = store.save(record_demonstration(kb, model, demo, name, start=start, end=end))
        steps = ", ".join(_step_text(s) for s in saved.steps)
        say(f"  {name} = [{steps}]  ({start:.2f}-{end:.2f} s, version {saved.version})")
    found = ", ".join(store.involving("semrob:Reach"))
    say(f"  tasks that involve a kind of Reach: {found}")
    say("  Prolog: ?- task_step('Place_Fruit_inBox', I, A).  " + ", ".join(
        f"{a['I']}: {vocab.compact(a['A'])}"
        for a in sorted(kb.ask("task_step('Place_Fruit_inBox', I, A)"), key=lambda a: a["I"])))
    say("")
    scene = scene_of(kb, demo)
    bindings = {"something": "orange_1", "somewhere": "box_1"}
    say("Run on the simulated robot with something = orange_1 (an Orange), somewhere = box_1 "
        "(a Box)")
    for name in ("Pick_Fruit", "Place_Fruit_inBox"):
        task = store.get(name)
        plan = instantiate(kb, task, {k: v for k, v in bindings.items()
                                      if k == "something" or name != "Pick_Fruit"},
                           scene=scene)
        log = SimulatedExecutor().run(plan)
        for event in log.events:
            if event.state != "running":
                say(f"  {name}: {event.text()}")
        say(f"  {name}: {'done' if log.ok else 'FAILED'}")


def _step_text(step) -> str:
    roles = ", ".join(vocab.compact(v).split(":")[-1] for _, v in step.roles)
    return f"{step.activity.rsplit('#', 1)[-1]}({roles})"


def _save(figure, path: Path) -> Path:
    figure.savefig(path)
    return path
