"""The estimators' contract (scikit-learn's, and one addition): nothing learned before fit,
NotFittedError when used unfitted, a failed fit leaves the estimator as it was, and input
that does not fit is one ValidationError naming what is wrong."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from semrob.datasets.arff import read_arff
from semrob.errors import NotFittedError, ValidationError
from semrob.export.j48_text import to_j48_text
from semrob.learn import c45_arff as ca
from semrob.learn.activity import ActivityRecogniser
from semrob.learn.behaviour import MultiContextKNN
from semrob.learn.c45 import C45
from semrob.learn.ordering import PairwiseOrderSVM

EXAMPLES = Path("/usr/share/doc/weka/examples")


@pytest.fixture(scope="module")
def iris():
    return ca.table(read_arff(EXAMPLES / "iris.arff"))


def _fit(table, model=None, **changes):
    args = dict(kinds=table.kinds, n_values=table.n_values, classes=table.classes,
                names=table.names)
    X, y = changes.pop("X", table.X), changes.pop("y", table.y)
    args.update(changes)
    return (model or C45()).fit(X, y, **args)


def test_c45_used_unfitted_says_so(iris):
    for use in (lambda m: m.predict(iris.X), lambda m: m.predict_proba(iris.X),
                lambda m: m.num_leaves(), lambda m: to_j48_text(m, iris.values)):
        with pytest.raises(NotFittedError, match="learned nothing"):
            use(C45())


@pytest.mark.parametrize("changes, where, says", [
    (dict(y="classes"), "y", "numbers"),
    (dict(y=np.zeros(3)), "y", "3 class values for 150 rows"),
    (dict(classes=("a", "b")), "y", "no index of its 2 values"),
    (dict(kinds=["numeric"] * 3), "kinds", "3 entries for 4 attributes"),
    (dict(kinds=["numeric", "numeric", "numeric", "foo"]), "kinds", "'foo'"),
    (dict(weights=np.full(150, np.nan)), "weights", "finite number of at least 0"),
    (dict(weights=-np.ones(150)), "weights", "finite number of at least 0"),
    (dict(weights=np.ones(3)), "weights", "3 weights for 150 rows"),
    (dict(X=np.zeros(150)), "X", "matrix"),
])
def test_c45_input_that_does_not_fit_is_refused_naming_it(iris, changes, where, says):
    if isinstance(changes.get("y"), str):
        changes["y"] = np.array(["a"] * 150)
    with pytest.raises(ValidationError, match=says) as caught:
        _fit(iris, **changes)
    assert caught.value.where == where


def test_c45_settings_and_prediction_input_are_checked(iris):
    for model, where in ((C45(confidence="0.25"), "-C"), (C45(min_leaf=2.5), "-M")):
        with pytest.raises(ValidationError) as caught:
            _fit(iris, model)
        assert caught.value.where == where
    model = _fit(iris)
    with pytest.raises(ValidationError, match="5 attributes, but the tree was grown on 4"):
        model.predict(np.hstack([iris.X[:3], iris.X[:3, :1]]))
    with pytest.raises(ValidationError, match="matrix"):
        model.predict(iris.X[0])


def test_c45_a_failed_refit_leaves_the_tree_it_had(iris):
    model = _fit(iris)
    text, proba = to_j48_text(model, iris.values), model.predict_proba(iris.X)
    with pytest.raises(ValidationError, match="no instance has a class value"):
        _fit(iris, model, y=np.full(150, np.nan))
    assert to_j48_text(model, iris.values) == text
    assert np.array_equal(model.predict_proba(iris.X), proba)
    fresh = C45()
    with pytest.raises(ValidationError):
        _fit(iris, fresh, y=np.full(150, np.nan))
    assert vars(fresh) == vars(C45())  # nothing learned is left behind


def _contexts(rng, rows=12):
    return {"a": rng.normal(size=(rows, 3)), "b": rng.normal(size=(rows, 2))}


def test_knn_contract():
    rng = np.random.default_rng(1)
    X, y = _contexts(rng), np.array(list("xyz") * 4)
    with pytest.raises(NotFittedError):
        MultiContextKNN().predict(X)
    with pytest.raises(ValidationError, match="k must be a whole number"):
        MultiContextKNN(k=0).fit(X, y)
    model = MultiContextKNN().fit(X, y)
    before = model.predict_proba(X)
    with pytest.raises(ValidationError, match="context z has 0 observed rows"):
        model.fit({"a": X["a"], "z": np.full((12, 3), np.nan)}, y)
    assert model.contexts_ == ["a", "b"] and np.array_equal(model.predict_proba(X), before)
    unseen = {name: rows.copy() for name, rows in X.items()}
    for rows in unseen.values():
        rows[[2, 5]] = np.nan
    assert not model.predict_proba(unseen)[[2, 5]].any()
    with pytest.raises(ValidationError, match=r"2 rows are observed in no context .*row 2\)"):
        model.predict(unseen)


def test_pairwise_order_contract():
    rng = np.random.default_rng(2)
    X = _contexts(rng, rows=10)
    weight = X["a"][:, 0]
    first, second = np.array([j for j in range(10) for i in range(10) if i != j]), np.array(
        [i for j in range(10) for i in range(10) if i != j])
    y = (weight[first] > weight[second]).astype(int)
    with pytest.raises(NotFittedError):
        PairwiseOrderSVM().predict(X, first, second)
    model = PairwiseOrderSVM().fit(X, first, second, y)
    before = model.predict(X, first, second)
    with pytest.raises(ValidationError, match="outside context"):
        model.fit({"c": X["a"]}, first + 100, second, y)
    assert model.contexts_ == ["a", "b"] and np.array_equal(model.predict(X, first, second),
                                                             before)
    with pytest.raises(ValidationError, match="no context saw pairs with both answers"):
        PairwiseOrderSVM().fit(X, first, second, np.ones_like(y))
    with pytest.raises(ValidationError, match="context b is missing"):
        model.predict({"a": X["a"]}, first, second)


S = "http://semrob.org/ontology/semrob.owl#"


def _states(times: int = 3):
    knife, bread, cup = S + "Knife", S + "Bread", S + "Cup"
    motion = ["move", "move", "tool_use", "tool_use", "not_move", "not_move"] * times
    acted = [cup, cup, bread, bread, "none", "none"] * times
    held = ["none", "none", knife, knife, "none", "none"] * times
    labels = ["Reach", "Reach", "Cut", "Cut", "Idle", "Idle"] * times
    return motion, acted, held, labels


def _fit_activities(model, motion, acted, held, labels):
    return model.fit(motion, acted, held, labels, generalise=lambda c: S + "Something",
                     is_granular=lambda a: a == "Cut")


@pytest.mark.parametrize("change, says", [
    (dict(level="nope"), "level"),
    (dict(labels=["Re ach"] * 18), "'Re ach' is not a valid IRI or name"),
    (dict(acted=["bread"] * 18), "is not a class IRI"),
])
def test_activity_fit_refuses_what_its_model_file_could_not_hold(tmp_path, change, says):
    from semrob.learn.activity import ActivityRecogniser
    motion, acted, held, labels = _states()
    args = {"motion": motion, "acted": acted, "held": held, "labels": labels}
    level = change.pop("level", None)
    args.update(change)
    model = ActivityRecogniser(level=level) if level else ActivityRecogniser()
    with pytest.raises(ValidationError, match=says):
        _fit_activities(model, *args.values())
    assert not model.__dict__.keys() - {"level", "confidence", "min_leaf"}  # nothing learned


def test_activity_labels_need_one_motion_object_and_held_object_per_state():
    from semrob.learn.activity import ActivityRecogniser
    model = _fit_activities(ActivityRecogniser(), *_states())
    with pytest.raises(ValidationError, match="5 motions, 1 acted-on and 1 in-hand"):
        model.add_activity(["move"] * 5, [S + "Cup"], ["none"], "Reach",
                           generalise=lambda c: S + "Something", is_granular=lambda a: False)


def test_activity_labelling_refuses_what_the_model_file_could_not_hold():
    from semrob.learn.activity import ActivityRecogniser
    model = _fit_activities(ActivityRecogniser(), *_states())
    before = model.to_json()
    with pytest.raises(ValidationError, match="'Re ach' is not a valid IRI or name"):
        model.add_activity(["move"] * 20, [S + "Bread"] * 20, [S + "Knife"] * 20, "Re ach",
                           generalise=lambda c: S + "Something", is_granular=lambda a: False)
    assert model.to_json() == before


@pytest.mark.parametrize("make, changes", [
    (lambda: C45(), dict(confidence=0.1, min_leaf=5, unpruned=True)),
    (lambda: MultiContextKNN(), dict(k=7)),
    (lambda: PairwiseOrderSVM(), dict(C=2.0, kernel="linear", symmetric=False)),
    (lambda: ActivityRecogniser(), dict(min_leaf=3, confidence=0.2)),
])
def test_parameters_are_read_set_and_cloned_as_scikit_learn_does(make, changes):
    from sklearn.base import clone
    model = make()
    defaults = model.get_params()
    assert set(changes) <= set(defaults)
    assert model.set_params(**changes) is model
    assert model.get_params() == {**defaults, **changes}
    copy = clone(model)
    assert copy is not model and type(copy) is type(model)
    assert copy.get_params() == model.get_params()
    with pytest.raises(ValidationError, match="has no parameter 'speed'") as caught:
        model.set_params(speed=1)
    assert caught.value.where.endswith(".set_params")
    assert model.get_params() == {**defaults, **changes}


def test_a_clone_of_a_fitted_tree_is_unfitted_and_grows_the_same_tree(iris):
    from sklearn.base import clone
    fitted = _fit(iris, C45(min_leaf=4))
    copy = clone(fitted)
    with pytest.raises(NotFittedError):
        copy.predict(iris.X)
    assert to_j48_text(_fit(iris, copy), iris.values) == to_j48_text(fitted, iris.values)


def test_c45_score_is_weighted_accuracy_leaving_out_rows_with_no_class(iris):
    model = _fit(iris)
    right = model.predict(iris.X) == iris.y
    assert model.score(iris.X, iris.y) == pytest.approx(right.mean())
    y = iris.y.astype(float).copy()
    y[:10] = np.nan
    w = np.linspace(0.5, 2.0, len(y))
    expected = (w[10:] * right[10:]).sum() / w[10:].sum()
    assert model.score(iris.X, y, sample_weight=w) == pytest.approx(expected)
    with pytest.raises(ValidationError) as caught:
        model.score(iris.X, y, sample_weight=np.ones(3))
    assert caught.value.where == "sample_weight"
    with pytest.raises(ValidationError, match="no row with a class value"):
        model.score(iris.X, np.full(len(y), np.nan))
    with pytest.raises(ValidationError, match="class: 5.0 is no index of its 3 values") as caught:
        model.score(iris.X, iris.y + 5)
    assert caught.value.where == "y"
    # As `semrob c45` prints it: Weka's Evaluation, not classifyInstance, decides each row.
    assert model.score(iris.X, iris.y) == pytest.approx(
        ca.percent_correct(iris, model.predict_proba(iris.X)) / 100)
