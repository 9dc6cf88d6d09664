"""The alias table from activity-label spellings to semrob's activity classes.

Data sets spell the same activity many ways: KnowRob gerunds (``Reaching``, ``TakingSomething``,
and the misspelt ``TakingSomeThing`` that occurs in real annotations), the short names of the
papers (``reach``, ``put``), snake case from log writers (``put_something_somewhere``) and free
text (``"put something somewhere"``). :func:`canonical_activity` maps any of them to the local
name of a class in semrob's ontology (namespace :data:`SEMROB_NAMESPACE`), or raises one
:class:`~semrob.errors.DatasetError` naming the label and where it was read.

Matching ignores case, spaces, underscores and hyphens, and a leading IRI or ``prefix:`` is
dropped (``knowrob:Reaching`` and ``http://knowrob.org/kb/knowrob.owl#Reaching`` are
``Reaching``). Decisions where the data sets and semrob's classes do not line up:

- Carrying (``CarryingWhileLocomoting``) and lowering (``LoweringAnObject``) map to
  PutSomethingSomewhere: semrob has no Carry class, and in the state scheme of Ramirez-Amaro et
  al. moving with an object in hand *is* PutSomethingSomewhere (move ∧ ObjectInHand ≠ none).
- Closing (``ClosingADoor``, ``ClosingADrawer``) has no semrob class, and opening or closing a
  gripper is a robot primitive rather than a demonstrated activity (mapping ``OpeningAGripper`` to
  Open, which means opening an object, would be wrong). These spellings are known but unmapped:
  :func:`lookup_activity` returns None for them and :func:`canonical_activity` raises with the
  reason, so a loader can report them instead of guessing.
- ``Idle``, ``IdleMotion``, ``null`` and ``none`` are Idle. Trunk labels of whole-body data
  (``StandingStill``, ``HumanWalkingProcess``) are left unknown: they describe locomotion, and
  KnowRob's StandingStill is only the nearest neighbour of Idle, not the same thing.
"""

from __future__ import annotations

import re

from semrob.errors import DatasetError, ValidationError

SEMROB_NAMESPACE = "http://semrob.org/ontology/semrob.owl#"

# The activity classes of semrob's ontology, by local name.
ACTIVITY_CLASSES: tuple[str, ...] = (
    "Reach", "Take", "Release", "PutSomethingSomewhere", "Idle", "GranularActivity",
    "Cut", "Spread", "Sprinkle", "Unwrap", "Dispose", "Pour", "Flip", "Stir", "Open",
    "Hammer", "Drink", "Pack", "Screw", "Insert",
)

# Spelling → class local name. Every class also matches its own name (added below).
ACTIVITY_ALIASES: dict[str, str] = {
    # KnowRob gerunds and the short forms of the papers.
    "Reaching": "Reach",
    "Taking": "Take",
    "TakingSomething": "Take",
    "TakingSomeThing": "Take",
    "Releasing": "Release",
    "ReleasingGraspOfSomething": "Release",
    "ReleaseGrasp": "Release",
    "Put": "PutSomethingSomewhere",
    "Putting": "PutSomethingSomewhere",
    "PuttingSomethingSomewhere": "PutSomethingSomewhere",
    "CarryingWhileLocomoting": "PutSomethingSomewhere",
    "Carrying": "PutSomethingSomewhere",
    "LoweringAnObject": "PutSomethingSomewhere",
    "IdleMotion": "Idle",
    "null": "Idle",
    "none": "Idle",
    "Granular": "GranularActivity",
    "Cutting": "Cut",
    "CuttingSomething": "Cut",
    "CuttingInPieces": "Cut",
    "CuttingOffAPiece": "Cut",
    "CuttingAPieceOfFood": "Cut",
    "Spreading": "Spread",
    "SpreadingOntoSurface": "Spread",
    "Sprinkling": "Sprinkle",
    "Unwrapping": "Unwrap",
    "Disposing": "Dispose",
    "Pouring": "Pour",
    "PouringSomethingInto": "Pour",
    "PouringSomethingOnto": "Pour",
    "Flipping": "Flip",
    "FlippingAnObject": "Flip",
    "FlippingAPancake": "Flip",
    "Stirring": "Stir",
    "Stirring-Beating": "Stir",
    "Opening": "Open",
    "OpeningSomething": "Open",
    "OpeningAContainerArtifact": "Open",
    "OpeningADoor": "Open",
    "OpeningADrawer": "Open",
    "OpeningABottle": "Open",
    "Hammering": "Hammer",
    "Drinking": "Drink",
    "DrinkingEvent": "Drink",
    "Packing": "Pack",
    "Screwing": "Screw",
    "Inserting": "Insert",
}
for _name in ACTIVITY_CLASSES:
    ACTIVITY_ALIASES.setdefault(_name, _name)

