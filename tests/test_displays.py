"""Display objects (semrob.display.Display): drawn on given axes or a figure of their own,
never through pyplot; refused in one typed error when there is nothing to draw or to write."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from semrob.errors import NotFittedError, ValidationError
from semrob.infer.displays import ActivityConfusionDisplay, RecognitionTimelineDisplay
from semrob.learn.displays import ContextCurveDisplay

TIMES = {"right_hand": np.arange(5) * 0.1}
TRUTH = {"right_hand": ["Reach", "Reach", "Take", "Take", "Take"]}
SEEN = {"right_hand": ["Reach", "Take", "Take", "Take", "Take"]}


def test_displays_draw_on_given_axes_or_their_own_and_write_png(tmp_path):
    drawn = [RecognitionTimelineDisplay.from_recognition(TIMES, TRUTH, SEEN),
             ActivityConfusionDisplay.from_predictions(TRUTH["right_hand"], SEEN["right_hand"]),
             ContextCurveDisplay([1, 2], [0.5, 0.7], [0.1, 0.05], repeats=3).plot()]
    for k, display in enumerate(drawn):
        assert display.ax_.figure is display.figure_
        path = display.savefig(tmp_path / f"{k}.png")
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    figure = Figure()
    ax = figure.add_subplot()
    on_ax = RecognitionTimelineDisplay(TIMES, TRUTH, SEEN).plot(ax=ax)
    assert on_ax.ax_ is ax and on_ax.figure_ is figure


def test_displays_refuse_what_they_cannot_draw_or_write(tmp_path):
    with pytest.raises(ValidationError, match="no truth for right_hand"):
        RecognitionTimelineDisplay(TIMES, {}, SEEN).plot()
    with pytest.raises(ValidationError, match="4 truth values for 5 times"):
        RecognitionTimelineDisplay(TIMES, {"right_hand": TRUTH["right_hand"][:4]}, SEEN).plot()
    with pytest.raises(ValidationError, match="one of each per frame"):
        ActivityConfusionDisplay(["Reach"], ["Reach", "Take"]).plot()
    with pytest.raises(NotFittedError, match="call plot"):
        RecognitionTimelineDisplay(TIMES, TRUTH, SEEN).savefig(tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()
