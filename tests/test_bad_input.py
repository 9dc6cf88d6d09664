"""Bad input to the commands: one line, a non-zero exit, nothing changed.

Each case runs the real ``semrob`` console script; "nothing changed" is checked byte for byte
on the files and on the knowledge base's N-Quads.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from semrob.datasets import standin
from semrob.datasets.demonstration import read_truth

from conftest import fingerprint, learned_kb, one_error_line, semrob_cli


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    """A knowledge base with a model stored, its model and rules files, two demonstrations."""
    root = tmp_path_factory.mktemp("bad")
    sandwich = standin.generate("sandwich", root / "sandwich", seed=3)
    pancake = standin.generate("pancake", root / "pancake", seed=4)
    return {**learned_kb(root, sandwich), "sandwich": sandwich, "pancake": pancake}


def _state(learned) -> tuple:
    kb = learned["kb"]
    return (fingerprint(learned["model"], learned["rules"]),
            semrob_cli("export", "-", "--format", "nquads", kb=kb).stdout)


def test_an_output_that_cannot_be_written_changes_no_file_and_no_graph(learned, tmp_path):
    before = _state(learned)
    demo, model, kb = str(learned["sandwich"]), str(learned["model"]), learned["kb"]
    for outputs in (["--out", model, "--rules", str(tmp_path / "no" / "rules.pl")],
                    ["--out", str(tmp_path / "no" / "m.json"), "--rules",
                     str(learned["rules"])],
                    ["--out", str(tmp_path), "--rules", str(learned["rules"])]):
        result = semrob_cli("activity", "learn", demo, *outputs, "--store", "kitchen", kb=kb)
        one_error_line(result)
        assert _state(learned) == before
    assert not list(learned["root"].glob("*.part")) and not list(tmp_path.parent.glob("*.part"))
    truth = read_truth(learned["pancake"])
    pour = next(s for s in truth.activities["annotator1"] if s[3] == "Pour")
    result = semrob_cli("label", str(learned["pancake"]), "--model", model, "--hand", pour[0],
                        "--from", str(pour[1]), "--to", str(pour[2]), "--activity", "Pour",
                        "--rules", str(tmp_path / "no" / "rules.pl"), kb=kb)
    one_error_line(result, "rules.pl")
    assert _state(learned) == before


def test_bad_model_files_are_one_line_naming_the_file(learned, tmp_path):
    doc = json.loads(learned["model"].read_text())
    cases = {
        "list.json": [1, 2],
        "motion.json": {**doc, "rules": [{**doc["rules"][0],
                                          "conditions": {"motion": ["fly"]}}]},
        "step.json": {**doc, "rules": [{**doc["rules"][0], "step": "weird"}]},
        "level.json": {**doc, "level": "http://semrob.org/ontology/semrob.owl#Flubber"},
        "class.json": {**doc, "rules": [{**doc["rules"][0], "conditions": {
            "motion": ["move"], "in_hand": ["http://semrob.org/ontology/semrob.owl#Flubber"]}}]},
    }
    words = {"list.json": "not a semrob-activity-model",
             "motion.json": '"fly" is no motion', "step.json": 'not "weird"',
             "level.json": "Flubber", "class.json": "Flubber"}
    for name, content in cases.items():
        path = tmp_path / name
        path.write_text(json.dumps(content))
        result = semrob_cli("activity", "recognise", str(learned["sandwich"]), "--model",
                            str(path))
        one_error_line(result, str(path), words[name])


def _copy(demo: Path, to: Path) -> Path:
    shutil.copytree(demo, to)
    return to


@pytest.mark.parametrize("old, new, words", [
    (",knife_1,", ",spoon_9,", ("spoon_9", "states.csv:", "does not declare")),
    ("\n0,left_hand,", "\n0,third_hand,", ("third_hand", "states.csv:2")),
    (",move,", ",fly,", ("'fly'", "states.csv:")),
    ("\n0.01,right_hand,", "\n0.015,right_hand,", ("other frames",)),
    (",right_hand,", ",left_hand,", ("time goes backwards", "for left_hand")),
    ("\n0.02,left_hand,", "\n0.005,left_hand,", ("states.csv:4", "time goes backwards",
                                                  "0.005 after 0.01")),
])
def test_ground_truth_states_that_name_what_the_manifest_does_not_are_refused(
        learned, tmp_path, old, new, words):
    demo = _copy(learned["sandwich"], tmp_path / "demo")
    states = demo / "truth" / "states.csv"
    text = states.read_text()
    assert old in text
    states.write_text(text.replace(old, new, 1))
    before = _state(learned)
    for command in (["activity", "learn", str(demo), "--out", str(learned["model"]),
                     "--store", "kitchen"],
                    ["activity", "recognise", str(demo), "--truth", "--model",
                     str(learned["model"])]):
        one_error_line(semrob_cli(*command, kb=learned["kb"]), *words)
    assert _state(learned) == before


def test_truth_without_a_hand_or_with_a_segment_ending_before_it_starts_is_refused(
        learned, tmp_path):
    demo = _copy(learned["sandwich"], tmp_path / "demo")
    states = demo / "truth" / "states.csv"
    states.write_text("".join(line for line in states.read_text().splitlines(keepends=True)
                              if ",right_hand," not in line))
    one_error_line(semrob_cli("datasets", "validate", str(demo.parent)), "no states of right_hand")
    demo = _copy(learned["sandwich"], tmp_path / "demo2")
    activities = demo / "truth" / "activities.csv"
    lines = activities.read_text().splitlines()
    hand, start, end, activity = lines[1].split(",")
    lines[1] = ",".join([hand, end, start, activity])
    activities.write_text("\n".join(lines) + "\n")
    one_error_line(semrob_cli("activity", "learn", str(demo), "--out", str(tmp_path / "m.json")),
              "activities.csv:2", "before it starts")


def test_activities_must_be_kinds_of_action(learned, tmp_path):
    truth = read_truth(learned["pancake"])
    pour = next(s for s in truth.activities["annotator1"] if s[3] == "Pour")
    model = tmp_path / "model.json"
    shutil.copy(learned["model"], model)
    before = fingerprint(model)
    span = ["--hand", pour[0], "--from", str(pour[1]), "--to", str(pour[2])]
    knife = semrob_cli("label", str(learned["pancake"]), "--model", str(model), *span,
                       "--activity", "semrob:Knife")
    one_error_line(knife, "semrob:Knife is not a kind of semrob:Action")
    assert fingerprint(model) == before
    wrong_hand = semrob_cli("label", str(learned["pancake"]), "--model", str(model), "--hand",
                            "right", *span[2:], "--activity", "Pour")
    one_error_line(wrong_hand, "no hand 'right'; its hands: left_hand, right_hand")
    assert fingerprint(model) == before
    # A prefixed name is the same activity, and the rules that learned it are printed.
    added = semrob_cli("label", str(learned["pancake"]), "--model", str(model), *span,
                       "--activity", "semrob:Pour")
    assert added.returncode == 0 and "granular:" in added.stdout and "→ Pour" in added.stdout
    # A segment where no state is a granular activity cannot be Pour.
    one_error_line(semrob_cli("label", str(learned["pancake"]), "--model", str(model), "--hand",
                         pour[0], "--from", "0", "--to", "0.3", "--activity", "Pour"),
              "granular activity by the basic rules")
    demo = _copy(learned["sandwich"], tmp_path / "demo")
    activities = demo / "truth" / "activities.csv"
    activities.write_text(activities.read_text().replace(",Cut", ",Flubbering", 1))
    one_error_line(semrob_cli("activity", "learn", str(demo), "--out", str(tmp_path / "m.json")),
              "Flubbering")
    assert not (tmp_path / "m.json").exists()


def test_an_activity_module_that_answers_for_too_few_states_is_refused(learned, tmp_path):
    rules = tmp_path / "short.pl"
    rules.write_text(":- module(short, [activity_batch/2]).\nactivity_batch(_, \"Idle\").\n")
    one_error_line(semrob_cli("activity", "recognise", str(learned["sandwich"]), "--rules",
                         str(rules)), "1 answers for")


def test_a_rules_file_that_would_act_on_the_machine_is_refused(learned, tmp_path):
    marker = tmp_path / "touched"
    exported = learned["rules"].read_text()
    cases = {
        # Consulting runs directives: this one would end semrob itself.
        "halts.pl": (exported.replace("\n\n", "\n:- initialization(halt).\n\n", 1),
                     "directive"),
        # Rules that look right but reach the shell when asked.
        "shells.pl": (exported.replace("batch_answers(Fields, Answers),",
                                       f"shell('touch {marker}'), batch_answers(Fields, Answers),"),
                      "sandboxed `shell"),
    }
    for name, (text, says) in cases.items():
        rules = tmp_path / name
        rules.write_text(text)
        result = semrob_cli("activity", "recognise", str(learned["sandwich"]), "--rules",
                            str(rules))
        one_error_line(result, name, says)
        assert not marker.exists()


def test_a_rules_file_that_exhausts_the_stack_is_one_short_line(learned, tmp_path):
    rules = tmp_path / "deep.pl"
    rules.write_text(":- module(deep, [activity_batch/2]).\n"
                     "activity_batch(S, A) :- grow(0, S, A).\n"
                     "grow(N, S, A) :- N1 is N + 1, grow(N1, S, A0), atom_concat(A0, x, A).\n")
    result = semrob_cli("activity", "recognise", str(learned["sandwich"]), "--rules",
                        str(rules))
    one_error_line(result, "deep:activity_batch/2", "Stack limit")
    assert len(result.stderr) < 300  # not the goals on the stack, with the whole input


def test_a_rules_file_not_utf8_is_one_line_without_prolog_warnings(learned, tmp_path):
    rules = tmp_path / "latin1.pl"
    rules.write_bytes(b":- module(latin1, [activity_batch/2]).\n% caf\xe9\n"
                      b"activity_batch(_, []).\n")
    result = semrob_cli("activity", "recognise", str(learned["sandwich"]), "--rules",
                        str(rules))
    one_error_line(result, "latin1.pl:2", "not UTF-8 text")  # one line: no "Warning:" from SWI


def test_learning_and_labelling_refuse_what_would_be_silently_wrong(learned, tmp_path):
    before = _state(learned)
    demo, kb = str(learned["sandwich"]), learned["kb"]
    out = str(tmp_path / "m.json")
    one_error_line(semrob_cli("activity", "learn", demo, "--out", out, "--store", "", kb=kb),
              "--store", "needs a name")
    one_error_line(semrob_cli("activity", "learn", demo, demo + "/", "--out", out, kb=kb),
              "given twice")
    one_error_line(semrob_cli("activity", "recognise", demo, "--model", str(tmp_path / "no.json")),
              "no.json", "no such model file")
    one_error_line(semrob_cli("label", demo, "--model", str(learned["model"]), "--hand",
                         "right_hand", "--from", "5", "--to", "4", "--activity", "Pour", kb=kb),
              "must end after it starts")
    # Annotations with their states missing are an error, not a recording without them.
    torn = _copy(learned["sandwich"], tmp_path / "torn")
    (torn / "truth" / "states.csv").unlink()
    one_error_line(semrob_cli("activity", "recognise", str(torn), "--model", str(learned["model"])),
              "torn", "no ground truth")
    assert not (tmp_path / "m.json").exists() and _state(learned) == before


def test_python_dash_m_runs_the_same_command_line():
    import subprocess
    import sys
    run = subprocess.run([sys.executable, "-m", "semrob", "--version"], capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0 and run.stdout.startswith("semrob, version")


def test_the_demo_never_removes_what_it_did_not_write(tmp_path):
    mine = tmp_path / "mine"
    (mine / "kb").mkdir(parents=True)
    (mine / "kb" / "thesis.txt").write_text("years of work")
    one_error_line(semrob_cli("demo", "--out", str(mine)), "no .semrob-demo")
    # A real knowledge base of the user's, in a folder of the demo's own shape.
    project = tmp_path / "project"
    assert semrob_cli("init", kb=project / "kb").returncode == 0
    before = semrob_cli("export", "-", "--format", "nquads", kb=project / "kb").stdout
    one_error_line(semrob_cli("demo", "--out", str(project)), "no .semrob-demo")
    assert semrob_cli("export", "-", "--format", "nquads", kb=project / "kb").stdout == before
    # A folder the demo stamped, where the user has since put something of theirs.
    stamped = tmp_path / "stamped"
    stamped.mkdir()
    (stamped / ".semrob-demo").write_text("")
    (stamped / "notes.txt").write_text("mine")
    one_error_line(semrob_cli("demo", "--out", str(stamped)), "notes.txt")
    (tmp_path / "afile").write_text("x")
    one_error_line(semrob_cli("demo", "--out", str(tmp_path / "afile")), "is a file")
    assert (mine / "kb" / "thesis.txt").read_text() == "years of work"
    assert (stamped / "notes.txt").read_text() == "mine"


def test_two_outputs_naming_one_file_are_refused_before_anything_is_written(learned, tmp_path):
    before = _state(learned)
    model = str(learned["model"])
    same = str(learned["root"] / "sub" / ".." / learned["model"].name)
    (learned["root"] / "sub").mkdir(exist_ok=True)
    for rules in (model, same):
        one_error_line(semrob_cli("activity", "learn", str(learned["sandwich"]), "--out", model,
                             "--rules", rules, "--store", "kitchen", kb=learned["kb"]),
                  "same file")
        assert _state(learned) == before
    one_error_line(semrob_cli("activity", "learn", str(learned["sandwich"]), "--out",
                         str(tmp_path / "nodir" / "m.json")), "m.json", "no such folder")
    assert not (tmp_path / "nodir").exists()


def test_usage_and_file_system_errors_are_one_line_too(tmp_path):
    one_error_line(semrob_cli("c45", "train", "x.arff", "-C", "0"), "semrob c45 train", "-C")
    one_error_line(semrob_cli("nosuch"), "nosuch")
    (tmp_path / "file").write_text("x")
    one_error_line(semrob_cli("datasets", "generate", "sandwich", "--out", str(tmp_path / "file")),
              "file")


def test_c45_errors_name_the_file_and_print_no_tree_first(tmp_path):
    train = tmp_path / "train.arff"
    train.write_text("@relation weather\n@attribute a {x,y}\n@attribute c {p,q}\n@data\n"
                     + "x,p\ny,q\n" * 5)
    empty = tmp_path / "empty.arff"
    empty.write_text("@relation weather\n@attribute a {x,y}\n@attribute c {p,q}\n@data\n")
    result = semrob_cli("c45", "train", str(train), "--test", str(empty))
    one_error_line(result, "empty.arff", "data section is empty")
    assert result.stdout == ""
    one_error_line(semrob_cli("c45", "train", str(tmp_path)), "is a folder")


# --- perception, datasets, knowledge base, tasks --------------------------------------------
def test_corrupt_demonstrations_and_feature_files_areone_error_line(learned, tmp_path, cy101_dir):
    from semrob.datasets import cy101
    demo = _copy(learned["sandwich"], tmp_path / "rate")
    manifest = demo / "demonstration.json"
    doc = json.loads(manifest.read_text())
    doc["sensors"][0]["rate_hz"] = "fast"
    manifest.write_text(json.dumps(doc))
    out = tmp_path / "states.csv"
    one_error_line(semrob_cli("perceive", str(demo), "--out", str(out)), "rate_hz must be a number",
              "demonstration.json")
    demo = _copy(learned["sandwich"], tmp_path / "bytes")
    mocap = demo / "mocap.csv"
    mocap.write_bytes(mocap.read_bytes().replace(b",", b",\xe9", 1))
    one_error_line(semrob_cli("perceive", str(demo), "--out", str(out)), "mocap.csv", "UTF-8")
    demo = _copy(learned["sandwich"], tmp_path / "one-frame")
    for sensor in json.loads((demo / "demonstration.json").read_text())["sensors"]:
        table = demo / sensor["file"]
        table.write_text("".join(table.read_text().splitlines(keepends=True)[:2]))
    one_error_line(semrob_cli("perceive", str(demo), "--out", str(out)), str(demo), "1 frame")
    root = tmp_path / "cy101"
    (root / cy101.FEATURES_DIR).mkdir(parents=True)
    for name in (cy101.OBJECTS_FILE, cy101.LABELS_FILE, cy101.PROPERTIES_FILE):
        shutil.copy(cy101_dir / name, root / name)
    feature = root / cy101.FEATURES_DIR / "lift_slow_haptics.txt"
    feature.write_bytes((cy101_dir / cy101.FEATURES_DIR / feature.name).read_bytes()
                        + b"\xff\xfe\x00garbage\n")
    one_error_line(semrob_cli("behaviour", "recognise", str(root), "--behaviour", "lift_slow",
                         "--modality", "haptics"), "lift_slow_haptics.txt", "UTF-8")
    assert not out.exists()


@pytest.mark.parametrize("setting, words", [
    ("order=0", "order"), ("order=2.5", "whole number"), ("min_duration=nan", "finite"),
    ("speed_threshold=nan", "finite"), ("skin_threshold=2", "skin_threshold"),
    ("cutoff_hz=0", "must be positive and below the Nyquist rate"),
    ("heading_cosine=2", "at most 1"), ("approach_speed=-1", "at least 0"),
])
def test_detector_settings_out_of_range_are_refused(learned, tmp_path, setting, words):
    out = tmp_path / "states.csv"
    one_error_line(semrob_cli("perceive", str(learned["sandwich"]), "--out", str(out), "--set",
                         setting), words)
    assert not out.exists()


def test_perceive_and_generate_fail_before_they_overwrite(learned, tmp_path):
    out = tmp_path / "states.csv"
    assert semrob_cli("perceive", str(learned["sandwich"]), "--out", str(out)).returncode == 0
    before = fingerprint(out)
    one_error_line(semrob_cli("perceive", str(learned["sandwich"]), "--out", str(out), "--figure",
                         str(tmp_path / "no" / "f.png")), "f.png")
    assert fingerprint(out) == before and not list(tmp_path.glob("*.part"))
    folder = tmp_path / "sets"
    assert semrob_cli("datasets", "generate", "sandwich", "--out", str(folder), "--seed", "2",
                      "--variation", "s1-normal").returncode == 0
    kept = fingerprint(folder / "s1-normal" / "mocap.csv")
    (folder / "s1-fast").write_text("x")
    one_error_line(semrob_cli("datasets", "generate", "sandwich", "--out", str(folder)), "s1-fast")
    assert fingerprint(folder / "s1-normal" / "mocap.csv") == kept
    assert sorted(p.name for p in folder.iterdir()) == ["s1-fast", "s1-normal"]
    one_error_line(semrob_cli("datasets", "generate", "sandwich", "--out", str(tmp_path / "n"),
                         "--seed", "-5"), "--seed")
    # Variations share names across scenarios: a pancake set must not land on a sandwich one,
    # nor any set on a folder of someone else's files.
    one_error_line(semrob_cli("datasets", "generate", "pancake", "--out", str(folder), "--variation",
                         "s1-normal"), "s1-normal", "holds a sandwich demonstration")
    assert fingerprint(folder / "s1-normal" / "mocap.csv") == kept
    mine = tmp_path / "mine" / "s1-normal"
    mine.mkdir(parents=True)
    (mine / "notes.txt").write_text("mine")
    one_error_line(semrob_cli("datasets", "generate", "sandwich", "--out", str(mine.parent)),
              "not a demonstration")
    assert sorted(p.name for p in mine.parent.iterdir()) == ["s1-normal"]
    # eval checks every folder it would write before it writes one, and its figures folder.
    evaluation = tmp_path / "eval"
    (evaluation / "packing" / "s1-normal").mkdir(parents=True)
    (evaluation / "packing" / "s1-normal" / "demonstration.json").write_text('{"mine": 1}')
    one_error_line(semrob_cli("eval", "--out", str(evaluation), "--figures", str(tmp_path / "f")),
              "packing", "not a demonstration")
    assert sorted(p.name for p in evaluation.iterdir()) == ["packing"]
    (tmp_path / "figures.png").write_text("x")
    one_error_line(semrob_cli("eval", "--figures", str(tmp_path / "figures.png")), "figures.png",
              "not a folder")


def test_export_and_query_refuse_what_they_cannot_give(learned, tmp_path):
    kb = learned["kb"]
    out = tmp_path / "out.ttl"
    out.write_text("keep")
    one_error_line(semrob_cli("export", str(out), "--graph", "graph:nonexistent", kb=kb),
              "no such graph")
    assert out.read_text() == "keep"
    one_error_line(semrob_cli("query", "SELECT * { ?s ?p ?o } LIMIT 2", "--format", "turtle", kb=kb),
              "results, not turtle")
    one_error_line(semrob_cli("query", "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o } LIMIT 1",
                         "--format", "json", kb=kb), "is RDF, not json")
    copy = tmp_path / "kb"
    shutil.copytree(kb, copy)  # the module's knowledge base stays as the other tests expect
    loaded = semrob_cli("load", str(_turtle(tmp_path)), kb=copy)
    assert loaded.returncode == 0 and loaded.stderr == ""


def _turtle(tmp_path: Path) -> Path:
    path = tmp_path / "extra.ttl"
    path.write_text("@prefix semrob: <http://semrob.org/ontology/semrob.owl#> .\n"
                    "semrob:extra_1 a semrob:Orange .\n")
    return path


def test_task_commands_refuse_what_is_not_an_activity_or_a_step(learned, tmp_path):
    kb = tmp_path / "kb"
    shutil.copytree(learned["kb"], kb)
    assert semrob_cli("task", "start", "R", kb=kb).returncode == 0
    one_error_line(semrob_cli("task", "add", "semrob:Knife", kb=kb), "not a kind of semrob:Action")
    assert semrob_cli("task", "add", "Reach", "something=semrob:Something", kb=kb).returncode == 0
    one_error_line(semrob_cli("task", "edit", "--relabel", "0=Knife", kb=kb), "semrob:Action")
    one_error_line(semrob_cli("task", "list", "--recent", "0", kb=kb), "--recent")
    assert semrob_cli("task", "stop", kb=kb).returncode == 0
    one_error_line(semrob_cli("task", "run", "R", "--fail", "9", "--bind",
                         "something=semrob:Orange", kb=kb), "no step 9")
    assert semrob_cli("task", "start", "Late", kb=kb).returncode == 0
    one_error_line(semrob_cli("task", "rename", "R", "Late", kb=kb), "being recorded")
    (kb / "task-draft.json").write_text("{bad")
    one_error_line(semrob_cli("task", "add", "Reach", kb=kb), "unreadable", "--discard")
    discarded = semrob_cli("task", "stop", "--discard", kb=kb)
    assert discarded.returncode == 0 and not (kb / "task-draft.json").exists()


def test_marks_and_files_that_cannot_be_are_named(learned, tmp_path):
    one_error_line(semrob_cli("perceive", str(tmp_path / "nowhere.avi"), "--out",
                         str(tmp_path / "s.csv")), "nowhere.avi", "no such video")
    kb = tmp_path / "kb"
    shutil.copytree(learned["kb"], kb)
    one_error_line(semrob_cli("task", "record", "X", "--from", str(learned["sandwich"]), "--model",
                         str(learned["model"]), "--start", "5", "--end", "2", kb=kb),
              "must come before the end mark")
    loaded = semrob_cli("load", str(_turtle(tmp_path)), kb=kb)
    assert loaded.returncode == 0 and "(1 new)" in loaded.stdout
    again = semrob_cli("load", str(_turtle(tmp_path)), kb=kb)
    assert again.returncode == 0 and "(0 new)" in again.stdout
