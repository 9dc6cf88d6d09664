"""``semrob behaviour``: behaviour-grounded object perception on the real CY101 files."""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import click

from semrob.cli_common import _fail_cleanly, _open, _stderr_console
from semrob.errors import ValidationError

FORMATS = ("table", "json")


def _common(fn):
    """The options every evaluation subcommand takes."""
    fn = click.option("--seed", type=click.IntRange(min=0), default=1, show_default=True,
                      help="Seed of folds, random context subsets and ordering sets.")(fn)
    fn = click.option("--modality", "modalities", multiple=True,
                      help="Use only this modality (repeatable), e.g. haptics.")(fn)
    fn = click.option("--behaviour", "behaviours", multiple=True,
                      help="Use only this behaviour (repeatable), e.g. lift_slow.")(fn)
    fn = click.option("--format", "fmt", type=click.Choice(FORMATS), default="table",
                      show_default=True)(fn)
    fn = click.option("--quirks", "show_quirks", is_flag=True,
                      help="List every quirk of the files (row by row) on stderr.")(fn)
    fn = click.argument("data_dir", type=click.Path(path_type=Path))(fn)
    return fn


def _run(data_dir: Path, tasks, behaviours, modalities, seed: int, **kwargs):
    from semrob.workflows import behaviour as wf
    console = _stderr_console()
    with console.status("CY101") as status:
        return wf.evaluate(data_dir, tasks=tasks, behaviours=behaviours or None,
                           modalities=modalities or None, seed=seed,
                           progress=lambda text: status.update(f"CY101: {text}"), **kwargs)


def _report_quirks(evaluation, show_all: bool) -> None:
    data = evaluation.data
    counts = ", ".join(f"{v} {k}" for k, v in sorted(data.quirk_counts().items()))
    excluded = sum(q.excluded for q in data.quirks)
    click.echo(f"semrob: {data.root}: {len(data.quirks)} quirks ({counts}); "
               f"{excluded} rows excluded", err=True)
    if show_all:
        for q in data.quirks:
            click.echo(f"  {q}", err=True)


def _emit(evaluation, fmt: str, show_quirks: bool, table) -> None:
    from semrob.workflows import behaviour as wf
    _report_quirks(evaluation, show_quirks)
    if fmt == "json":
        click.echo(json.dumps(wf.to_json(evaluation), indent=2))
    else:
        table(evaluation)


def _grid(title: str, per_context: dict[str, float]) -> None:
    from rich.console import Console
    from rich.table import Table
    from semrob.learn.behaviour_eval import context_grid
    behaviours, modalities, cells = context_grid(per_context)
    table = Table(title=title)
    table.add_column("behaviour")
    for m in modalities:
        table.add_column(m, justify="right")
    for b in behaviours:
        table.add_row(b, *(f"{100 * cells[b, m]:.1f}" if (b, m) in cells else "—"
                           for m in modalities))
    Console().print(table)


@contextmanager
def _store_target(ctx: click.Context, store_kb: bool):
    """The knowledge base ``--store`` writes into, opened (and locked) before the evaluation
    runs, so a missing or busy one is refused before minutes of work; None without it."""
    if not store_kb:
        yield None
        return
    with _open(ctx) as kb:
        yield kb


def _store(kb, evaluation) -> None:
    from semrob.workflows import behaviour as wf
    stored = wf.store(kb, evaluation)
    for graph, n in stored.graphs.items():
        click.echo(f"stored {n} quads in <{graph}>", err=True)


@click.group()
def behaviour() -> None:
    """Behaviour-grounded object perception on CY101 feature files (method §4)."""


@behaviour.command()
@_common
@click.option("--curve/--no-curve", default=False, show_default=True,
              help="Also the accuracy against the number of contexts.")
@click.option("--repeats", type=click.IntRange(min=1), default=200, show_default=True,
              help="Random context subsets per size for --curve.")
@_fail_cleanly
def recognise(data_dir, fmt, behaviours, modalities, seed, show_quirks, curve, repeats) -> None:
    """Object recognition: a k-NN (k = 3) per context, summed; 5-fold CV by trial."""
    evaluation = _run(data_dir, ["recognise"], behaviours, modalities, seed, curve=curve,
                      repeats=repeats)

    def table(ev):
        r = ev.recognition
        _grid("object recognition accuracy (%) per context", r.per_context)
        if ev.curve is not None:
            for size, mean, std in zip(ev.curve.sizes, ev.curve.mean, ev.curve.std):
                click.echo(f"contexts={size} accuracy={100 * mean:.2f} std={100 * std:.2f}")
        click.echo(f"contexts={len(r.per_context)} rows={r.rows}")
        click.echo(f"accuracy={100 * r.accuracy:.2f}")
    _emit(evaluation, fmt, show_quirks, table)


