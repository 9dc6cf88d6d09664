"""``semrob c45``: Weka-compatible C4.5 on ARFF files."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from semrob.cli_common import _fail_cleanly


def _tree_options(fn):
    fn = click.option("-U", "unpruned", is_flag=True, help="Do not prune (J48 -U).")(fn)
    fn = click.option("-M", "min_leaf", type=click.IntRange(min=1), default=2, show_default=True,
                      help="Minimum instances per leaf (J48 -M).")(fn)
    fn = click.option("-C", "confidence", type=click.FloatRange(0.0, 0.5, min_open=True),
                      default=0.25, show_default=True,
                      help="Confidence factor for pruning (J48 -C).")(fn)
    return fn


@click.group()
def c45() -> None:
    """C4.5 decision trees, faithful to Weka's J48 (the class is the last attribute)."""


@c45.command()
@click.argument("train", type=click.Path(path_type=Path))
@click.option("--test", type=click.Path(path_type=Path), help="Evaluate on this ARFF file (rows without a class value are only classified).")
@click.option("--predictions", is_flag=True, help="Print predicted=LABEL per test row.")
@_tree_options
@_fail_cleanly
def train(train: Path, test: Path | None, predictions: bool, confidence: float, min_leaf: int,
          unpruned: bool) -> None:
    """Print the tree, then (with --predictions) one prediction per row, then accuracy=NN.NN
    (accuracy=nan when no test row has a class value)."""
    from semrob.datasets.arff import read_arff
    from semrob.learn import c45_arff as ca
    from semrob.export.j48_text import to_j48_text
    from semrob.learn.c45 import classify
    data = ca.table(read_arff(train), source=str(train))
    target = data
    if test is not None:  # read and checked before anything is printed
        target = ca.aligned(data, ca.table(read_arff(test), source=str(test), labelled=False))
    model = ca.fit(data, confidence=confidence, min_leaf=min_leaf, unpruned=unpruned)
    # As Weka: each row's printed class is classifyInstance's, the accuracy is Evaluation's
    # (the two can differ on probabilities tied within 1e-6).
    proba = model.predict_proba(target.X)
    click.echo(to_j48_text(model, data.values))
    if predictions:
        for p in classify(proba):
            click.echo(f"predicted={target.classes[p]}")
    known = ~np.isnan(target.y)
    if test is None:
        click.echo("(no --test: the accuracy is on the training data)")
    if not known.any():  # a file of rows to classify, as Weka's -T with -p takes
        click.echo("(no test row has a class value: there is no accuracy)")
        click.echo("accuracy=nan")
        return
    accuracy = ca.percent_correct(target, proba)
    if np.isnan(proba).any():
        click.echo("(the training weights sum to more than a float holds: the class "
                   "probabilities are NaN, and such rows are unclassified, as in Weka)")
    if np.isnan(accuracy):
        weights = target.weights[known] if target.weights is not None else None
        why = ("their weights sum to more than a float holds" if weights is not None
               and np.any(weights > 0) else "every test row with a class value has weight 0")
        click.echo(f"({why}: there is no accuracy)")
    click.echo(f"accuracy={accuracy:.2f}")


@c45.command()
@click.argument("data_file", metavar="FILE", type=click.Path(path_type=Path))
@click.option("--folds", type=click.IntRange(min=2), default=10, show_default=True,
              help="Number of stratified folds (Weka's -x).")
@click.option("--seed", type=int, default=1, show_default=True,
              help="Seed of the fold shuffle (Weka's -s).")
@_tree_options
@_fail_cleanly
def cv(data_file: Path, folds: int, seed: int, confidence: float, min_leaf: int,
       unpruned: bool) -> None:
    """Cross-validated accuracy on Weka's own stratified, seeded folds (accuracy=NN.NN last)."""
    from semrob.datasets.arff import read_arff
    from semrob.learn import c45_arff as ca
    data = ca.table(read_arff(data_file), source=str(data_file))
    accuracy = ca.cross_validate(data, folds, seed, confidence=confidence, min_leaf=min_leaf,
                                 unpruned=unpruned)
    scored = ~np.isnan(data.y)
    from semrob.learn.c45 import sequential_sum
    weight = ("" if (data.weights == 1).all() else
              f" weight={sequential_sum(0.0, data.weights[scored]):g}")  # inf past MAX_VALUE
    click.echo(f"folds={folds} seed={seed} rows={int(scored.sum())}{weight}")
    click.echo(f"accuracy={accuracy:.2f}")
