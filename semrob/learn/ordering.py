"""Ordering objects by a property (weight, height) from how they behave (method §4).

Per context, an SVM reads a pair of interactions ``[x_j, x_i]`` and says whether ``j`` has more
of the property than ``i``; the contexts' answers are combined by a vote in which each context
counts with its accuracy.

The pairs are many (every ordered pair of objects, trial by trial) while the interactions are
few, so the SVM's kernel is computed from the interactions, not from the pair rows: for
concatenated rows, ``‖[a, b] − [c, d]‖² = ‖a − c‖² + ‖b − d‖²`` and
``[a, b]·[c, d] = a·c + b·d``. scikit-learn's ``SVC`` then trains on the precomputed kernel,
which is exactly ``SVC(kernel="rbf")`` (or ``"linear"``) on the standardised pair rows, without
ever building them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from joblib import Parallel, delayed
from scipy.spatial.distance import cdist
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from semrob.errors import ValidationError
from semrob.learn._estimator import Parameters, check_fitted, keeps_state_when_failing
from semrob.learn.behaviour import ContextData, observed

DEFAULT_C = 1.0
KERNELS = ("rbf", "linear")


def pair_features(features: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Rows ``[x_first, x_second]`` for index arrays into one context's feature matrix."""
    return np.hstack([features[first], features[second]])


@dataclass
class _ContextSVM:
    scaler: StandardScaler
    rows: np.ndarray  # standardised interactions the support vectors are made of
    first: np.ndarray  # per support vector: its j row in ``rows``
    second: np.ndarray  # per support vector: its i row in ``rows``
    svc: "_SupportOnly"
    gamma: float


