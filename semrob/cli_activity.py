"""``semrob activity``: learn activity rules from demonstrations and recognise others."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from semrob.cli_common import (_fail_cleanly, check_figure, check_name, figure_bytes,
                               staged_outputs, write_outputs)
from semrob.errors import ValidationError
from semrob.cli_perception import _knowledge


def _outputs(model, model_path: Path, rules: Path | None, module: str) -> dict[Path, str]:
    """The model file's text and, if asked for, the Prolog module's."""
    from semrob.export.prolog_rules import to_prolog
    try:
        texts = {model_path: model.to_json()}
    except ValidationError as exc:
        raise type(exc)(exc.message, where=str(model_path)) from None
    if rules is not None:
        if rules in texts:
            raise ValidationError("the model and the rules would be the same file",
                                  where=str(rules))
        texts[rules] = to_prolog(model, module=module)
    return texts


def _check_store(kb, store_name: str | None) -> None:
    """Refuse ``--store`` before any work when there is no knowledge base on disk to hold it."""
    from semrob import vocab
    from semrob.errors import KnowledgeBasePathError
    if store_name is not None and not store_name.strip():
        raise ValidationError("the graph needs a name (model/NAME)", where="--store")
    if store_name:
        try:
            vocab.model_graph(store_name)
        except ValidationError as exc:
            raise type(exc)(exc.message, where="--store") from None
    if store_name and kb.path is None:
        raise KnowledgeBasePathError("no knowledge base to store the rules in (create one "
                                     "with `semrob init`, or give --kb)", where="--store")
    if store_name:
        from semrob.workflows.activity import check_model_graph
        try:
            check_model_graph(kb, store_name)
        except ValidationError as exc:
            raise type(exc)(exc.message, where="--store") from None


def _save_model(kb, model, model_path: Path, rules: Path | None, store_name: str | None,
                module: str) -> None:
    """The model file, the rules module and the RDF graph together, or none of them: a file
    that cannot be written, or a graph the base refuses, leaves all three as they were."""
    from semrob import vocab
    from semrob.export.activity_rdf import model_quads
    with staged_outputs(_outputs(model, model_path, rules, module)):
        if store_name:
            kb.replace_graph(vocab.model_graph(store_name), model_quads(model, store_name))


def _module_option(command):
    """``--module NAME``: the exported rules module's name, so two can load in one swipl."""
    return click.option("--module", "module", callback=_check_module_name,
                        help="Name of the Prolog module --rules writes (default: the one the "
                             "rules file has, else semrob_activity_model).")(command)


def _check_module_name(ctx, param, value: str | None) -> str | None:
    import re
    if value is not None and not re.fullmatch(r"[a-z][A-Za-z0-9_]*", value):
        raise click.BadParameter(f"{value!r} is not a module name (a lower-case letter, then "
                                 "letters, digits or _)")
    return value


def _rules_module(kb, rules: Path | None, module: str | None) -> str:
    """The module name --rules writes: --module's, else the existing file's, else the default.
    A name SWI-Prolog has already (a library, semrob's own module) is refused: swipl could not
    load the rules beside it."""
    from semrob.export.prolog_rules import MODULE, module_of
    if module is None:
        old = (rules.read_text(encoding="utf-8", errors="replace")
               if rules is not None and rules.is_file() else "")
        return module_of(old) or MODULE
    if rules is not None and module != MODULE:
        problem = kb.prolog.module_name_problem(module, rules)
        if problem:
            raise ValidationError(f"module {module} is taken ({problem}): choose another name",
                                  where="--module")
    return module


@click.group()
def activity() -> None:
    """Two-step C4.5 activity recognition from demonstrations (method §1)."""


@activity.command()
@click.argument("demos", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), required=True,
              help="Model file to write (versioned JSON).")
@click.option("--rules", type=click.Path(path_type=Path), help="Also write the Prolog module.")
@click.option("--store", "store_name", help="Also store the rules as RDF in graph:model/NAME.")
@click.option("--level", default="semrob:Something", show_default=True,
              help="Ontology class objects are generalised to before training.")
