"""Figures of recognition results: truth against recognition on a timeline, and the confusions."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure


class RecognitionTimelineDisplay:
    """Per hand, two bands over time: the annotated activities and the recognised ones."""

    def __init__(self, times: Mapping[str, np.ndarray], truth: Mapping[str, Sequence[str]],
                 recognised: Mapping[str, Sequence[str]], *, title: str = "") -> None:
        self.times, self.truth, self.recognised, self.title = times, truth, recognised, title

    @classmethod
    def from_recognition(cls, times: Mapping[str, np.ndarray],
                         truth: Mapping[str, Sequence[str]],
                         recognised: Mapping[str, Sequence[str]], *,
                         title: str = "") -> "RecognitionTimelineDisplay":
        """A display of per-hand truth and recognition, drawn."""
        return cls(times, truth, recognised, title=title).plot()

    def plot(self) -> "RecognitionTimelineDisplay":
        """Draw the figure (``figure_``)."""
        hands = sorted(self.times)
        names = sorted({str(a) for h in hands for a in (*self.truth[h], *self.recognised[h])})
        colour = {n: f"C{i % 10}" for i, n in enumerate(names)}
        self.figure_ = Figure(figsize=(10, 0.8 + 1.1 * len(hands)), dpi=100,
                              layout="constrained")
        ax = self.figure_.add_subplot()
        labels = []
        for row, (hand, kind, values) in enumerate(
                (h, k, v) for h in hands
                for k, v in (("truth", self.truth[h]), ("recognised", self.recognised[h]))):
            t = np.asarray(self.times[hand], dtype=np.float64)
            values = np.asarray(values, dtype=object)
            step = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
            starts = np.flatnonzero(np.r_[True, values[1:] != values[:-1]])
            ends = np.r_[starts[1:], len(values)]
            for a, b in zip(starts, ends):
                ax.barh(row, t[b - 1] + step - t[a], left=t[a], height=0.8,
                        color=colour[str(values[a])], linewidth=0)
            labels.append(f"{hand} {kind}")
        ax.set_yticks(range(len(labels)), labels)
        ax.invert_yaxis()
        ax.set_xlabel("time (s)")
        ax.legend(handles=[_patch(colour[n], n) for n in names], fontsize=7,
                  ncol=min(len(names), 6), loc="upper center", bbox_to_anchor=(0.5, -0.35))
        ax.set_title(self.title or "Annotated against recognised activities")
        return self

    def savefig(self, path: Path | str) -> Path:
        """Write the figure (PNG by suffix)."""
        path = Path(path)
        self.figure_.savefig(path)
        return path


def _patch(colour: str, label: str):
    from matplotlib.patches import Patch
    return Patch(color=colour, label=label)


def confusion_figure(truth: Sequence[str], recognised: Sequence[str], *,
                     title: str = "") -> Figure:
    """The row-normalised confusion matrix of activities, drawn by scikit-learn."""
    from sklearn.metrics import ConfusionMatrixDisplay
    labels = sorted({str(a) for a in (*truth, *recognised)})
    figure = Figure(figsize=(1.2 + 0.75 * len(labels), 1.0 + 0.7 * len(labels)), dpi=100,
                    layout="constrained")
    ax = figure.add_subplot()
    ConfusionMatrixDisplay.from_predictions(
        np.asarray(truth, dtype=str), np.asarray(recognised, dtype=str), labels=labels,
        normalize="true", values_format=".2f", xticks_rotation=45, colorbar=False, ax=ax)
    for tick in ax.get_xticklabels():
        tick.set_horizontalalignment("right")
    ax.set_title(title or "Confusion (rows: annotated, normalised)")
    return figure
