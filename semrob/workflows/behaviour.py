"""The CY101 job end to end: read the real files, run the four evaluations, store, report.

This is the Python API the ``semrob behaviour`` commands call. It composes the seams of the
parts (dataset loader → learners → RDF exporter → knowledge base) and adds nothing of its own
beyond the order of the steps, the report's Markdown and the JSON shapes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from semrob import vocab
from semrob.datasets import cy101
from semrob.errors import UnknownTermError, ValidationError
from semrob.export.behaviour_rdf import category_quads, object_iri, ordering_quads
from semrob.learn import behaviour_eval as be

TASKS = ("recognise", "group", "categorise", "order")
PROPERTIES = ("weight", "height")
CATEGORY_GRAPH = vocab.model_graph("cy101-categories")
ORDER_GRAPHS = {p: vocab.model_graph(f"cy101-{p}-order") for p in PROPERTIES}
EMBEDDING_PAIR = ("cup", "ball")

Progress = Callable[[str], None]


@dataclass
class Evaluation:
    """What one run of the CY101 evaluations found, with the time each step took."""

    data: cy101.CY101
    contexts: list[str]
    recognition: be.RecognitionResult | None = None
    curve: be.ContextCurve | None = None
    grouping: be.GroupingResult | None = None
    categorisation: be.CategorisationResult | None = None
    orderings: dict[str, be.OrderingResult] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)


def evaluate(root: Path | str, *, tasks: Iterable[str] = TASKS,
             behaviours: Iterable[str] | None = None, modalities: Iterable[str] | None = None,
             properties: Iterable[str] = PROPERTIES, curve: bool = True, repeats: int = 200,
             seed: int = 1, n_jobs: int | None = 2, progress: Progress | None = None
             ) -> Evaluation:
    """Load a CY101 folder and run the chosen evaluations on the chosen contexts."""
    tasks = list(tasks)
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        raise ValidationError(f"unknown evaluation {unknown[0]!r}; known: {', '.join(TASKS)}",
                              where="tasks")
    properties = list(properties)
    bad = [p for p in properties if p not in PROPERTIES]
    if bad:
        raise ValidationError(f"unknown property {bad[0]!r}; known: {', '.join(PROPERTIES)}",
                              where="property")
    say = progress or (lambda _: None)
    clock = time.perf_counter()
    say("reading the CY101 files")
    data = cy101.load(root, behaviours=behaviours, modalities=modalities,
                      properties="order" in tasks)
    rows = cy101.interactions(data)
    result = Evaluation(data=data, contexts=sorted(rows.X))
    result.seconds["load"] = time.perf_counter() - clock
    votes = None
    if "recognise" in tasks or "group" in tasks:
        clock = time.perf_counter()
        say("k-NN per context, 5 folds by trial")
        votes = be.trial_votes(rows, pairs="group" in tasks)
        result.seconds["neighbours"] = time.perf_counter() - clock
    if "recognise" in tasks:
        clock = time.perf_counter()
        result.recognition = be.recognition(votes)
        if curve:
            say("accuracy against the number of contexts")
            result.curve = be.context_curve(result.recognition, repeats=repeats, seed=seed)
        result.seconds["recognise"] = time.perf_counter() - clock
    if "group" in tasks:
        clock = time.perf_counter()
        say("normalised cuts of the category pairs")
        result.grouping = be.grouping(votes)
        result.seconds["group"] = time.perf_counter() - clock
    if "categorise" in tasks:
        clock = time.perf_counter()
        say("category recognition of unseen objects")
        result.categorisation = be.categorisation(rows, seed=seed)
        result.seconds["categorise"] = time.perf_counter() - clock
    if "order" in tasks:
        for prop in properties:
            clock = time.perf_counter()
            say(f"ordering by {prop}")
            values = data.weights if prop == "weight" else data.heights
            result.orderings[prop] = be.ordering(rows, values, prop=prop, seed=seed,
                                                 n_jobs=n_jobs)
            result.seconds[f"order-{prop}"] = time.perf_counter() - clock
    return result


# ================================================================================================
# Into the knowledge base
# ================================================================================================
@dataclass
class Stored:
    """What went into the knowledge base, graph by graph."""

    graphs: dict[str, int]  # graph IRI → quads written


def category_classes(kb) -> dict[str, str]:
    """CY101 category → the one ontology class aligned with it (``semrob:cy101Category``)."""
    aligned = kb.annotated(vocab.CY101_CATEGORY)
    twice = {c: v for c, v in aligned.items() if len(v) > 1}
    if twice:
        category, classes = next(iter(twice.items()))
        raise UnknownTermError(f"category {category!r} is aligned with several classes: "
                               + ", ".join(vocab.compact(c) for c in classes),
                               where="semrob:cy101Category")
    return {c: v[0] for c, v in aligned.items()}


def store(kb, evaluation: Evaluation) -> Stored:
    """Write the recognised categories and the learned orderings into their model graphs."""
    graphs: dict[str, int] = {}
    if evaluation.categorisation is not None:
        classes = category_classes(kb)
        quads = list(category_quads(((o.object, o.category, o.confidence)
                                     for o in evaluation.categorisation.objects),
                                    classes, CATEGORY_GRAPH))
        kb.replace_graph(CATEGORY_GRAPH, quads)
        graphs[CATEGORY_GRAPH] = len(quads)
    for prop, result in evaluation.orderings.items():
        quads = list(ordering_quads(result.relations, prop, ORDER_GRAPHS[prop]))
        kb.replace_graph(ORDER_GRAPHS[prop], quads)
        graphs[ORDER_GRAPHS[prop]] = len(quads)
    if not graphs:
        raise ValidationError("nothing to store: run categorise or order", where="store")
    return Stored(graphs)


# ================================================================================================
# JSON shapes and the Markdown report
# ================================================================================================
def to_json(evaluation: Evaluation) -> dict[str, Any]:
    """Everything the run found, JSON-shaped (accuracies as fractions)."""
    out: dict[str, Any] = {
        "data": str(evaluation.data.root),
        "contexts": evaluation.contexts,
        "quirks": dict(sorted(evaluation.data.quirk_counts().items())),
        "excluded_rows": sum(q.excluded for q in evaluation.data.quirks),
        "seconds": {k: round(v, 3) for k, v in evaluation.seconds.items()},
    }
    r = evaluation.recognition
    if r is not None:
        out.update(accuracy=r.accuracy, per_context=r.per_context, rows=r.rows, k=r.k)
        if evaluation.curve is not None:
            c = evaluation.curve
            out["curve"] = {"sizes": c.sizes, "mean": c.mean, "std": c.std,
                            "repeats": c.repeats, "seed": c.seed}
    g = evaluation.grouping
    if g is not None:
        out["grouping"] = {"pairs": len(g.pairs), "perfect": g.perfect,
                           "imperfect": [list(p.categories) for p in g.pairs if not p.perfect]}
    c = evaluation.categorisation
    if c is not None:
        out["categorisation"] = {
            "accuracy": c.accuracy, "per_context": c.per_context, "f_measure": c.f_measure,
            "rows": c.rows, "folds": c.folds,
            "objects": [{"object": o.object, "true": o.true_category, "recognised": o.category,
                         "confidence": o.confidence} for o in c.objects]}
    if evaluation.orderings:
        out["ordering"] = {p: {"accuracy": o.accuracy, "per_context": o.per_context,
                               "pairs": o.pairs, "sets": o.sets, "rejected_draws": o.rejected,
                               "relations": [[object_iri(a), object_iri(b)]
                                             for a, b in o.relations]}
                           for p, o in evaluation.orderings.items()}
    return out


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def context_table(per_context: dict[str, float]) -> list[str]:
    """Markdown rows: behaviours down, modalities across, accuracy (%) in the cells."""
    behaviours, modalities, cells = be.context_grid(per_context)
    lines = ["| behaviour | " + " | ".join(modalities) + " |",
             "|---|" + "---:|" * len(modalities)]
    for b in behaviours:
        lines.append(f"| {b} | " + " | ".join(_pct(cells[b, m]) if (b, m) in cells else "—"
                                             for m in modalities) + " |")
    return lines


def write_report(evaluation: Evaluation, out: Path | str) -> Path:
    """Write ``report.md`` and its PNG figures into ``out``; return the report's path."""
    from semrob.learn.displays import ContextCurveDisplay, EmbeddingDisplay

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = evaluation.data
    lines = ["# CY101 behaviour-grounded perception", "",
             f"Data: `{data.root}`; {len(evaluation.contexts)} contexts, {len(data.objects)} "
             f"objects in {len(data.category_names)} categories. Figures are cross-validated "
             "(method §4 of semrob's README).", ""]
    r = evaluation.recognition
    if r is not None:
        lines += ["## Object recognition (k = 3 per context, 5 folds by trial)", "",
                  f"All contexts combined: **{_pct(r.accuracy)}%** over {r.rows} interactions "
                  "(published 90.0% on the original features).", "",
                  *context_table(r.per_context), ""]
        if evaluation.curve is not None:
            ContextCurveDisplay.from_curve(evaluation.curve).savefig(out / "context_curve.png")
            lines += ["![accuracy against the number of contexts](context_curve.png)", ""]
    g = evaluation.grouping
    if g is not None:
        lines += ["## Grouping (normalised cut of each pair of categories)", "",
                  f"{g.perfect} of {len(g.pairs)} category pairs split exactly into their two "
                  "categories.", ""]
        bad = [f"{a}–{b}" for a, b in (p.categories for p in g.pairs if not p.perfect)]
        if bad:
            lines += ["Pairs not split perfectly: " + ", ".join(bad) + ".", ""]
        a, b = EMBEDDING_PAIR
        if {a, b} <= set(data.category_names):
            EmbeddingDisplay.from_grouping(g.pair(a, b)).savefig(out / "embedding.png")
            lines += [f"![spectral embedding of {a} and {b}](embedding.png)", ""]
    c = evaluation.categorisation
    if c is not None:
        lines += ["## Category recognition of unseen objects (object-based 5 folds)", "",
                  f"All contexts combined: **{_pct(c.accuracy)}%** over {c.rows} interactions "
                  "(published 89.1%).", "", "| category | f-measure |", "|---|---:|",
                  *(f"| {k} | {v:.3f} |" for k, v in c.f_measure.items()), "",
                  "Per context:", "", *context_table(c.per_context), ""]
    for prop, o in evaluation.orderings.items():
        best = max(o.per_context.items(), key=lambda kv: kv[1])
        published = {"weight": "93.8%, best single context 97.3%",
                     "height": "87.6%, best single context 96.8%"}[prop]
        lines += [f"## Ordering by {prop}", "",
                  f"Combined (accuracy-weighted vote): **{_pct(o.accuracy)}%** over {o.pairs} "
                  f"pair trials in {len(o.sets)} sets of five; best single context "
                  f"{best[0]} {_pct(best[1])}% (published {published}). {o.rejected} random "
                  "draws were rejected for a pair closer than 10%.", "",
                  *context_table(o.per_context), ""]
    lines += ["## Quirks of the files", "",
              f"{len(data.quirks)} found, {sum(q.excluded for q in data.quirks)} rows excluded:",
              "", *(f"- {k}: {v}" for k, v in sorted(data.quirk_counts().items())), "",
              "<details><summary>every quirk</summary>", "",
              *(f"- `{q}`" for q in data.quirks), "", "</details>", "",
              "## Time", "", *(f"- {k}: {v:.2f} s" for k, v in evaluation.seconds.items()), ""]
    path = out / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
