"""``semrob perceive`` and ``semrob datasets``: from sensors to states, and the stand-in data."""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import click

from semrob.cli_common import (_fail_cleanly, check_distinct, check_figure, check_writable,
                               figure_bytes, _kb_path, _open, is_remote, write_outputs)
from semrob.errors import KnowledgeBasePathError, ValidationError


@contextmanager
def _knowledge(ctx: click.Context):
    """The --kb knowledge base if there is one, else semrob's own ontology in memory."""
    from semrob.kb.knowledge_base import MARKER, KnowledgeBase
    if is_remote(ctx):
        with _open(ctx) as kb:
            yield kb
        return
    path = _kb_path(ctx)
    if (path / MARKER).is_file():
        with _open(ctx) as kb:
            yield kb
        return
    if path.is_file() or (path.is_dir() and any(path.iterdir())):
        # Something else is there: falling back to semrob's ontology would hide the mistake.
        raise KnowledgeBasePathError("is not a semrob knowledge base (name one with --kb, or "
                                     "no existing path to use semrob's own ontology)",
                                     where=str(path))
    kb = KnowledgeBase.in_memory()
    kb.load_semrob_ontology()
    try:
        yield kb
    finally:
        kb.close()


# DetectorConfig's fields, for --set's help (the detector module, with scipy, is imported only
# when a command runs; tests/test_cli_polish.py checks the two agree).
DETECTOR_SETTINGS = ("cutoff_hz", "order", "speed_threshold", "acted_on_distance",
                     "in_hand_distance", "approach_speed", "heading_cosine", "release_speed",
                     "skin_threshold", "min_duration")


def _settings(pairs: tuple[str, ...]):
    from semrob.perception.detector import DetectorConfig
    values = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep:
            raise ValidationError(f"expected NAME=VALUE, not {pair!r}", where="--set")
        try:
            values[name.strip()] = float(value)
        except ValueError:
            raise ValidationError(f"{value!r} is not a number", where=f"--set {name}") from None
    return DetectorConfig().with_values(**values)


@click.command()
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), required=True,
              help="States CSV to write (time,hand,motion,acted_on,in_hand).")
@click.option("--online", is_flag=True, help="Push frame by frame through the online detector.")
@click.option("--set", "settings", multiple=True, metavar="NAME=VALUE",
              help="Change a detector threshold, e.g. --set speed_threshold=0.05 "
                   "(repeatable). NAME is one of " + ", ".join(DETECTOR_SETTINGS) + ".")
@click.option("--figure", type=click.Path(path_type=Path),
              help="Also write the timeline figure here (PNG, PDF, SVG... by its extension).")
@click.pass_context
@_fail_cleanly
def perceive(ctx, input_path: Path, out: Path, online: bool, settings, figure) -> None:
    """Per-hand states (motion, acted-on, in-hand) of a demonstration folder or a video."""
    from semrob.workflows import perceive as pw
    config = _settings(settings)
    pw.check_input(input_path)  # a typo is said before the knowledge base is opened
    check_writable(out)
    if figure is not None:
        check_distinct([out, figure])
        check_figure(figure)
    with _knowledge(ctx) as kb:
        perceived = pw.perceive_any(input_path, kb, config=config, online=online)
    outputs: dict[Path, str | bytes] = {out: pw.states_csv(perceived.states)}
    if figure is not None:
        from semrob.perception.displays import StateTimelineDisplay
        outputs[figure] = figure_bytes(StateTimelineDisplay.from_states(
            perceived.states, speed_threshold=config.speed_threshold).figure_, figure)
    write_outputs(outputs)  # both or neither
    from semrob.perception.detector import MOTION_NAMES
    for hand, s in perceived.states.items():
        counts = {name: int((s.motion == code).sum()) for code, name in MOTION_NAMES.items()}
        click.echo(f"{hand}: {len(s)} frames, " + ", ".join(f"{k} {v}" for k, v in counts.items()
                                                               if v), err=True)
    click.echo(str(out))
    if figure is not None:
        click.echo(str(figure))


@click.group()
def datasets() -> None:
    """Seeded stand-in demonstrations: generate, list, validate."""


@datasets.command("list")
def list_scenarios() -> None:
    """The scenarios and their variations."""
    from semrob.datasets import standin
    for scenario in standin.SCENARIOS:
        names = ", ".join(name for name, _ in standin.variations(scenario))
        click.echo(f"{scenario}: {names}")


@datasets.command()
@click.argument("scenario")
@click.option("--out", type=click.Path(path_type=Path), required=True,
              help="Folder to write into, one demonstration folder per variation.")
@click.option("--seed", type=click.IntRange(min=0), default=1, show_default=True,
              help="Random seed: the same seed writes the same demonstrations.")
@click.option("--variation", "only", help="Only this variation (see `datasets list`).")
@_fail_cleanly
def generate(scenario: str, out: Path, seed: int, only: str | None) -> None:
    """Write a scenario's demonstrations (every standard variation) under OUT."""
    from semrob.datasets import standin
    if scenario not in standin.SCENARIOS:
        raise ValidationError(f"unknown scenario {scenario!r}; known: "
                              + ", ".join(standin.SCENARIOS), where="scenario")
    chosen = standin.variations(scenario)
    if only is not None:
        chosen = [(n, v) for n, v in chosen if n == only]
        if not chosen:
            raise ValidationError(f"scenario {scenario} has no variation {only!r}",
                                  where="--variation")
    # Every target checked before the first is written: a failure part-way would leave a mix
    # of old and new demonstrations.
    if out.exists() and not out.is_dir():
        raise ValidationError("is a file, not a folder", where=str(out))
    for name, _ in chosen:
        standin.check_target(out / name, scenario)
    for i, (name, variation) in enumerate(chosen):
        folder = standin.generate(scenario, out / name, seed=seed * 1000 + i,
                                  variation=variation, name=name)
        click.echo(str(folder))


@datasets.command()
@click.argument("root", type=click.Path(path_type=Path))
@click.option("--format", "fmt", type=click.Choice(["table", "json"]), default="table")
@click.pass_context
@_fail_cleanly
def validate(ctx, root: Path, fmt: str) -> None:
    """Check every demonstration under ROOT; where truth exists, report detector agreement."""
    from semrob.workflows import perceive as pw
    if not root.exists():
        raise ValidationError("no such folder", where=str(root))
    from semrob.workflows import activity as wa
    with _knowledge(ctx) as kb:
        def names_classes(folder: Path, truth) -> None:  # every annotated activity, as learn
            for annotator in truth.activities:
                wa.annotated_segments(kb, folder, truth, annotator)
        report = pw.validate_tree(root, kb, check_truth=names_classes)
    if fmt == "json":
        click.echo(json.dumps(report, indent=2))
    else:
        for row in report["demonstrations"]:
            hands = " ".join(f"{h}={100 * v:.1f}%" for h, v in row["agreement"].items())
            variation = row["variation"]
            if isinstance(variation, dict):  # a manifest's variation: its settings, by name
                variation = " ".join(f"{k}={v}" for k, v in variation.items())
            click.echo(f"{row['path']}: ok {row['scenario']} {variation} {hands}")
        click.echo(f"demonstrations={len(report['demonstrations'])} "
                   f"worst_agreement={100 * report['worst_agreement']:.2f}")
