"""The CY101 job on the real data: published targets, the knowledge base, the CLI and report."""

from __future__ import annotations

import json

import pytest

from semrob import vocab
from semrob.export.behaviour_rdf import object_iri
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.workflows import behaviour as wf

from conftest import semrob_cli


@pytest.fixture(scope="module")
def evaluation(cy101_dir):
    return wf.evaluate(cy101_dir, repeats=20)


def test_recognition_with_all_contexts_reaches_97_percent(evaluation):
    r = evaluation.recognition
    assert r.rows == 500 and len(r.per_context) == 48
    assert r.accuracy >= 0.97
    assert r.per_context["look_color"] > r.per_context["hold_flow"]
    curve = evaluation.curve
    assert curve.sizes == list(range(1, 49))
    assert curve.mean[0] < curve.mean[10] < curve.mean[-1]
    assert curve.mean[-1] == pytest.approx(r.accuracy)


def test_category_recognition_of_unseen_objects_reaches_the_published_891(evaluation):
    c = evaluation.categorisation
    assert c.accuracy >= 0.891
    assert set(c.f_measure) == set(evaluation.data.category_names)
    assert len(c.objects) == 100
    folds = [set(f) for f in c.folds]
    assert all(not (a & b) for i, a in enumerate(folds) for b in folds[i + 1:])


def test_orderings_reach_the_published_figures(evaluation):
    weight, height = evaluation.orderings["weight"], evaluation.orderings["height"]
    assert weight.accuracy >= 0.938
    assert height.accuracy >= 0.876
    for o in (weight, height):
        assert len(o.sets) == 20 and all(len(m) == 5 for m in o.sets.values())
        assert not any((b, a) in set(o.relations) for a, b in o.relations)


def test_grouping_splits_most_category_pairs_perfectly(evaluation):
    g = evaluation.grouping
    assert len(g.pairs) == 190
    assert g.perfect >= 150
    assert g.pair("cup", "ball").perfect


def test_recognised_objects_and_orderings_answer_knowledge_base_queries(evaluation, tmp_path):
    with KnowledgeBase.open(tmp_path / "kb", create=True) as kb:
        kb.load_semrob_ontology()
        before = len(kb)
        stored = wf.store(kb, evaluation)
        assert stored.graphs[wf.CATEGORY_GRAPH] == 5 * 100
        after = len(kb)
        wf.store(kb, evaluation)  # storing again replaces, never duplicates
        assert len(kb) == after > before
        recognised = {o.object: o for o in evaluation.categorisation.objects}
        cups = [n for n, o in recognised.items() if o.category == "cup"]
        containers = set(kb.instances("semrob:Container"))
        assert cups and all(object_iri(n) in containers for n in cups)
        # Subsumption applies to what was learned: a recognised cup is a Container and a Something.
        cup = object_iri(cups[0])
        assert kb.ask(f"instance_of('{cup}', 'http://semrob.org/ontology/semrob.owl#Something')")
        rows = kb.query(
            "PREFIX semrob: <http://semrob.org/ontology/semrob.owl#> "
            f"SELECT ?c WHERE {{ <{cup}> semrob:recognitionConfidence ?c }}").bindings()
        assert 0 < float(rows[0]["c"].value) <= 1
        a, b = evaluation.orderings["weight"].relations[0]
        ask = kb.query(f"ASK {{ <{object_iri(a)}> <{vocab.HEAVIER_THAN}> <{object_iri(b)}> }}")
        assert ask.boolean
        answers = kb.ask(f"triple('{object_iri(a)}', '{vocab.HEAVIER_THAN}', X)")
        assert {"X": object_iri(b)} in answers.solutions
        assert kb.ask(f"triple(_, '{vocab.TALLER_THAN}', _)")


