"""The behaviour-grounded learners checked against the libraries they stand on."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from sklearn.neighbors import KNeighborsClassifier
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from semrob.datasets import cy101
from semrob.errors import ValidationError
from semrob.learn import behaviour_eval as be
from semrob.learn.behaviour import MultiContextKNN, count_votes, neighbour_order, votes_among
from semrob.learn.grouping import ncut_value, normalised_cut
from semrob.learn.ordering import PairwiseOrderSVM, pair_features, weighted_vote


@pytest.fixture(scope="module")
def rows(cy101_dir):
    data = cy101.load(cy101_dir, behaviours=["lift_slow", "shake", "look"],
                      modalities=["haptics", "audio", "color"])
    return cy101.interactions(data)


def test_trial_votes_are_scikit_learns_knn_fold_by_fold(rows):
    votes = be.trial_votes(rows, pairs=False)
    labels = np.array(votes.objects)[votes.labels]
    for name, features in rows.X.items():
        seen = ~np.isnan(features).any(axis=1)
        for trial in (1, 4):
            train = seen & (rows.trials != trial)
            test = seen & (rows.trials == trial)
            knn = KNeighborsClassifier(3, algorithm="brute").fit(features[train], labels[train])
            ours = count_votes(votes.votes[name][test], len(votes.objects))
            expected = knn.predict_proba(features[test])
            cols = np.searchsorted(votes.objects, knn.classes_)
            np.testing.assert_allclose(ours[:, cols] / 3, expected)


def test_votes_among_a_subset_equal_knn_fitted_on_that_subset(rows):
    features = rows.X["lift_slow_haptics"]
    objects = np.array(sorted(set(rows.objects)))
    label = np.searchsorted(objects, rows.objects)
    seen = ~np.isnan(features).any(axis=1)
    train = seen & (rows.trials != 2)
    test = seen & (rows.trials == 2)
    order = neighbour_order(features[train], features[test])
    allowed = np.zeros(len(objects), dtype=bool)
    pair = [o for o in objects if o.startswith(("cup_", "ball_"))]
    allowed[np.searchsorted(objects, pair)] = True
    got = votes_among(label[train][order], allowed)
    sub = train & allowed[label]
    knn = KNeighborsClassifier(3, algorithm="brute").fit(features[sub], label[sub])
    want = knn.kneighbors(features[test], return_distance=False)
    np.testing.assert_array_equal(got, label[sub][want])


def test_multicontext_knn_sums_context_probabilities_and_skips_unobserved_rows(rows):
    y = rows.objects
    train = rows.trials != 5
    X_train = {c: m[train] for c, m in rows.X.items()}
    X_test = {c: m[~train] for c, m in rows.X.items()}
    model = MultiContextKNN().fit(X_train, y[train])
    assert model.fit(X_train, y[train]) is model and hasattr(model, "classes_")
    per = model.context_proba(X_test)
    total = sum(per.values())
    np.testing.assert_allclose(model.predict_proba(X_test),
                               total / total.sum(axis=1, keepdims=True))
    assert model.score(X_test, y[~train]) > 0.9
    gap = {c: m.copy() for c, m in X_test.items()}
    gap["lift_slow_haptics"][0] = np.nan
    assert per["lift_slow_haptics"][0].sum() == 1.0
    assert model.context_proba(gap)["lift_slow_haptics"][0].sum() == 0.0
    with pytest.raises(ValidationError, match="context lift_slow_audio is missing"):
        model.predict({"lift_slow_haptics": X_test["lift_slow_haptics"]})


def test_normalised_cut_follows_the_generalised_fiedler_vector():
    rng = np.random.default_rng(3)
    W = rng.random((10, 10))
    W[:5, 5:] *= 0.1
    W[5:, :5] *= 0.1
    W = (W + W.T) / 2
    split = normalised_cut(W)
    assert sorted(np.bincount(split.labels)) == [5, 5]
    assert len(set(split.labels[:5])) == 1 and split.labels[0] != split.labels[5]
    D = np.diag(W.sum(axis=1))
    values, vectors = scipy.linalg.eigh(D - W, D)
    fiedler = vectors[:, 1]
    ours = split.embedding[:, 0]
    cosine = abs(ours @ fiedler) / np.linalg.norm(ours) / np.linalg.norm(fiedler)
    assert cosine > 0.999
    # No other split along any threshold of the true Fiedler vector cuts cheaper.
    order = np.argsort(fiedler)
    best = min(ncut_value(W, np.isin(np.arange(10), order[k:]).astype(int)) for k in range(1, 10))
    assert split.ncut == pytest.approx(best)
    with pytest.raises(ValidationError, match="symmetric"):
        normalised_cut(np.triu(W))
    for bad in (np.inf, np.nan):
        odd = W.copy()
        odd[3, 3] = bad
        with pytest.raises(ValidationError, match=rf"finite numbers; W\[3, 3\] is {bad}"):
            normalised_cut(odd)


def test_pairwise_svm_on_the_factorised_kernel_is_svc_on_the_pair_rows():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, 6))
    value = X[:, 0] * 2 + rng.normal(scale=0.1, size=40)
    first, second = np.array([(j, i) for j in range(40) for i in range(40) if i != j]).T
    y = (value[first] > value[second]).astype(int)
    train = rng.random(len(y)) < 0.3
    for kernel in ("rbf", "linear"):
        ours = PairwiseOrderSVM(kernel=kernel, symmetric=False).fit(
            {"c": X}, first[train], second[train], y[train])
        rows = np.unique(np.concatenate([first[train], second[train]]))
        scaler = StandardScaler().fit(X[rows])
        Z = scaler.transform(X)
        ref = SVC(kernel=kernel, gamma=1 / 12).fit(pair_features(Z, first[train], second[train]),
                                                   y[train])
        got = ours.context_predict({"c": X}, first[~train], second[~train])["c"]
        want = ref.predict(pair_features(Z, first[~train], second[~train]))
        assert (got == want).mean() > 0.995, kernel
        assert (got == y[~train]).mean() > 0.9


def test_weighted_vote_counts_each_context_by_its_weight():
    answers = {"a": np.array([1, 0, -1, 1]), "b": np.array([0, 0, 1, -1])}
    np.testing.assert_array_equal(weighted_vote(answers, {"a": 2.0, "b": 1.0}), [1, 0, 1, 1])
    np.testing.assert_array_equal(weighted_vote(answers, {"a": 0.5, "b": 1.0}), [0, 0, 1, 1])
    assert be.vote_weight(0.5) == 0.0 and be.vote_weight(0.4) == 0.0
    assert be.vote_weight(0.9) > be.vote_weight(0.7) > 0
    assert be.vote_weight(0.9) == pytest.approx(be.vote_weight(0.9, "log-odds") ** 2)
    assert be.vote_weight(0.7, "accuracy") == 0.7
    with pytest.raises(ValidationError, match="weighting"):
        be.vote_weight(0.7, "cubic")


def test_ordering_sets_keep_only_sets_whose_pairs_all_differ_by_ten_percent():
    values = {f"o{i}": v for i, v in enumerate([1.0, 1.05, 2.0, 3.0, 4.5, 7.0, 10.0, 10.5])}
    sets, rejected = be.ordering_sets(values, list(values), n_sets=5, seed=2)
    assert sets and rejected > 0
    for members in sets.values():
        assert len(members) == 5
        assert not {"o0", "o1"} <= set(members) and not {"o6", "o7"} <= set(members)


def test_object_folds_hold_out_one_object_per_category():
    objects = [f"{c}_{i}" for c in ("cup", "ball", "can") for i in range(5)]
    folds = be.object_folds(objects, 5, seed=4)
    assert sorted(o for f in folds for o in f) == sorted(objects)
    assert all(sorted(be.category_of(o) for o in f) == ["ball", "can", "cup"] for f in folds)
