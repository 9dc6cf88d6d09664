"""Normalised-cut bipartition of a similarity matrix (Shi & Malik), through scikit-learn.

The partition follows the generalised eigenvector of the second-smallest eigenvalue of
``(D − W) x = λ D x``: scikit-learn's ``spectral_embedding`` with ``norm_laplacian=True``
returns exactly those vectors (the normalised Laplacian's eigenvectors divided by √degree).
The split point along that vector is the one with the smallest normalised cut.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from sklearn.manifold import spectral_embedding

from semrob.errors import ValidationError


@dataclass(frozen=True)
class Bipartition:
    """Two groups (labels 0/1), the cut's value and the spectral coordinates behind it."""

    labels: np.ndarray
    ncut: float
    embedding: np.ndarray  # (n, 2): the second and third generalised eigenvectors


def ncut_value(W: np.ndarray, labels: np.ndarray) -> float:
    """Ncut(A, B) = cut(A, B)/assoc(A, V) + cut(A, B)/assoc(B, V)."""
    a = labels.astype(bool)
    cut = W[np.ix_(a, ~a)].sum()
    assoc_a, assoc_b = W[a].sum(), W[~a].sum()
    if assoc_a == 0 or assoc_b == 0:
        return float("inf")
    return float(cut / assoc_a + cut / assoc_b)


def similarity_from_confusion(confusion: np.ndarray) -> np.ndarray:
    """W = (A + Aᵀ) / 2 for a confusion matrix A."""
    A = np.asarray(confusion, dtype=np.float64)
    return (A + A.T) / 2.0


def normalised_cut(W: np.ndarray, *, seed: int = 0) -> Bipartition:
    """Split a symmetric, non-negative similarity matrix in two by the normalised cut."""
    W = np.asarray(W, dtype=np.float64)
    n = len(W)
    if W.ndim != 2 or W.shape != (n, n) or n < 2:
        raise ValidationError(f"similarity matrix must be square with n >= 2, not {W.shape}",
                              where="normalised_cut")
    bad = np.argwhere(~np.isfinite(W))
    if len(bad):
        i, j = bad[0]
        raise ValidationError(f"similarity matrix must hold finite numbers; W[{i}, {j}] is "
                              f"{W[i, j]}", where="normalised_cut")
    if not np.allclose(W, W.T) or (W < 0).any():
        raise ValidationError("similarity matrix must be symmetric and non-negative",
                              where="normalised_cut")
    if (W.sum(axis=1) == 0).any():
        raise ValidationError("a node has no similarity to any node (zero degree)",
                              where="normalised_cut")
    with warnings.catch_warnings():
        # A graph of two disconnected blocks is the easy case, not a problem worth a warning.
        warnings.filterwarnings("ignore", message="Graph is not fully connected")
        vectors = spectral_embedding(W, n_components=min(3, n), norm_laplacian=True,
                                     drop_first=False, random_state=seed)
    fiedler = vectors[:, 1]
    order = np.argsort(fiedler, kind="stable")
    best, best_labels = float("inf"), None
    for split in range(1, n):
        labels = np.zeros(n, dtype=np.int64)
        labels[order[split:]] = 1
        value = ncut_value(W, labels)
        if value < best:
            best, best_labels = value, labels
    embedding = vectors[:, 1:3] if vectors.shape[1] >= 3 else np.column_stack(
        [fiedler, np.zeros(n)])
    return Bipartition(labels=best_labels, ncut=best, embedding=embedding)
