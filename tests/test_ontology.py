"""semrob's own ontology: parses everywhere, exports match sources, covers every scenario."""

import rdflib
import pytest
from rdflib.compare import isomorphic

from semrob import vocab
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.resources import ontology_dir

ACTIVITIES = ["Reach", "Take", "Release", "PutSomethingSomewhere", "Idle", "Cut", "Spread",
              "Sprinkle", "Unwrap", "Dispose", "Pour", "Flip", "Stir", "Open", "Hammer", "Drink",
              "Pack", "Screw", "Insert"]
OBJECTS = ["Bread", "Knife", "Orange", "Box", "Book", "Magazine", "HammerTool", "Cup", "Pitcher",
           "Teapot", "Pencil", "PencilCase", "BottleCap", "Bottle", "CD", "CDCase", "Spoon",
           "Spatula", "Pancake", "PancakeDough"]


@pytest.fixture(scope="module")
def kb():
    kb = KnowledgeBase.in_memory()
    kb.load_semrob_ontology()
    return kb


@pytest.mark.parametrize("name", ["semrob", "semrob-knowrob"])
def test_rdfxml_export_is_the_turtle_source(name):
    ttl = rdflib.Graph().parse(ontology_dir() / f"{name}.ttl", format="turtle")
    owl = rdflib.Graph().parse(ontology_dir() / f"{name}.owl", format="xml")
    assert isomorphic(ttl, owl)


def test_branches(kb):
    for activity in ACTIVITIES:
        assert kb.subsumes(f"semrob:{activity}", "semrob:Action"), activity
        assert kb.subsumes(f"semrob:{activity}", "semrob:TemporalThing")
    for obj in OBJECTS:
        assert kb.subsumes(f"semrob:{obj}", "semrob:Something"), obj
        assert kb.subsumes(f"semrob:{obj}", "semrob:SpatialThing")
        assert not kb.subsumes(f"semrob:{obj}", "semrob:TemporalThing")
    for plan in ["Task", "Plan"]:
        assert kb.subsumes(f"semrob:{plan}", "semrob:TemporalThing")
    assert kb.subsumes("semrob:Hand", "semrob:SpatialThing")
    assert not kb.subsumes("semrob:Hand", "semrob:Something")


def test_every_cy101_category_has_one_class(kb):
    rows = kb.query("SELECT ?c ?cat WHERE { ?c semrob:cy101Category ?cat }").bindings()
    categories = {r["cat"].value for r in rows}
    assert len(rows) == 20 and len(categories) == 20
    assert {"ball", "cup", "bottle", "pasta", "weight", "tupperware"} <= categories
    for r in rows:
        assert kb.subsumes(r["c"].value, "semrob:Something")


def test_properties_declared(kb):
    for prop, kind in [("objectActedOn", "ObjectProperty"), ("objectInHand", "ObjectProperty"),
                       ("performedBy", "ObjectProperty"), ("startTime", "DatatypeProperty"),
                       ("endTime", "DatatypeProperty"), ("affordanceDegree", "DatatypeProperty"),
                       ("hasStep", "ObjectProperty"), ("stepIndex", "DatatypeProperty")]:
        assert kb.query(f"ASK {{ semrob:{prop} a owl:{kind} }}").boolean, prop


def test_catalog_maps_both_iri_forms():
    from semrob.kb.catalog import Catalog
    catalog = Catalog.from_file(ontology_dir() / "catalog-v001.xml")
    for iri in [vocab.SEMROB_ONTOLOGY, "package://semrob/ontology/semrob.owl",
                vocab.SEMROB_ALIGNMENT]:
        assert catalog.resolve(iri).endswith(".ttl")
