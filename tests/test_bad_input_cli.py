"""Bad input to the commands, second round: damaged knowledge bases, figures, labels, names.

As in test_bad_input.py, each case runs the real ``semrob`` console script and expects one
line naming where the problem is, exit status 1, and nothing changed on disk.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from pathlib import Path

import pytest

from semrob.datasets import standin

from conftest import fingerprint, learned_kb, one_error_line, semrob_cli


def _files(root: Path) -> dict[str, str]:
    """Every file under ``root`` and its hash, but for what each opening rewrites by design
    (the lock file's process id, RocksDB's own diagnostic LOG)."""
    return {str(p.relative_to(root)): hashlib.sha1(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()
            and p.name != "lock" and not p.name.startswith("LOG")}


S = "http://semrob.org/ontology/semrob.owl#"


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    """A knowledge base, two sandwich demonstrations and a pancake one, a model and rules."""
    root = tmp_path_factory.mktemp("badcli")
    train = standin.generate("sandwich", root / "train", seed=3)
    test = standin.generate("sandwich", root / "test", seed=5)
    pancake = standin.generate("pancake", root / "pancake", seed=4)
    return {**learned_kb(root, train), "train": train, "test": test, "pancake": pancake}


def _kb_copy(learned, to: Path) -> Path:
    shutil.copytree(learned["kb"], to)
    return to


def _recognise(learned, kb: Path, *extra: str):
    return semrob_cli("activity", "recognise", str(learned["test"]), "--model",
                      str(learned["model"]), *extra, kb=kb)


# --- damaged knowledge bases -----------------------------------------------------------------
@pytest.mark.parametrize("damage", ["garbage CURRENT", "no CURRENT", "truncated tables"])
def test_a_corrupt_store_is_one_line_and_left_as_it_is(learned, tmp_path, damage):
    kb = _kb_copy(learned, tmp_path / "kb")
    store = kb / "store"
    if damage == "garbage CURRENT":
        (store / "CURRENT").write_text("garbage\n")
    elif damage == "no CURRENT":
        (store / "CURRENT").unlink()
    else:
        for table in store.glob("*.sst"):
            table.write_bytes(table.read_bytes()[:10])
    before = _files(kb)
    for command in (["query", "ASK { ?s ?p ?o }"], ["activity", "recognise",
                                                   str(learned["test"]), "--model",
                                                   str(learned["model"])]):
        one_error_line(semrob_cli(*command, kb=kb), str(store), "triple store is")
        assert _files(kb) == before  # not repaired, not replaced by a new database


def test_a_marker_that_is_not_a_json_object_isone_error_line(learned, tmp_path):
    kb = _kb_copy(learned, tmp_path / "kb")
    marker = kb / "semrob-kb.json"
    for text in ("[1]\n", '"semrob-kb"\n', "null\n"):
        marker.write_text(text)
        before = _files(kb)
        one_error_line(semrob_cli("query", "ASK { ?s ?p ?o }", kb=kb), str(marker), "JSON object")
        assert _files(kb) == before
    one_error_line(_recognise(learned, kb), str(marker), "JSON object")
    assert _files(kb) == before


def test_an_empty_store_folder_is_refused_like_a_missing_one(learned, tmp_path):
    kb = _kb_copy(learned, tmp_path / "kb")
    shutil.rmtree(kb / "store")
    (kb / "store").mkdir()
    before = _files(kb)
    for result in (semrob_cli("query", "ASK { ?s ?p ?o }", kb=kb), _recognise(learned, kb)):
        one_error_line(result, str(kb), "store/", "missing or empty")
        assert _files(kb) == before and not any((kb / "store").iterdir())


# --- figures ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name, says", [("fig.txt", "a .txt figure"),
                                        ("fig", "without an extension")])
def test_a_figure_format_matplotlib_cannot_write_is_refused_before_any_work(
        learned, tmp_path, name, says):
    figure, states = tmp_path / name, tmp_path / "states.csv"
    states.write_text("keep")
    for command in (["activity", "recognise", str(learned["test"]), "--model",
                     str(learned["model"]), "--figure", str(figure)],
                    ["perceive", str(learned["test"]), "--out", str(states), "--figure",
                     str(figure)]):
        result = semrob_cli(*command)
        one_error_line(result, str(figure), says, ".png")
        assert result.stdout == ""  # refused before recognising, not after
    assert sorted(p.name for p in tmp_path.iterdir()) == ["states.csv"]
    assert states.read_text() == "keep"


def test_perceive_refuses_states_and_figure_in_one_file(learned, tmp_path):
    same = tmp_path / "same.png"
    (tmp_path / "sub").mkdir()
    for figure in (same, tmp_path / "sub" / ".." / "same.png"):
        one_error_line(semrob_cli("perceive", str(learned["test"]), "--out", str(same), "--figure",
                             str(figure)), "same.png", "same file")
        assert not same.exists()
    same.write_bytes(b"old")
    one_error_line(semrob_cli("perceive", str(learned["test"]), "--out", str(same), "--figure",
                         str(same)), "same file")
    assert same.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == [
        "same.png", "sub"]


def test_eval_leaves_every_old_figure_when_one_cannot_be_written(tmp_path):
    figures = tmp_path / "figs"
    figures.mkdir()
    (figures / "confusion.png").write_bytes(b"old confusion")
    (figures / "timeline.png").mkdir()  # cannot become a file
    result = semrob_cli("eval", "--figures", str(figures), "--out", str(tmp_path / "sets"))
    one_error_line(result, str(figures / "timeline.png"), "directory")
    assert (figures / "confusion.png").read_bytes() == b"old confusion"
    assert not (tmp_path / "sets").exists()  # refused before generating and evaluating
    assert sorted(p.name for p in figures.iterdir()) == ["confusion.png", "timeline.png"]


# --- labels and model files ------------------------------------------------------------------
def _pour(learned) -> list[str]:
    """The options of `label` naming the pancake demonstration's pour (3.9 to 6.4 s)."""
    from semrob.datasets.demonstration import read_truth
    hand, start, end, _ = next(s for s in read_truth(learned["pancake"]).activities[
        "annotator1"] if s[3] == "Pour")
    return ["--hand", hand, "--from", str(start), "--to", str(end), "--activity", "Pour"]