@click.option("--perceived", is_flag=True, help="Learn from perceived states, not the truth.")
@click.option("--annotator", default="annotator1", show_default=True)
@_module_option
@click.pass_context
@_fail_cleanly
def learn(ctx, demos, out, rules, store_name, level, perceived, annotator, module) -> None:
    """Learn from demonstration folders; print the rules."""
    from semrob.datasets.demonstration import check_folder
    from semrob.workflows import activity as wa
    check_name(level, "--level")
    for demo in demos:  # a typo is said before the knowledge base is opened
        check_folder(demo)
    with _knowledge(ctx) as kb:
        _check_store(kb, store_name)
        module = _rules_module(kb, rules, module)
        model = wa.learn(kb, demos, level=level, perceived=perceived, annotator=annotator)
        _save_model(kb, model, out, rules, store_name, module)  # once learning has succeeded
    from semrob.infer.online import rule_text
    for rule in model.rules_:
        click.echo(f"{rule.step}: {rule_text(rule)}")
    click.echo(f"model: {out}")
    if rules is not None:
        click.echo(f"rules: {rules}")
    if store_name:
        click.echo(f"graph: model/{store_name}")


@activity.command()
@click.argument("demo", type=click.Path(path_type=Path))
@click.option("--model", "model_path", type=click.Path(path_type=Path),
              help="Model file (versioned JSON) for the compiled or online path.")
@click.option("--rules", "rules_path", type=click.Path(path_type=Path),
              help="Or an exported Prolog module (activity learn --rules): the Prolog path.")
@click.option("--online", is_flag=True, help="Push state by state through the online form.")
@click.option("--truth", is_flag=True, help="Recognise the ground-truth states, not perceived.")
@click.option("--figure", type=click.Path(path_type=Path),
              help="Write the dependency table of both hands as a figure (PNG, PDF, SVG... "
              "by its extension).")
@click.option("--dependencies", is_flag=True,
              help="Print the dependency table of both hands and its execution constraints.")
@click.option("--explain", is_flag=True,
              help="Explain every segment: its frames, the rule, the subsumption chain (--model).")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
              show_default=True, help="json: one document with the segments, the dependency "
              "table, the accuracy (null without annotations) and any explanations.")
@click.pass_context
@_fail_cleanly
def recognise(ctx, demo, model_path, rules_path, online, truth, figure, dependencies,
              explain, fmt) -> None:
    """Recognise a demonstration: segments per hand, accuracy per hand (accuracy=NN.NN last)."""
    from semrob.datasets.demonstration import check_folder
    from semrob.infer.comanipulation import DependencyDisplay, dependency_table
    from semrob.learn.activity import ActivityRecogniser
    from semrob.workflows import activity as wa
    if (model_path is None) == (rules_path is None):
        raise ValidationError("give --model or --rules (one of them)", where="activity recognise")
    if explain and model_path is None:
        raise ValidationError("--explain needs --model (explanations come from the model's "
                              "rules)", where="activity recognise")
    check_folder(demo)  # these first: a typo is said before the knowledge base is opened
    if rules_path is not None and not rules_path.is_file():
        raise ValidationError("no such rules file", where=str(rules_path))
    if figure is not None:
        check_figure(figure)
    model = ActivityRecogniser.load(model_path) if model_path is not None else None
    with _knowledge(ctx) as kb:
        result = wa.recognise(kb, model, demo, perceived=not truth, online=online,
                              rules=rules_path, model_file=str(model_path))
        why = wa.explain_recognition(kb, model, result) if explain else []
    table = dependency_table(result.segments)
    if figure is not None:
        write_outputs({figure: figure_bytes(DependencyDisplay.from_table(table).figure_, figure)})
    if fmt == "json":
        click.echo(json.dumps(_recognition_json(demo, result, table, why, path=(
            "online" if online else "prolog" if rules_path else "compiled")), indent=1))
        return
    for hand, segs in result.segments.items():
        for seg in segs:
            click.echo(f"{hand} {seg.start:.2f} {seg.end:.2f} {seg.activity}")
    for line in why:
        click.echo(f"why {line.text()}")
    if dependencies:
        for line in table.lines():
            click.echo(line)
    from semrob.datasets.demonstration import has_truth, read_demonstration
    annotated = has_truth(demo)
    for hand in read_demonstration(demo).hands:
        if hand not in result.segments:
            click.echo(f"note: every state of {hand} is unknown (untracked): nothing of it is "
                       "recognised", err=True)
        elif hand not in result.accuracy and annotated:
            click.echo(f"note: the annotations name nothing {hand} did, so it is not scored",
                       err=True)
    if not result.accuracy:
        if not annotated:
            click.echo(f"note: {demo} has no annotations (truth/), so nothing is scored",
                       err=True)
        return
    for hand, acc in result.accuracy.items():
        click.echo(f"{hand}_accuracy={100 * acc:.2f}")
    # Pooled over every scored frame, as the JSON form, eval and the demo have it: hands
    # with frames the tracker lost have fewer.
    click.echo(f"accuracy={100 * result.overall_accuracy:.2f}")


