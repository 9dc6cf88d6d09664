"""Small display objects for learned results, in the manner of scikit-learn's ``*Display``.

Each is built from a result (``from_*``), draws with ``plot(ax=None)`` and keeps ``figure_``
and ``ax_`` (:class:`semrob.display.Display`).
"""

from __future__ import annotations

import numpy as np

from semrob.datasets.cy101 import category_of
from semrob.display import Display
from semrob.learn.behaviour_eval import ContextCurve, PairGrouping


class ContextCurveDisplay(Display):
    """Recognition accuracy against the number of contexts combined."""

    def __init__(self, sizes, mean, std, *, repeats: int) -> None:
        self.sizes, self.mean, self.std, self.repeats = sizes, mean, std, repeats

    @classmethod
    def from_curve(cls, curve: ContextCurve) -> "ContextCurveDisplay":
        """A display of a :class:`ContextCurve`, drawn."""
        return cls(curve.sizes, curve.mean, curve.std, repeats=curve.repeats).plot()

    def plot(self, ax=None) -> "ContextCurveDisplay":
        """Draw mean accuracy with a ±1 standard deviation band."""
        ax = self._axes(ax)
        sizes, mean, std = (np.asarray(v, dtype=float) for v in (self.sizes, self.mean, self.std))
        ax.fill_between(sizes, 100 * (mean - std), 100 * np.minimum(mean + std, 1.0), alpha=0.25)
        ax.plot(sizes, 100 * mean, marker="o", markersize=3)
        ax.set_xlabel("number of contexts combined")
        ax.set_ylabel("recognition accuracy (%)")
        ax.set_title(f"Object recognition vs. contexts ({self.repeats} random subsets per size)")
        ax.set_ylim(0, 100)
        ax.grid(True, alpha=0.3)
        return self


class EmbeddingDisplay(Display):
    """The spectral embedding of one category pair's objects, coloured by true category."""

    def __init__(self, points: np.ndarray, objects: list[str], groups: np.ndarray,
                 categories: tuple[str, str]) -> None:
        self.points, self.objects, self.groups, self.categories = points, objects, groups, categories

    @classmethod
    def from_grouping(cls, result: PairGrouping) -> "EmbeddingDisplay":
        """A display of a :class:`PairGrouping`, drawn."""
        return cls(result.split.embedding, result.objects, result.split.labels,
                   result.categories).plot()

    def plot(self, ax=None) -> "EmbeddingDisplay":
        """Scatter the objects; marker = found group, colour = true category."""
        ax = self._axes(ax, size=(6.5, 5.0))
        for colour, category in zip(("tab:blue", "tab:orange"), self.categories):
            for marker, group in (("o", 0), ("s", 1)):
                mask = np.array([category_of(o) == category for o in self.objects]) & (
                    self.groups == group)
                if mask.any():
                    ax.scatter(self.points[mask, 0], self.points[mask, 1], c=colour,
                               marker=marker, label=f"{category} (group {group + 1})")
        for (x, y), name in zip(self.points, self.objects):
            ax.annotate(name, (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel("2nd generalised eigenvector")
        ax.set_ylabel("3rd generalised eigenvector")
        ax.set_title(f"Normalised-cut embedding: {self.categories[0]} vs {self.categories[1]}")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        return self