def _model_copy(learned, to: Path, **changes) -> Path:
    doc = json.loads(learned["model"].read_text())
    to.write_text(json.dumps({**doc, **changes}))
    return to


@pytest.mark.parametrize("start, end, where", [("-inf", "inf", "--from"), ("0", "inf", "--to"),
                                               ("nan", "5", "--from")])
def test_label_refuses_times_that_are_not_finite(learned, tmp_path, start, end, where):
    model = _model_copy(learned, tmp_path / "model.json")
    before = fingerprint(model)
    options = _pour(learned)
    options[options.index("--from") + 1], options[options.index("--to") + 1] = start, end
    one_error_line(semrob_cli("label", str(learned["pancake"]), "--model", str(model), *options,
                         kb=learned["kb"]), f"error: {where}: ", "is not a time")
    assert fingerprint(model) == before


def test_a_model_with_a_number_json_cannot_hold_is_not_written(learned, tmp_path):
    # A model file an older semrob wrote, with a label from -inf s on another recording.
    semrob = "http://semrob.org/ontology/semrob.owl#"
    elsewhere = {"source": str(tmp_path / "elsewhere"), "hand": "right_hand",
                 "start": float("-inf"), "end": 1.0, "activity": "Pour",
                 "rows": [[0.5, "tool_use", semrob + "PancakeMaker", semrob + "Bottle"]]}
    model = _model_copy(learned, tmp_path / "model.json", labels=[elsewhere])
    rules = tmp_path / "rules.pl"
    rules.write_text("old rules")
    before = fingerprint(model, rules)
    # Refused as it is read now, naming the field, before anything could write it again.
    one_error_line(semrob_cli("label", str(learned["pancake"]), "--model", str(model), *_pour(learned),
                         "--rules", str(rules), kb=learned["kb"]), str(model),
                   "field labels[0].start: must be a finite number")
    assert fingerprint(model, rules) == before and not list(tmp_path.glob("*.part"))
    # And the writer still refuses what JSON cannot hold, should a model come to hold it.
    from dataclasses import replace
    from semrob.errors import ValidationError
    from semrob.learn.activity import ActivityRecogniser, LabelledSegment
    held = ActivityRecogniser.load(learned["model"])
    held.labels_ = [LabelledSegment(elsewhere["source"], "right_hand", 0.0, 1.0, "Pour", ())]
    held.labels_ = [replace(held.labels_[0], start=float("-inf"))]
    out = tmp_path / "written.json"
    with pytest.raises(ValidationError, match="not finite"):
        held.save(out)
    assert not out.exists() and not list(tmp_path.glob("*.part"))