def _recognition_json(demo: Path, result, table, why, *, path: str) -> dict:
    """A recognised demonstration as one JSON document (what the text form prints); times in
    seconds to the microsecond (a segment ends one frame period after its last frame)."""
    def t(x: float) -> float:
        return round(float(x), 6)

    overall = result.overall_accuracy
    return {
        "demonstration": str(demo), "path": path,
        "segments": {hand: [{"start": t(s.start), "end": t(s.end), "activity": s.activity}
                            for s in segs] for hand, segs in result.segments.items()},
        "steps": [{"index": s.index, "hand": s.hand, "activity": s.activity,
                   "start": t(s.start), "end": t(s.end)} for s in table.steps],
        "constraints": [{"kind": c.kind, "a": c.a, "b": c.b} for c in table.constraints],
        "accuracy": dict(result.accuracy) or None,
        "overall_accuracy": overall,
        "explanations": [{"hand": w.hand, "start": t(w.segment.start), "end": t(w.segment.end),
                          "activity": w.segment.activity, "frames": list(w.frames),
                          "state": dict(zip(("motion", "acted_on", "in_hand"), w.state)),
                          "support": w.support, "generalised": w.explanation.generalised,
                          "text": w.explanation.text()} for w in why],
    }


@click.command()
@click.argument("demo", type=click.Path(path_type=Path))
@click.option("--model", "model_path", type=click.Path(path_type=Path), required=True,
              help="Model file to extend (rewritten in place when labelling succeeds).")
@click.option("--hand", required=True,
              help="The hand whose states are labelled, as the demonstration's manifest names "
                   "it (e.g. right_hand).")
