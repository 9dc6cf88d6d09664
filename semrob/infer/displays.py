"""Figures of recognition results: truth against recognition on a timeline, and the confusions."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from semrob.display import Display
from semrob.errors import ValidationError


class RecognitionTimelineDisplay(Display):
    """Per hand, two bands over time: the annotated activities and the recognised ones."""

    def __init__(self, times: Mapping[str, np.ndarray], truth: Mapping[str, Sequence[str]],
                 recognised: Mapping[str, Sequence[str]], *, title: str = "") -> None:
        self.times, self.truth, self.recognised, self.title = times, truth, recognised, title

    @classmethod
    def from_recognition(cls, times: Mapping[str, np.ndarray],
                         truth: Mapping[str, Sequence[str]],
                         recognised: Mapping[str, Sequence[str]], *, title: str = "",
                         ax: Axes | None = None) -> "RecognitionTimelineDisplay":
        """A display of per-hand truth and recognition, drawn (on ``ax`` when given)."""
        return cls(times, truth, recognised, title=title).plot(ax=ax)

    def plot(self, ax: Axes | None = None) -> "RecognitionTimelineDisplay":
        """Draw on ``ax``, or on a figure of its own (``figure_``, ``ax_``)."""
        hands = sorted(self.times)
        if not hands:
            raise ValidationError("no hand to draw", where="timeline")
        for hand in hands:
            for kind, given in (("truth", self.truth), ("recognised", self.recognised)):
                if hand not in given:
                    raise ValidationError(f"no {kind} for {hand}", where="timeline")
                if len(given[hand]) != len(self.times[hand]):
                    raise ValidationError(f"{hand}: {len(given[hand])} {kind} values for "
                                          f"{len(self.times[hand])} times", where="timeline")
        names = sorted({str(a) for h in hands for a in (*self.truth[h], *self.recognised[h])})
        colour = {n: f"C{i % 10}" for i, n in enumerate(names)}
        ax = self._axes(ax, (10, 0.8 + 1.1 * len(hands)))
        labels = []
        for row, (hand, kind, values) in enumerate(
                (h, k, v) for h in hands
                for k, v in (("truth", self.truth[h]), ("recognised", self.recognised[h]))):
            t = np.asarray(self.times[hand], dtype=np.float64)
            values = np.asarray(values, dtype=object)
            labels.append(f"{hand} {kind}")
            if not len(values):
                continue
            step = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
            starts = np.flatnonzero(np.r_[True, values[1:] != values[:-1]])
            ends = np.r_[starts[1:], len(values)]
            for a, b in zip(starts, ends):
                ax.barh(row, t[b - 1] + step - t[a], left=t[a], height=0.8,
                        color=colour[str(values[a])], linewidth=0)
        ax.set_yticks(range(len(labels)), labels)
        ax.invert_yaxis()
        ax.set_xlabel("time (s)")
        if names:
            ax.legend(handles=[_patch(colour[n], n) for n in names], fontsize=7,
                      ncol=min(len(names), 6), loc="upper center", bbox_to_anchor=(0.5, -0.35))
        ax.set_title(self.title or "Annotated against recognised activities")
        return self


class ActivityConfusionDisplay(Display):
    """The row-normalised confusion matrix of activities, drawn by scikit-learn."""

    def __init__(self, truth: Sequence[str], recognised: Sequence[str], *,
                 title: str = "") -> None:
        self.truth, self.recognised, self.title = truth, recognised, title

    @classmethod
    def from_predictions(cls, truth: Sequence[str], recognised: Sequence[str], *,
                         title: str = "", ax: Axes | None = None) -> "ActivityConfusionDisplay":
        """A display of annotated against recognised activities, drawn (on ``ax`` if given)."""
        return cls(truth, recognised, title=title).plot(ax=ax)

    def plot(self, ax: Axes | None = None) -> "ActivityConfusionDisplay":
        """Draw on ``ax``, or on a figure of its own (``figure_``, ``ax_``)."""
        from sklearn.metrics import ConfusionMatrixDisplay
        truth = np.asarray(self.truth, dtype=str)
        recognised = np.asarray(self.recognised, dtype=str)
        if truth.shape != recognised.shape or truth.ndim != 1 or not len(truth):
            raise ValidationError(f"{truth.size} annotated and {recognised.size} recognised "
                                  "activities: one of each per frame, at least one",
                                  where="confusion")
        labels = sorted({*truth.tolist(), *recognised.tolist()})
        ax = self._axes(ax, (1.2 + 0.75 * len(labels), 1.0 + 0.7 * len(labels)))
        ConfusionMatrixDisplay.from_predictions(
            truth, recognised, labels=labels, normalize="true", values_format=".2f",
            xticks_rotation=45, colorbar=False, ax=ax)
        for tick in ax.get_xticklabels():
            tick.set_horizontalalignment("right")
        ax.set_title(self.title or "Confusion (rows: annotated, normalised)")
        return self


def _patch(colour: str, label: str):
    from matplotlib.patches import Patch
    return Patch(color=colour, label=label)


def confusion_figure(truth: Sequence[str], recognised: Sequence[str], *,
                     title: str = "") -> Figure:
    """The figure of :class:`ActivityConfusionDisplay`, drawn."""
    return ActivityConfusionDisplay.from_predictions(truth, recognised, title=title).figure_