# --- names: every error line says where the name came from ----------------------------------
@pytest.mark.parametrize("value, says", [("", "not a valid IRI or name"),
                                         ("zz:Pour", "unknown prefix 'zz'")])
def test_a_malformed_level_or_activity_names_its_option(learned, tmp_path, value, says):
    out = tmp_path / "m.json"
    one_error_line(semrob_cli("activity", "learn", str(learned["train"]), "--out", str(out),
                         "--level", value, kb=learned["kb"]), "error: --level: ", says)
    model = _model_copy(learned, tmp_path / "model.json")
    before = fingerprint(model)
    options = _pour(learned)
    options[options.index("--activity") + 1] = value
    one_error_line(semrob_cli("label", str(learned["pancake"]), "--model", str(model), *options,
                         kb=learned["kb"]), "error: --activity: ", says)
    assert fingerprint(model) == before and not out.exists()
    one_error_line(semrob_cli("classes", "--under", value, kb=learned["kb"]),
                   "error: --under: ", says)
    one_error_line(semrob_cli("task", "list", "--involving", value, kb=learned["kb"]),
                   "error: --involving: ", says)


def _bread_typed_as(learned, tmp_path: Path, cls: str) -> tuple[Path, Path, str]:
    """A copy of the test demonstration whose bread's class is ``cls``: folder, manifest, name."""
    demo = shutil.copytree(learned["test"], tmp_path / "demo")
    manifest = demo / "demonstration.json"
    doc = json.loads(manifest.read_text())
    name = next(n for n, c in doc["objects"].items() if c == "semrob:Bread")
    doc["objects"][name] = cls
    manifest.write_text(json.dumps(doc))
    return demo, manifest, name


def test_an_object_class_with_an_unknown_prefix_names_the_demonstration_and_object(
        learned, tmp_path):
    demo, manifest, name = _bread_typed_as(learned, tmp_path, "nope:Bread")
    out = tmp_path / "out"
    for command in (["activity", "learn", str(demo), "--out", str(out)],
                    ["activity", "recognise", str(demo), "--model", str(learned["model"])],
                    ["perceive", str(demo), "--out", str(out)]):
        one_error_line(semrob_cli(*command, kb=learned["kb"]), str(manifest), f"object {name}",
                  "unknown prefix 'nope'")
    assert not out.exists()


@pytest.mark.parametrize("field, value, says", [
    ("confidence", "nan", 'field confidence: must be a finite number, not "nan"'),
    ("confidence", 7, "field confidence: must lie in (0, 0.5], not 7.0"),
    ("min_leaf", -3, "field min_leaf: must be a whole number from 1 to 2147483647, not -3"),
    ("min_leaf", 2.5, "field min_leaf: must be a whole number from 1 to 2147483647, not 2.5"),
    ("level", "semrob:Something", 'field level: "semrob:Something" is not a class IRI'),
    ("rules", "not an iri", 'conditions.in_hand[0]: "not an iri" is not a class IRI'),
    ("support", float("inf"), "field rules[0].support: must be a finite number, not inf"),
    ("labels", (5.0, 4.0), "field labels[0]: must end after it starts"),
    ("labels", (float("-inf"), 4.0), "field labels[0].start: must be a finite number"),
])
def test_a_model_file_with_a_bad_field_is_refused_naming_the_file_and_field(
        learned, tmp_path, field, value, says):
    if field == "rules":
        rules = json.loads(learned["model"].read_text())["rules"]
        rule = next(r for r in rules if "in_hand" in r["conditions"])
        rule["conditions"]["in_hand"] = [value]
        value = rules
    if field == "support":  # Python's json reads Infinity, as a hand-edited file may hold
        field, value = "rules", json.loads(learned["model"].read_text())["rules"]
        value[0]["support"] = float("inf")
    if field == "labels":
        start, end = value
        value = [{"source": str(learned["pancake"]), "hand": "right_hand", "start": start,
                  "end": end, "activity": "Pour", "rows": []}]
    model = _model_copy(learned, tmp_path / "model.json", **{field: value})
    before = fingerprint(model)
    # recognise never used the settings; label relearned with them, blaming the demonstration
    command = (["label", str(learned["pancake"]), "--model", str(model), *_pour(learned)]
               if field in ("confidence", "min_leaf") else
               ["activity", "recognise", str(learned["test"]), "--model", str(model)])
    one_error_line(semrob_cli(*command, kb=learned["kb"]), f"error: {model}: ", says)
    assert fingerprint(model) == before


