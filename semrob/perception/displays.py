"""The timeline figure of a demonstration: per hand, speed, distances and the state bands."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from semrob.display import Display
from semrob.perception.detector import MOTION_NAMES, States

MOTION_COLOURS = {"not_move": "#bbbbbb", "move": "#4c72b0", "tool_use": "#c44e52",
                  "unknown": "#ffffff"}


class StateTimelineDisplay(Display):
    """Speed, distances to the nearest objects and state bands, one column of panels per hand."""

    def __init__(self, states: dict[str, States], *, speed_threshold: float | None = None,
                 nearest: int = 3) -> None:
        self.states = states
        self.speed_threshold = speed_threshold
        self.nearest = nearest

    @classmethod
    def from_states(cls, states: dict[str, States], **kwargs) -> "StateTimelineDisplay":
        """A display of per-hand states, drawn."""
        return cls(states, **kwargs).plot()

    def plot(self) -> "StateTimelineDisplay":
        """Draw the figure (``figure_``)."""
        hands = list(self.states)
        self.figure_ = Figure(figsize=(6.5 * len(hands), 7.0), dpi=100, layout="constrained")
        grid = self.figure_.subplots(4, len(hands), squeeze=False, sharex="col",
                                     gridspec_kw={"height_ratios": [3, 3, 1, 2]})
        for col, hand in enumerate(hands):
            s = self.states[hand]
            speed_ax, dist_ax, motion_ax, object_ax = grid[:, col]
            speed_ax.plot(s.times, s.speed, lw=1)
            if self.speed_threshold is not None:
                speed_ax.axhline(self.speed_threshold, color="k", ls="--", lw=0.8)
            speed_ax.set_ylabel("speed (m/s)")
            speed_ax.set_title(hand)
            order = np.argsort(np.nanmin(s.distances, axis=0)) if s.distances.size else []
            for j in list(order)[:self.nearest]:
                dist_ax.plot(s.times, s.distances[:, j], lw=1, label=s.objects[j])
            dist_ax.set_ylabel("distance (m)")
            if len(order):
                dist_ax.legend(fontsize=7, loc="upper right")
            for code, name in MOTION_NAMES.items():
                mask = s.motion == code
                if mask.any():
                    motion_ax.fill_between(s.times, 0, 1, where=mask, step="mid",
                                           color=MOTION_COLOURS[name], label=name)
            motion_ax.set_yticks([])
            motion_ax.set_ylabel("motion")
            motion_ax.legend(fontsize=7, ncol=4, loc="upper right")
            for row, (values, label) in enumerate(((s.acted_on, "acted on"),
                                                   (s.in_hand, "in hand"))):
                for j, name in enumerate(s.objects):
                    mask = values == j
                    if mask.any():
                        object_ax.fill_between(s.times, row, row + 0.8, where=mask, step="mid",
                                               color=f"C{j % 10}", label=f"{label}: {name}")
            object_ax.set_yticks([0.4, 1.4], ["acted on", "in hand"])
            object_ax.set_xlabel("time (s)")
            object_ax.legend(fontsize=6, ncol=2, loc="upper right")
        return self