class PairwiseOrderSVM(Parameters):
    """One SVM per context on ``[x_j, x_i]`` → ``j`` exceeds ``i``; contexts vote by accuracy.

    ``X`` maps each context to its interaction matrix (NaN rows unobserved); a pair is two row
    indices ``first`` (j) and ``second`` (i). ``gamma`` defaults to ``1 / n_features`` of the
    pair rows, which is scikit-learn's ``"scale"`` for standardised features.
    """

    def __init__(self, C: float = DEFAULT_C, kernel: str = "rbf", gamma: float | None = None,
                 symmetric: bool = True, n_jobs: int | None = None) -> None:
        self.C = C
        self.n_jobs = n_jobs
        self.kernel = kernel
        self.gamma = gamma
        self.symmetric = symmetric

    @keeps_state_when_failing
    def fit(self, X: ContextData, first: np.ndarray, second: np.ndarray, y: np.ndarray,
            weights: Mapping[str, float] | None = None) -> "PairwiseOrderSVM":
        """Fit one SVM per context on the pairs it observed; ``weights`` are the vote weights."""
        if self.kernel not in KERNELS:
            raise ValidationError(f"kernel must be one of {', '.join(KERNELS)}, not "
                                  f"{self.kernel!r}", where="PairwiseOrderSVM")
        if not X:
            raise ValidationError("no contexts to fit", where="PairwiseOrderSVM.fit")
        first, second = _pairs(X, first, second, "PairwiseOrderSVM.fit")
        y = np.asarray(y)
        if y.shape != first.shape or not np.isin(y, (0, 1)).all():
            raise ValidationError(f"y must be one answer (0 or 1) per pair, {len(first)} in "
                                  "all", where="PairwiseOrderSVM.fit")
        y = y.astype(np.int64)
        self.contexts_ = sorted(X)
        # Threads suffice: libsvm and numpy's gathers release the GIL.
        fitted = Parallel(n_jobs=self.n_jobs, prefer="threads")(
            delayed(self._fit_context)(np.asarray(X[name], dtype=np.float64), first, second, y)
            for name in self.contexts_)
        self.models_: dict[str, _ContextSVM] = {
            name: model for name, model in zip(self.contexts_, fitted) if model is not None}
        if not self.models_:
            raise ValidationError("no context saw pairs with both answers, so none can learn "
                                  "an order", where="PairwiseOrderSVM.fit")
        self.weights_ = {name: float((weights or {}).get(name, 1.0)) for name in self.models_}
        return self

    def _fit_context(self, features, first, second, y) -> _ContextSVM | None:
        seen = observed(features)
        ok = seen[first] & seen[second]
        if len(np.unique(y[ok])) < 2:
            return None  # a context that saw only one answer cannot learn an order
        f, s = first[ok], second[ok]
        rows, inverse = np.unique(np.concatenate([f, s]), return_inverse=True)
        scaler = StandardScaler().fit(features[rows])
        Z = scaler.transform(features[rows])
        pf, ps = inverse[:len(f)], inverse[len(f):]
        gamma = self.gamma if self.gamma is not None else 1.0 / (2 * features.shape[1])
        base = self._base(Z, Z, gamma)
        svc = SVC(C=self.C, kernel="precomputed").fit(self._kernel(base, pf, ps, pf, ps), y[ok])
        keep = svc.support_
        # Prediction needs only the support vectors: keep their rows and renumber.
        used, renum = np.unique(np.concatenate([pf[keep], ps[keep]]), return_inverse=True)
        return _ContextSVM(scaler, Z[used], renum[:len(keep)], renum[len(keep):],
                           _SupportOnly(svc), gamma)

    def _base(self, A: np.ndarray, B: np.ndarray, gamma: float) -> np.ndarray:
        """Interaction-level kernel factors: exp(−γ‖a − b‖²) for rbf, a·b for linear."""
        if self.kernel == "rbf":
            return np.exp(-gamma * cdist(A, B, "sqeuclidean"))
        return A @ B.T

    def _kernel(self, base, f_rows, s_rows, f_cols, s_cols) -> np.ndarray:
        # rbf factorises over the two halves of a pair row, the linear kernel adds up.
        left = base[f_rows][:, f_cols]
        right = base[s_rows][:, s_cols]
        if self.kernel == "rbf":
            left *= right
        else:
            left += right
        return left

    def context_predict(self, X: ContextData, first: np.ndarray, second: np.ndarray
                        ) -> dict[str, np.ndarray]:
        """Per context: 1 (j exceeds i), 0 (it does not) or -1 where the context saw no pair."""
        check_fitted(self)
        missing = sorted(set(self.models_) - set(X))
        if missing:
            raise ValidationError(f"context {missing[0]} is missing", where="predict")
        first, second = _pairs({name: X[name] for name in self.models_}, first, second,
                               "predict")
        out = {}
        for name, model in self.models_.items():
            features = np.asarray(X[name], dtype=np.float64)
            seen = observed(features)
            ok = seen[first] & seen[second]
            answer = np.full(len(first), -1, dtype=np.int64)
            if ok.any():
                rows, inverse = np.unique(np.concatenate([first[ok], second[ok]]),
                                          return_inverse=True)
                Z = model.scaler.transform(features[rows])
                n = int(ok.sum())
                base = self._base(Z, model.rows, model.gamma)
                j, i = inverse[:n], inverse[n:]
                decision = model.svc.decision(self._kernel(base, j, i, model.first,
                                                           model.second))
                if self.symmetric:
                    # "j exceeds i" asked both ways round: f(j, i) − f(i, j) is antisymmetric,
                    # so the pair (i, j) always gets the opposite answer.
                    decision = decision - model.svc.decision(self._kernel(
                        base, i, j, model.first, model.second))
                answer[ok] = model.svc.classes[(decision > 0).astype(np.int64)]
            out[name] = answer
        return out

    def predict(self, X: ContextData, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """The accuracy-weighted vote of the contexts (ties and unseen pairs answer 0)."""
        return weighted_vote(self.context_predict(X, first, second), self.weights_)


def _pairs(X: ContextData, first, second, where: str) -> tuple[np.ndarray, np.ndarray]:
    """The pairs' row indices as integer arrays, each pointing at a row of every context."""
    try:
        first, second = np.asarray(first), np.asarray(second)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"pairs must be row indices ({exc})", where=where) from None
    if first.ndim != 1 or first.shape != second.shape:
        raise ValidationError(f"first and second must be two equal rows of indices, not of "
                              f"shapes {first.shape} and {second.shape}", where=where)
    if len(first) and not all(np.issubdtype(a.dtype, np.integer) for a in (first, second)):
        raise ValidationError("pairs must be row indices (whole numbers)", where=where)
    for name, features in X.items():
        shape = np.shape(features)
        if len(shape) != 2:
            raise ValidationError(f"context {name} has shape {shape}, expected a matrix",
                                  where=where)
        if len(first) and (min(first.min(), second.min()) < 0
                           or max(first.max(), second.max()) >= shape[0]):
            raise ValidationError(f"a pair's row index is outside context {name}'s "
                                  f"{shape[0]} rows", where=where)
    return first.astype(np.int64), second.astype(np.int64)


class _SupportOnly:
    """An SVC's decision on a kernel against its support vectors only."""

    def __init__(self, svc: SVC) -> None:
        self.dual_coef = svc.dual_coef_[0]
        self.intercept = float(svc.intercept_[0])
        self.classes = svc.classes_

    def decision(self, K: np.ndarray) -> np.ndarray:
        """Decision values for kernel rows against the support vectors (> 0 is classes[1])."""
        return K @ self.dual_coef + self.intercept


def weighted_vote(answers: Mapping[str, np.ndarray], weights: Mapping[str, float]) -> np.ndarray:
    """Combine per-context 1/0/-1 answers: 1 when the weight for 1 exceeds the weight for 0."""
    score = None
    for name, answer in answers.items():
        w = weights.get(name, 0.0)
        contribution = np.where(answer == 1, w, np.where(answer == 0, -w, 0.0))
        score = contribution if score is None else score + contribution
    if score is None:
        raise ValidationError("no context answered", where="weighted_vote")
    return (score > 0).astype(np.int64)