def _edited(doc: dict, case: str) -> str:
    """A model file's text after one hand edit a reviewer made (each one loaded before)."""
    doc = json.loads(json.dumps(doc))
    rule, row = doc["rules"][0], doc["training"][0]
    if case == "unknown field":
        doc["comment"] = "edited by hand"
    elif case == "version true":
        doc["version"] = True
    elif case == "version 1.0":
        doc["version"] = 1.0
    elif case == "rules an object":
        doc["rules"] = {}
    elif case == "motion in training":
        row[0] = "fly"
    elif case == "count 0":
        row[4] = 0
    elif case == "count 2.5":
        row[4] = 2.5
    elif case == "count a string":
        row[4] = "3"
    elif case == "a count past 10^8":
        row[4] = 10 ** 12
    elif case == "counts past 10^8":
        doc["training"] = [[*r[:4], 10 ** 8] for r in doc["training"]]
    elif case == "a step that is a list":
        rule["step"] = ["basic"]
    elif case == "empty condition":
        rule["conditions"]["motion"] = []
    elif case == "errors over support":
        rule["errors"] = rule["support"] + 5
    elif case == "activity with spaces":
        rule["activity"] = "Put it"
    elif case == "label frames not counted":
        doc["labels"] = [{"source": "/elsewhere", "hand": "right_hand", "start": 0.0,
                          "end": 1.0, "activity": "Pour",
                          "rows": [[0.5, "tool_use", S + "Teapot", S + "Cup"]]}]
    text = json.dumps(doc)
    if case == "400 digits":
        text = text.replace('"confidence": 0.25', '"confidence": 1' + "0" * 400)
    elif case == "5000 digits":
        text = text.replace('"min_leaf": 2', '"min_leaf": ' + "9" * 5000)
    elif case == "nested 100000 deep":
        text = text.replace('"source": ', '"source": ' + "[" * 100_000 + "]" * 100_000 + ', "x": ')
    return text


@pytest.mark.parametrize("case, says", [
    ("unknown field", 'a field this version does not define: "comment"'),
    ("version true", "version True"), ("version 1.0", "version 1.0"),
    ("rules an object", "field rules: must be a list"),
    ("motion in training", 'field training[0][0]: "fly" is no motion'),
    ("count 0", "field training[0][4]: must be a whole number from 1 to 100000000, not 0"),
    ("count 2.5", "field training[0][4]: must be a whole number from 1 to 100000000, not 2.5"),
    ("count a string", 'field training[0][4]: must be a whole number from 1 to 100000000, not "3"'),
    ("a count past 10^8", "field training[0][4]: must be a whole number from 1 to 100000000"),
    ("counts past 10^8", "field training: its counts add up to"),
    ("a step that is a list", 'field rules[0].step: must be basic or granular, not ["basic"]'),
    ("400 digits", "field confidence: must be a finite number, not a number of 401 digits"),
    ("empty condition", "field rules[0].conditions.motion: must not be empty"),
    ("errors over support", "field rules[0]: support and errors must be weights"),
    ("activity with spaces", "field rules[0].activity: 'Put it' is not a valid IRI or name"),
    ("label frames not counted", "field labels[0]: holds frames the training rows do not count"),
    ("5000 digits", "not a model file (Exceeds the limit"),
    ("nested 100000 deep", "not a model file (nested too deeply)"),
])
def test_a_hand_edited_model_file_is_refused_as_it_is_read(learned, tmp_path, case, says):
    # Each of these loaded before; `label` then crashed, or rewrote the file without what it
    # could not read (no training rows: the rules relearned from the label alone).
    model = tmp_path / "model.json"
    model.write_text(_edited(json.loads(learned["model"].read_text()), case))
    rules = tmp_path / "rules.pl"
    rules.write_text("old rules")
    before = fingerprint(model, rules)
    for command in (["activity", "recognise", str(learned["test"]), "--model", str(model)],
                    ["label", str(learned["pancake"]), "--model", str(model), *_pour(learned),
                     "--rules", str(rules)]):
        one_error_line(semrob_cli(*command, kb=learned["kb"]), f"error: {model}: ", says)
    assert fingerprint(model, rules) == before


