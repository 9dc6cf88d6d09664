"""Behaviour-grounded object recognisers (method §4): one k-NN per context, summed.

A *context* is one behaviour–modality pair; its data is a feature matrix with one row per
interaction. Rows a context did not observe are NaN and are never filled: such a row simply
gets no vote from that context. ``Pr_c(o | x)`` is the share of the k nearest neighbours with
label ``o`` and the combined ``Pr(o | X) = Σ_c Pr_c(o | x_c)``.

The estimators follow scikit-learn's contract (``fit`` returns self, learned attributes end in
``_``) and use its k-NN. The cross-validation protocols need, for every test row, the k nearest
training rows *among a subset of labels* (a pair of categories); :func:`neighbour_order` gives
each test row its whole sorted neighbour list once, from scikit-learn, and
:func:`votes_among` cuts it to any label subset, which is exactly the k-NN fitted on that subset
(up to ties in distance) at a fraction of the cost.

Distances are computed exactly (``scipy.spatial.distance.cdist``) and handed to scikit-learn as
a precomputed metric: its own Euclidean shortcut (‖a‖² + ‖b‖² − 2a·b through BLAS) loses digits
to cancellation on these features, so near neighbours swapped places with the number of BLAS
threads and the recognition accuracy moved by 0.6 points from one machine setting to another.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.neighbors import KNeighborsClassifier, NearestNeighbors

from semrob.errors import ValidationError
from semrob.learn._estimator import Parameters, check_fitted, keeps_state_when_failing

DEFAULT_K = 3

ContextData = Mapping[str, np.ndarray]


def observed(features: np.ndarray) -> np.ndarray:
    """Rows a context observed (not NaN)."""
    return ~np.isnan(features).any(axis=1)


class MultiContextKNN(Parameters):
    """One k-NN classifier per context; the class probabilities are summed over contexts."""

    def __init__(self, k: int = DEFAULT_K) -> None:
        self.k = k

    @keeps_state_when_failing
    def fit(self, X: ContextData, y: Sequence) -> "MultiContextKNN":
        """Fit one k-NN per context on the rows it observed."""
        y = np.asarray(y)
        if (not isinstance(self.k, (int, np.integer)) or isinstance(self.k, bool)
                or self.k < 1):
            raise ValidationError(f"k must be a whole number of at least 1, not {self.k!r}",
                                  where="MultiContextKNN")
        if not X:
            raise ValidationError("no contexts to fit", where="MultiContextKNN.fit")
        if y.ndim != 1:
            raise ValidationError(f"y must hold one label per row, not of shape {y.shape}",
                                  where="MultiContextKNN.fit")
        self.classes_ = np.unique(y)
        self.contexts_ = sorted(X)
        self.models_: dict[str, KNeighborsClassifier] = {}
        self.train_: dict[str, np.ndarray] = {}
        for name in self.contexts_:
            features = _checked_rows(X[name], len(y), name)
            rows = observed(features)
            if rows.sum() < self.k:
                raise ValidationError(f"context {name} has {int(rows.sum())} observed rows, "
                                      f"fewer than k = {self.k}", where="MultiContextKNN.fit")
            model = KNeighborsClassifier(n_neighbors=self.k, metric="precomputed")
            train = features[rows]
            self.models_[name] = model.fit(exact_distances(train, train), y[rows])
            self.train_[name] = train
        return self

    def context_proba(self, X: ContextData) -> dict[str, np.ndarray]:
        """``Pr_c(class | x)`` per context, in ``classes_`` order; zero rows where unobserved."""
        check_fitted(self)
        n = _row_count(X)
        out = {}
        for name in self.contexts_:
            if name not in X:
                raise ValidationError(f"context {name} is missing", where="predict")
            features = _checked_rows(X[name], n, name)
            rows = observed(features)
            proba = np.zeros((n, len(self.classes_)))
            if rows.any():
                model = self.models_[name]
                cols = np.searchsorted(self.classes_, model.classes_)
                distances = exact_distances(features[rows], self.train_[name])
                proba[np.ix_(rows, cols)] = model.predict_proba(distances)
            out[name] = proba
        return out

    def predict_proba(self, X: ContextData) -> np.ndarray:
        """Combined probabilities, normalised to sum to one per row (zero if nothing observed)."""
        total = sum(self.context_proba(X).values())
        sums = total.sum(axis=1, keepdims=True)
        return np.divide(total, sums, out=np.zeros_like(total), where=sums > 0)

    def predict(self, X: ContextData) -> np.ndarray:
        """The most probable class per row; a row that no context observed has none, and is
        refused (``predict_proba`` gives it zeros)."""
        proba = self.predict_proba(X)
        unseen = np.flatnonzero(~proba.any(axis=1))
        if len(unseen):
            raise ValidationError(f"{len(unseen)} rows are observed in no context (the first: "
                                  f"row {unseen[0]}), so nothing predicts their class",
                                  where="MultiContextKNN.predict")
        return self.classes_[np.argmax(proba, axis=1)]

    def score(self, X: ContextData, y: Sequence) -> float:
        """Accuracy of ``predict`` against ``y``."""
        return float(np.mean(self.predict(X) == np.asarray(y)))


def _row_count(X: ContextData) -> int:
    counts = {len(v) for v in X.values()}
    if len(counts) != 1:
        raise ValidationError("contexts have different numbers of rows", where="predict")
    return counts.pop()


def _checked_rows(features: np.ndarray, n: int, name: str) -> np.ndarray:
    features = np.asarray(features, dtype=np.float64)
    if features.ndim != 2 or len(features) != n:
        raise ValidationError(f"context {name} has shape {features.shape}, expected {n} rows",
                              where=name)
    return features


def exact_distances(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Euclidean distances between the rows of A and B, without cancellation."""
    return cdist(A, B, "euclidean")


def neighbour_order(train: np.ndarray, test: np.ndarray) -> np.ndarray:
    """For each test row, every training row's index sorted by distance (scikit-learn k-NN)."""
    nn = NearestNeighbors(metric="precomputed").fit(exact_distances(train, train))
    return nn.kneighbors(exact_distances(test, train), n_neighbors=len(train),
                         return_distance=False)


def votes_among(neighbour_labels: np.ndarray, allowed: np.ndarray, k: int = DEFAULT_K
                ) -> np.ndarray:
    """The labels of the first ``k`` neighbours whose label is allowed, per row (-1 if fewer).

    ``neighbour_labels`` is (rows, n_train) label ids in neighbour order; ``allowed`` is a
    boolean mask over label ids, or (rows, n_labels) for a different subset per row.
    """
    ok = allowed[neighbour_labels] if allowed.ndim == 1 else np.take_along_axis(
        allowed, neighbour_labels, axis=1)
    rank = np.cumsum(ok, axis=1)
    take = ok & (rank <= k)
    out = np.full((len(neighbour_labels), k), -1, dtype=np.int64)
    rows, cols = np.nonzero(take)
    out[rows, rank[rows, cols] - 1] = neighbour_labels[rows, cols]
    return out


def count_votes(votes: np.ndarray, n_labels: int) -> np.ndarray:
    """(rows, k) label ids (-1 = none) → (rows, n_labels) counts."""
    counts = np.zeros((len(votes), n_labels + 1), dtype=np.int32)
    np.add.at(counts, (np.repeat(np.arange(len(votes)), votes.shape[1]), votes.ravel()), 1)
    return counts[:, :n_labels] if n_labels else counts[:, :0]