@behaviour.command()
@_common
@_fail_cleanly
def group(data_dir, fmt, behaviours, modalities, seed, show_quirks) -> None:
    """Normalised-cut split of every pair of categories from the objects' confusions."""
    evaluation = _run(data_dir, ["group"], behaviours, modalities, seed)

    def table(ev):
        g = ev.grouping
        for p in g.pairs:
            if not p.perfect:
                click.echo(f"imperfect {p.categories[0]} {p.categories[1]}")
        click.echo(f"perfect={g.perfect} pairs={len(g.pairs)}")
    _emit(evaluation, fmt, show_quirks, table)


@behaviour.command()
@_common
@click.option("--store", "store_kb", is_flag=True,
              help="Type every object with its recognised class in the knowledge base.")
@click.pass_context
@_fail_cleanly
def categorise(ctx, data_dir, fmt, behaviours, modalities, seed, show_quirks, store_kb) -> None:
    """Category recognition of objects never seen in training (object-based 5-fold CV)."""
    with _store_target(ctx, store_kb) as kb:
        evaluation = _run(data_dir, ["categorise"], behaviours, modalities, seed)
        _categorise_output(evaluation, fmt, show_quirks)
        if kb is not None:
            _store(kb, evaluation)


def _categorise_output(evaluation, fmt: str, show_quirks: bool) -> None:
    """Print the categorisation: per-context grid, F-measures, accuracy=NN.NN last."""
    def table(ev):
        c = ev.categorisation
        _grid("category recognition accuracy (%) per context", c.per_context)
        for category, f in c.f_measure.items():
            click.echo(f"f_measure {category} {f:.3f}")
        click.echo(f"accuracy={100 * c.accuracy:.2f}")
    _emit(evaluation, fmt, show_quirks, table)


@behaviour.command()
@_common
@click.option("--property", "properties", type=click.Choice(["weight", "height"]),
              multiple=True, help="Order by this property (repeatable; default both).")
@click.option("--store", "store_kb", is_flag=True,
              help="Write heavierThan / tallerThan relations into the knowledge base.")
@click.pass_context
@_fail_cleanly
def order(ctx, data_dir, fmt, behaviours, modalities, seed, show_quirks, properties,
          store_kb) -> None:
    """Pairwise ordering by weight and height (SVM per context, accuracy-weighted vote)."""
    with _store_target(ctx, store_kb) as kb:
        evaluation = _run(data_dir, ["order"], behaviours, modalities, seed,
                          properties=properties or ("weight", "height"))
        _order_output(evaluation, fmt, show_quirks)
        if kb is not None:
            _store(kb, evaluation)


def _order_output(evaluation, fmt: str, show_quirks: bool) -> None:
    """Print each ordering: per-context grid, then its accuracy and pairs."""
    def table(ev):
        for prop, o in ev.orderings.items():
            _grid(f"ordering by {prop}: accuracy (%) per context", o.per_context)
            click.echo(f"{prop}_accuracy={100 * o.accuracy:.2f} pairs={o.pairs} "
                       f"sets={len(o.sets)}")
    _emit(evaluation, fmt, show_quirks, table)


@behaviour.command()
@click.argument("data_dir", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), required=True,
              help="Folder for report.md and its figures.")
@click.option("--seed", type=click.IntRange(min=0), default=1, show_default=True)
@click.option("--repeats", type=click.IntRange(min=1), default=200, show_default=True,
              help="Random context subsets per size for the curve.")
@click.option("--store", "store_kb", is_flag=True,
              help="Also write categories and orderings into the knowledge base.")
@click.pass_context
@_fail_cleanly
def report(ctx, data_dir, out, seed, repeats, store_kb) -> None:
    """Run all four evaluations and write a Markdown report with tables and PNG figures."""
    from semrob.workflows import behaviour as wf
    if out.exists() and not out.is_dir():  # refused before the data is read
        raise ValidationError("is a file, not a folder for the report", where=str(out))
    with _store_target(ctx, store_kb) as kb:
        evaluation = _run(data_dir, wf.TASKS, (), (), seed, repeats=repeats)
        _report_quirks(evaluation, False)
        if kb is not None:
            _store(kb, evaluation)
    path = wf.write_report(evaluation, out)
    click.echo(str(path))