def test_a_model_names_only_what_the_ontology_knows_in_every_field(learned, tmp_path):
    doc = json.loads(learned["model"].read_text())
    doc["training"][0][3] = "Juggle"  # no such activity: the label would have learned it
    model = tmp_path / "model.json"
    model.write_text(json.dumps(doc))
    for command in (["activity", "recognise", str(learned["test"]), "--model", str(model)],
                    ["label", str(learned["pancake"]), "--model", str(model), *_pour(learned)]):
        one_error_line(semrob_cli(*command, kb=learned["kb"]), f"error: {model}: ",
                       "the model concludes Juggle: no class semrob:Juggle")
    doc["training"][0][3], doc["rules"][0]["activity"] = "Reach", "Knife"  # a thing, no action
    model.write_text(json.dumps(doc))
    one_error_line(semrob_cli("activity", "recognise", str(learned["test"]), "--model",
                              str(model), kb=learned["kb"]),
                   f"error: {model}: ", "semrob:Knife is not a kind of semrob:Action")


@pytest.mark.parametrize("written", ["by hand", "before semrob kept training rows"])
def test_labelling_a_model_without_training_rows_is_refused(learned, tmp_path, written):
    # Labelling relearns the step from the training rows: with none, the rules would be
    # learned again from the label alone (a reviewer saw Cut and Pour vanish).
    doc = json.loads(learned["model"].read_text())
    if written == "by hand":
        doc["training"], doc["labels"] = [], []
    else:
        del doc["training"], doc["labels"]  # version-1 files of older semrob have neither
    model = tmp_path / "model.json"
    model.write_text(json.dumps(doc))
    before = fingerprint(model)
    # Recognising with its rules is fine; relearning them from one label alone is not.
    assert semrob_cli("activity", "recognise", str(learned["test"]), "--model", str(model),
                      kb=learned["kb"]).returncode == 0
    one_error_line(semrob_cli("label", str(learned["pancake"]), "--model", str(model),
                              *_pour(learned), kb=learned["kb"]),
                   f"error: {model}: the model has rules but no training rows")
    assert fingerprint(model) == before


def test_a_store_name_that_cannot_name_a_graph_names_store(learned, tmp_path):
    out = tmp_path / "m.json"
    before = semrob_cli("export", "-", "--format", "nquads", kb=learned["kb"]).stdout
    for name in ("a b", "a/b", "x#y", "[x]", "%zz"):
        one_error_line(semrob_cli("activity", "learn", str(learned["train"]), "--out", str(out),
                             "--store", name, kb=learned["kb"]), "error: --store: ",
                  "cannot name")
    model = _model_copy(learned, tmp_path / "model.json")
    kept = fingerprint(model)
    one_error_line(semrob_cli("label", str(learned["pancake"]), "--model", str(model),
                         *_pour(learned), "--store", "a b", kb=learned["kb"]),
              "error: --store: ")
    assert not out.exists() and fingerprint(model) == kept
    assert semrob_cli("export", "-", "--format", "nquads", kb=learned["kb"]).stdout == before


def test_a_store_name_never_replaces_a_graph_that_holds_no_activity_model(learned, tmp_path):
    # CY101's categories live in graph:model/cy101-categories: storing rules there took them.
    from semrob import vocab
    graph = vocab.model_graph("categories-like")
    inserted = semrob_cli("query", f"INSERT DATA {{ GRAPH <{graph}> {{ <{S}basket> a <{S}Container> }} }}",
                          kb=learned["kb"])
    assert inserted.returncode == 0, inserted.stderr
    before = semrob_cli("export", "-", "--format", "nquads", kb=learned["kb"]).stdout
    out, model = tmp_path / "m.json", _model_copy(learned, tmp_path / "model.json")
    kept = fingerprint(model)
    for command in (["activity", "learn", str(learned["train"]), "--out", str(out)],
                    ["label", str(learned["pancake"]), "--model", str(model), *_pour(learned)]):
        one_error_line(semrob_cli(*command, "--store", "categories-like", kb=learned["kb"]),
                       "error: --store: ", "holds something other than an activity model")
    assert not out.exists() and fingerprint(model) == kept
    assert semrob_cli("export", "-", "--format", "nquads", kb=learned["kb"]).stdout == before
    semrob_cli("query", f"DROP GRAPH <{graph}>", kb=learned["kb"])
    # A graph holding an activity model is replaced, as before.
    for _ in range(2):
        stored = semrob_cli("activity", "learn", str(learned["train"]), "--out", str(out),
                            "--store", "categories-like", kb=learned["kb"])
        assert stored.returncode == 0, stored.stderr
    semrob_cli("query", f"DROP GRAPH <{graph}>", kb=learned["kb"])