@click.option("--from", "start", type=float, required=True, help="Segment start (s).")
@click.option("--to", "end", type=float, required=True, help="Segment end (s).")
@click.option("--activity", "name", required=True, help="The activity, e.g. Pour.")
@click.option("--rules", type=click.Path(path_type=Path), help="Rewrite the Prolog module too.")
@click.option("--store", "store_name", help="Also replace the RDF of graph:model/NAME.")
@click.option("--truth", is_flag=True, help="Label ground-truth states, not perceived ones.")
@_module_option
@click.pass_context
@_fail_cleanly
def label(ctx, demo, model_path, hand, start, end, name, rules, store_name, truth,
          module) -> None:
    """Active learning: name what a hand did in a segment; the model gains that activity."""
    from semrob.datasets.demonstration import check_folder
    from semrob.infer.online import rule_text
    from semrob.learn.activity import ActivityRecogniser
    from semrob.workflows import activity as wa
    for value, option in ((start, "--from"), (end, "--to")):
        if not math.isfinite(value):
            raise ValidationError(f"{value} is not a time (seconds on the demonstration's "
                                  "timeline)", where=option)
    check_name(name, "--activity")
    check_folder(demo)
    before = ActivityRecogniser.load(model_path)
    with _knowledge(ctx) as kb:
        _check_store(kb, store_name)
        module = _rules_module(kb, rules, module)
        model = wa.label(kb, before, demo, hand=hand, start=start, end=end, activity=name,
                         perceived=not truth, model_file=str(model_path))
        concluded = wa.activity_name(kb, name)
        _save_model(kb, model, model_path, rules, store_name, module)
    if (model.labels_, model.training_, model.rules_) == (before.labels_, before.training_,
                                                           before.rules_):
        click.echo(f"already labelled {name} so: the model is unchanged")
        return
    source = str(Path(demo).resolve())
    for old in before.labels_:
        inside, _ = old.split(source, hand, start, end)
        if inside:
            click.echo(f"replaced the earlier label {old.activity} of {old.hand} "
                       f"{old.start:g}-{old.end:g} s on {len(inside)} of its "
                       f"{len(old.rows)} frames")
    step = next(rule.step for rule in model.rules_ if rule.activity == concluded)
    click.echo(f"relearned the {step} rules from the training rows and the labelled states:")
    for rule in model.rules_:
        if rule.step == step:
            click.echo(f"{rule.step}: {rule_text(rule)}")


@click.command("eval")
@click.option("--out", type=click.Path(path_type=Path),
              help="Keep the generated demonstrations here (default: a temporary folder).")
@click.option("--figures", type=click.Path(path_type=Path), default=Path("eval-figures"),
              show_default=True, help="Folder for confusion.png and timeline.png.")
@click.option("--seed", type=click.IntRange(min=0), default=1, show_default=True)
@click.option("--format", "fmt", type=click.Choice(["table", "json"]), default="table")
@click.pass_context
@_fail_cleanly
def evaluate(ctx, out, figures, seed, fmt) -> None:
    """The protocols of method §1 on stand-in demonstrations, beside the published figures."""
    import tempfile
    from semrob.workflows import activity as wa
    # Checked before minutes of evaluation: the folder, and each figure it would hold.
    if figures.exists() and not figures.is_dir():
        raise ValidationError("is a file, not a folder for the figures", where=str(figures))
    if figures.is_dir():
        for name in wa.FIGURE_FILES:
            check_figure(figures / name)
    with _knowledge(ctx) as kb, tempfile.TemporaryDirectory(prefix="semrob-eval-") as tmp:
        result = wa.evaluate(kb, out or tmp, seed=seed)
    drawn = {figures / name: figure_bytes(figure, figures / name)
             for name, figure in wa.figures(result).items()}
    figures.mkdir(parents=True, exist_ok=True)
    write_outputs(drawn)  # every figure or none: no new confusion beside an old timeline
    written = list(drawn)
    if fmt == "json":
        click.echo(json.dumps({"rows": [vars(r) for r in result.rows],
                               "figures": [str(p) for p in written]}, indent=2))
        return
    click.echo(format_evaluation(result.rows))
    click.echo("figures: " + ", ".join(str(p) for p in written))


def format_evaluation(rows) -> str:
    """The evaluation table as text, our figure beside the published one."""
    def percent(value: float | None) -> str:
        return "—" if value is None else f"{100 * value:.2f}"

    lines = [f"{'protocol':<45} {'semrob':>7}  {'published':>9}  {'ceiling':>7}  "
             f"{'agree':>6}  frames"]
    for r in rows:
        lines.append(f"{r.protocol:<45} {100 * r.accuracy:7.2f}  {percent(r.published):>9}  "
                     f"{percent(r.ceiling):>7}  {percent(r.agreement):>6}  {r.frames}")
    lines.append("ceiling: the best any per-frame recogniser could score on those frames "
                 "(each state given its most frequent annotated label)")
    lines.append("agree: the frames on which the second annotator gives the first one's label")
    return "\n".join(lines)