# Spellings known to occur in real data that name no semrob class, with the reason.
UNMAPPED_ACTIVITIES: dict[str, str] = {
    "Close": "closing is not one of semrob's activities",
    "Closing": "closing is not one of semrob's activities",
    "ClosingSomething": "closing is not one of semrob's activities",
    "ClosingADoor": "closing is not one of semrob's activities",
    "ClosingADrawer": "closing is not one of semrob's activities",
    "OpeningAGripper": "opening a gripper is a robot primitive, not a demonstrated activity",
    "ClosingAGripper": "closing a gripper is a robot primitive, not a demonstrated activity",
}

_SEPARATORS = re.compile(r"[\s_\-]+")


def normalise_label(label: str) -> str:
    """The matching key of a label: no IRI or prefix, lower case, no spaces/underscores/hyphens."""
    text = label.strip()
    if "#" in text:
        text = text.rsplit("#", 1)[1]
    elif ":" in text:
        text = text.rsplit(":", 1)[1]
    return _SEPARATORS.sub("", text).lower()


def _build_index() -> dict[str, str]:
    index: dict[str, str] = {}
    for spelling, canonical in ACTIVITY_ALIASES.items():
        key = normalise_label(spelling)
        if index.get(key, canonical) != canonical:
            # Two spellings that normalise alike must agree, or matching would depend on order.
            raise ValidationError(f"alias {spelling!r} maps to {canonical!r} but "
                                  f"{key!r} already maps to {index[key]!r}", where="labels")
        index[key] = canonical
    return index


_INDEX = _build_index()
_UNMAPPED = {normalise_label(s): reason for s, reason in UNMAPPED_ACTIVITIES.items()}


def lookup_activity(label: str) -> str | None:
    """The semrob class local name for a label, or None when the label maps to no class."""
    return _INDEX.get(normalise_label(label))


def canonical_activity(label: str, *, where: str | None = None) -> str:
    """The semrob class local name for a label; DatasetError (at ``where``) when there is none."""
    canonical = lookup_activity(label)
    if canonical is not None:
        return canonical
    reason = _UNMAPPED.get(normalise_label(label))
    if reason is not None:
        raise DatasetError(f"activity label {label!r} has no semrob class: {reason}", where=where)
    raise DatasetError(f"unknown activity label {label!r}", where=where)


def activity_iri(label: str, *, where: str | None = None) -> str:
    """The full IRI of the semrob class a label maps to."""
    return SEMROB_NAMESPACE + canonical_activity(label, where=where)


def register_alias(spelling: str, canonical: str) -> None:
    """Add a spelling for a semrob activity class (the class is checked; conflicts refused)."""
    if canonical not in ACTIVITY_CLASSES:
        raise ValidationError(f"{canonical!r} is not a semrob activity class; the classes are: "
                              + ", ".join(ACTIVITY_CLASSES), where="register_alias")
    key = normalise_label(spelling)
    if not key:
        raise ValidationError("an alias must contain a letter or digit", where="register_alias")
    known = _INDEX.get(key)
    if known is not None and known != canonical:
        raise ValidationError(f"{spelling!r} already maps to {known!r}", where="register_alias")
    ACTIVITY_ALIASES[spelling] = canonical
    _INDEX[key] = canonical
    # A spelling registered on purpose overrides "known but unmapped".
    _UNMAPPED.pop(key, None)