@pytest.mark.parametrize("answer, says", [("[x]", "answered [x], not a text"),
                                          ("7", "answered 7, not a text"),
                                          ("_", "unbound"),
                                          ('"Idle"', "gave 1 answers for")])
def test_a_rules_file_answering_what_is_not_its_answers_is_named(learned, tmp_path, answer,
                                                                 says):
    rules = tmp_path / "odd.pl"
    rules.write_text(f":- module(odd, [activity_batch/2]).\nactivity_batch(_, {answer}).\n")
    one_error_line(semrob_cli("activity", "recognise", str(learned["test"]), "--rules", str(rules),
                         kb=learned["kb"]), f"error: {rules}: odd:activity_batch/2: ", says)


def test_an_output_that_cannot_be_written_is_named_as_given_not_as_its_part_file(learned):
    # /sys takes no new files, even from root; its folder exists, so the early checks pass.
    unwritable = Path("/sys")
    if not unwritable.is_dir():
        pytest.skip("no /sys")
    for command, out in ((["activity", "learn", str(learned["train"]), "--out"], "m.json"),
                         (["perceive", str(learned["test"]), "--out"], "states.csv"),
                         (["activity", "recognise", str(learned["test"]), "--model",
                           str(learned["model"]), "--figure"], "f.png")):
        line = one_error_line(semrob_cli(*command, str(unwritable / out), kb=learned["kb"]),
                         f"error: {unwritable / out}: ")
        assert ".part" not in line


# --- order: a missing input is said before the knowledge base is opened ---------------------
def test_a_missing_input_is_said_before_the_knowledge_base_is_looked_at(learned, tmp_path):
    not_a_kb = tmp_path / "notes.txt"  # opening this as the knowledge base would fail
    not_a_kb.write_text("mine")
    missing = tmp_path / "nowhere"
    model, out = str(learned["model"]), str(tmp_path / "out.json")
    for command in (["activity", "learn", str(learned["train"]), str(missing), "--out", out],
                    ["activity", "recognise", str(missing), "--model", model],
                    ["label", str(missing), "--model", model, *_pour(learned)],
                    ["perceive", str(missing), "--out", out],
                    ["task", "record", "T", "--from", str(missing), "--model", model]):
        one_error_line(semrob_cli(*command, kb=not_a_kb), f"error: {missing}: ",
                  "no such demonstration folder")
    rules = tmp_path / "nowhere.pl"
    one_error_line(semrob_cli("activity", "recognise", str(learned["test"]), "--rules", str(rules),
                         kb=not_a_kb), f"error: {rules}: ", "no such rules file")
    assert not_a_kb.read_text() == "mine" and not (tmp_path / "out.json").exists()


# --- hands the annotations or the tracker leave out ----------------------------------------
def test_a_hand_the_annotations_never_name_is_not_learned_or_scored_as_idle(learned, tmp_path):
    demo = shutil.copytree(learned["train"], tmp_path / "demo")
    annotations = demo / "truth" / "activities.csv"
    lines = annotations.read_text().splitlines(keepends=True)
    annotations.write_text("".join(line for line in lines if not line.startswith("left_hand")))
    out = tmp_path / "m.json"
    one_error_line(semrob_cli("activity", "learn", str(demo), "--out", str(out),
                              kb=learned["kb"]),
                   f"error: {demo}: ", "name nothing left_hand did")
    assert not out.exists()
    result = semrob_cli("activity", "recognise", str(demo), "--model", str(learned["model"]),
                        "--truth", kb=learned["kb"])
    assert result.returncode == 0, result.stderr
    assert "left_hand_accuracy" not in result.stdout and "right_hand_accuracy" in result.stdout
    assert "the annotations name nothing left_hand did" in result.stderr