def test_cli_recognise_json_gives_the_accuracy_as_a_fraction(cy101_dir):
    result = semrob_cli("behaviour", "recognise", str(cy101_dir), "--format", "json",
                        "--behaviour", "lift_slow", "--behaviour", "shake",
                        "--modality", "haptics", "--modality", "audio")
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert 0.5 < out["accuracy"] <= 1.0 and len(out["per_context"]) == 4
    assert "quirks" in result.stderr and "rows excluded" in result.stderr
    table = semrob_cli("behaviour", "recognise", str(cy101_dir), "--behaviour", "lift_slow",
                       "--modality", "haptics")
    assert table.returncode == 0 and table.stdout.strip().splitlines()[-1].startswith("accuracy=")


@pytest.mark.parametrize("args, message", [
    (["recognise", "/nonexistent/cy101"], "no such data folder"),
    (["group", "{data}", "--modality", "smell"], "unknown modality 'smell'"),
    (["order", "{data}", "--behaviour", "juggle"], "unknown behaviour 'juggle'"),
])
def test_cli_bad_input_is_one_line_and_exit_1(cy101_dir, args, message):
    result = semrob_cli("behaviour", *[a.replace("{data}", str(cy101_dir)) for a in args])
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and lines[0].startswith("semrob: error:")


def test_cli_categorise_store_types_objects_in_the_knowledge_base(cy101_dir, kb_dir):
    result = semrob_cli("behaviour", "categorise", str(cy101_dir), "--store",
                        "--behaviour", "lift_slow", "--behaviour", "look", kb=kb_dir)
    assert result.returncode == 0, result.stderr
    assert "stored 500 quads in <http://semrob.org/graph/model/cy101-categories>" in result.stderr
    count = semrob_cli("query", "SELECT (COUNT(DISTINCT ?o) AS ?n) "
                       "WHERE { ?o a/rdfs:subClassOf* semrob:Something }",
                       "--format", "json", kb=kb_dir)
    assert count.returncode == 0, count.stderr
    assert int(json.loads(count.stdout)["results"]["bindings"][0]["n"]["value"]) >= 100


def test_cli_report_writes_markdown_and_figures(cy101_dir, tmp_path):
    out = tmp_path / "report"
    result = semrob_cli("behaviour", "report", str(cy101_dir), "--out", str(out),
                        "--repeats", "5")
    assert result.returncode == 0, result.stderr
    text = (out / "report.md").read_text()
    for heading in ("## Object recognition", "## Grouping", "## Category recognition",
                    "## Ordering by weight", "## Ordering by height", "## Quirks of the files"):
        assert heading in text
    assert "hold_haptics.txt:402" in text
    for png in ("context_curve.png", "embedding.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_store_and_report_targets_are_checked_before_the_work(cy101_dir, kb_dir, tmp_path):
    # A busy knowledge base, or a report folder that is a file, is refused before the data is
    # read: no tables printed, no minutes spent.
    with KnowledgeBase.open(kb_dir):
        for command in ("categorise", "order"):
            busy = semrob_cli("behaviour", command, str(cy101_dir), "--store", kb=kb_dir)
            assert busy.returncode == 1 and "is locked" in busy.stderr, busy.stderr
            assert busy.stdout == ""
    taken = tmp_path / "report"
    taken.write_text("mine")
    refused = semrob_cli("behaviour", "report", str(cy101_dir), "--out", str(taken))
    assert refused.returncode == 1 and "not a folder for the report" in refused.stderr
    assert taken.read_text() == "mine"


def test_recognition_needs_no_weights_and_heights_but_ordering_does(cy101_dir, tmp_path):
    folder = tmp_path / "cy101"
    folder.mkdir()
    for entry in cy101_dir.iterdir():
        if entry.name != "objects_weight_height.txt":
            (folder / entry.name).symlink_to(entry)
    recognised = semrob_cli("behaviour", "recognise", str(folder), "--behaviour", "look")
    assert recognised.returncode == 0, recognised.stderr
    assert recognised.stdout.strip().splitlines()[-1].startswith("accuracy=")
    ordered = semrob_cli("behaviour", "order", str(folder), "--behaviour", "look")
    assert ordered.returncode == 1 and "objects_weight_height.txt: missing file" in ordered.stderr
