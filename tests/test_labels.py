"""The activity alias table: the spellings data sets use, and KnowRob's names in label_map.tsv."""

from __future__ import annotations

import re

import pytest

from semrob.datasets import labels
from semrob.datasets.labels import (ACTIVITY_ALIASES, ACTIVITY_CLASSES, activity_iri,
                                    canonical_activity, lookup_activity, register_alias)
from semrob.errors import DatasetError, ValidationError
from tests.conftest import shared_file


@pytest.mark.parametrize("spelling, expected", [
    ("Reaching", "Reach"), ("reach", "Reach"), ("reaching", "Reach"),
    ("TakingSomething", "Take"), ("TakingSomeThing", "Take"), ("take", "Take"),
    ("ReleasingGraspOfSomething", "Release"), ("release", "Release"),
    ("PuttingSomethingSomewhere", "PutSomethingSomewhere"),
    ("put_something_somewhere", "PutSomethingSomewhere"),
    ("put something somewhere", "PutSomethingSomewhere"),
    ("Put-Something-Somewhere", "PutSomethingSomewhere"),
    ("CarryingWhileLocomoting", "PutSomethingSomewhere"),
    ("LoweringAnObject", "PutSomethingSomewhere"),
    ("OpeningADoor", "Open"), ("OpeningADrawer", "Open"),
    ("IdleMotion", "Idle"), ("Idle", "Idle"), ("idle", "Idle"), ("null", "Idle"),
    ("none", "Idle"), ("None", "Idle"),
    ("CuttingSomething", "Cut"), ("Pouring", "Pour"), ("FlippingAnObject", "Flip"),
    ("SpreadingOntoSurface", "Spread"), ("granular", "GranularActivity"),
    ("  Granular Activity ", "GranularActivity"),
    ("knowrob:Reaching", "Reach"), ("http://knowrob.org/kb/knowrob.owl#Pouring", "Pour"),
])
def test_spellings_of_the_data_sets_map_to_semrob_classes(spelling, expected):
    assert canonical_activity(spelling) == expected


def test_every_class_maps_to_itself_and_every_alias_to_a_class():
    assert len(ACTIVITY_CLASSES) == 20
    for name in ACTIVITY_CLASSES:
        assert canonical_activity(name) == name
        assert canonical_activity(name.lower()) == name
    assert set(ACTIVITY_ALIASES.values()) <= set(ACTIVITY_CLASSES)
    assert activity_iri("reaching") == "http://semrob.org/ontology/semrob.owl#Reach"


def test_unknown_labels_raise_one_error_naming_the_label_and_where():
    with pytest.raises(DatasetError) as err:
        canonical_activity("Juggling", where="log.txt:7:activity")
    assert str(err.value) == "log.txt:7:activity: unknown activity label 'Juggling'"
    assert lookup_activity("Juggling") is None
    for label in ("", "   ", "StandingStill"):
        with pytest.raises(DatasetError):
            canonical_activity(label)


@pytest.mark.parametrize("spelling", ["ClosingADoor", "ClosingADrawer", "closing a door",
                                      "OpeningAGripper"])
def test_known_activities_without_a_semrob_class_are_refused_with_the_reason(spelling):
    assert lookup_activity(spelling) is None
    with pytest.raises(DatasetError, match="has no semrob class") as err:
        canonical_activity(spelling, where="labels.csv:3:lefthand")
    assert err.value.where == "labels.csv:3:lefthand"


def test_register_alias_adds_a_spelling_and_refuses_conflicts_and_unknown_classes():
    register_alias("Schmieren", "Spread")
    assert canonical_activity("schmieren") == "Spread"
    assert ACTIVITY_ALIASES["Schmieren"] == "Spread"
    register_alias("schmieren", "Spread")  # the same mapping again is fine
    with pytest.raises(ValidationError, match="already maps to 'Spread'"):
        register_alias("SCHMIEREN", "Cut")
    with pytest.raises(ValidationError, match="not a semrob activity class"):
        register_alias("Closing", "Close")
    with pytest.raises(ValidationError, match="already maps to 'Reach'"):
        register_alias("reaching", "Take")
    with pytest.raises(ValidationError):
        register_alias(" _- ", "Take")


def test_every_knowrob_activity_in_label_map_maps_to_its_semrob_class():
    path = shared_file("knowrob", "label_map.tsv")
    lines = path.read_text(encoding="utf-8").splitlines()
    header = lines[0].split("\t")
    rows = [dict(zip(header, line.split("\t"))) for line in lines[1:] if line.strip()]
    activities = [r for r in rows if r["kind"] == "activity"]
    assert {r["label"] for r in activities} <= set(ACTIVITY_CLASSES)
    checked = 0
    for row in activities:
        semrob_class = row["label"]
        assert canonical_activity(semrob_class) == semrob_class
        names = [iri.rsplit("#", 1)[1] for iri in (row["hydro_iri"], row["indigo_iri"]) if iri]
        # Notes list further KnowRob subclasses: "also CuttingOffAPiece < CuttingInPieces; ..."
        note = row.get("note", "")
        if note.startswith("also "):
            names += re.findall(r"[A-Z][A-Za-z]*(?:-[A-Z][A-Za-z]*)?", note[len("also "):])
        for name in names:
            assert canonical_activity(name) == semrob_class, (name, semrob_class)
            checked += 1
    assert checked >= 25


def test_two_spellings_that_normalise_alike_must_agree(monkeypatch):
    monkeypatch.setitem(labels.ACTIVITY_ALIASES, "reach_ing", "Take")
    with pytest.raises(ValidationError, match="already maps to"):
        labels._build_index()