def test_a_demonstration_with_every_state_unknown_says_so(learned, tmp_path):
    demo = shutil.copytree(learned["train"], tmp_path / "demo")
    states = demo / "truth" / "states.csv"
    lines = states.read_text().splitlines()
    states.write_text("\n".join([lines[0]] + [",".join(row.split(",")[:2] + ["unknown"]
                                                       + row.split(",")[3:])
                                              for row in lines[1:]]) + "\n")
    result = semrob_cli("activity", "recognise", str(demo), "--model", str(learned["model"]),
                        "--truth", kb=learned["kb"])
    assert result.returncode == 0 and result.stdout == ""
    assert "no annotations" not in result.stderr
    assert result.stderr.count("is unknown (untracked)") == 2
    one_error_line(semrob_cli("activity", "learn", str(demo), "--out", str(tmp_path / "m.json"),
                              kb=learned["kb"]), f"error: {demo}: ", "no frame has a state")


# --- where a model came from, and two models in one swipl -------------------------------------
def test_exported_models_say_every_demonstration_they_learned_from_and_load_side_by_side(
        learned, tmp_path):
    import subprocess
    kb = _kb_copy(learned, tmp_path / "kb")
    model, first, second = tmp_path / "m.json", tmp_path / "first.pl", tmp_path / "second.pl"
    done = semrob_cli("activity", "learn", str(learned["train"]), "--out", str(model),
                      "--rules", str(first), "--module", "first_model", kb=kb)
    assert done.returncode == 0, done.stderr
    labelled = semrob_cli("label", str(learned["pancake"]), "--model", str(model),
                          *_pour(learned), "--rules", str(second), "--module", "second_model",
                          "--store", "labelled", kb=kb)
    assert labelled.returncode == 0, labelled.stderr
    header = second.read_text().splitlines()[:4]
    assert any(str(learned["train"].resolve()) in line for line in header)  # absolute paths
    assert any(line.startswith("% Labelled: " + str(learned["pancake"].resolve()))
               for line in header)
    sources = semrob_cli("query", "SELECT ?s WHERE { ?m semrob:learnedFrom ?s }", "--format",
                         "tsv", kb=kb).stdout
    assert str(learned["pancake"].resolve()) in sources and str(learned["train"].resolve()) in sources
    both = subprocess.run(["swipl", "-q", "-g", f"use_module('{first}', []), use_module('{second}', []), "
                           "first_model:activity(move, none, none, A), writeln(A), "
                           "second_model:activity(move, none, none, B), writeln(B)", "-t", "halt"],
                          capture_output=True, text=True, timeout=60)
    assert (both.returncode, both.stdout.split(), both.stderr) == (0, ["Release", "Release"], "")
    one_error_line(semrob_cli("activity", "learn", str(learned["train"]), "--out", str(model),
                              "--rules", str(first), "--module", "Two words", kb=kb),
                   "--module", "is not a module name")
    # A name SWI-Prolog or semrob has already would not load beside them.
    for taken in ("semrob_kb", "lists", "user"):
        one_error_line(semrob_cli("activity", "learn", str(learned["train"]), "--out",
                                  str(model), "--rules", str(first), "--module", taken, kb=kb),
                       "error: --module: ", f"module {taken} is taken")
    # Labelling again without --module keeps the name the rules file has.
    relabelled = semrob_cli("label", str(learned["pancake"]), "--model", str(model),
                            *_pour(learned), "--activity", "Flip", "--rules", str(second), kb=kb)
    assert relabelled.returncode == 0, relabelled.stderr
    assert re.search(r"^:- module\('?second_model'?,", second.read_text(), re.M)
    # One learnedFrom per demonstration: the labelled one is not named twice.
    from semrob import vocab
    sources = semrob_cli("query", f"SELECT ?s WHERE {{ GRAPH <{vocab.model_graph('labelled')}> "
                         "{ ?m semrob:learnedFrom ?s } }", "--format", "tsv",
                         kb=kb).stdout.splitlines()[1:]
    assert len(sources) == len(set(sources)) == 2


def test_an_object_typed_as_an_activity_is_refused(learned, tmp_path):
    demo, _, name = _bread_typed_as(learned, tmp_path, "semrob:Cut")
    for command in (["activity", "learn", str(demo), "--out", str(tmp_path / "m.json")],
                    ["activity", "recognise", str(demo), "--model", str(learned["model"])],
                    ["activity", "recognise", str(demo), "--model", str(learned["model"]),
                     "--truth"]):
        one_error_line(semrob_cli(*command, kb=learned["kb"]), f"object {name}",
                       "a kind of semrob:Action")
