"""The base of semrob's display objects, in the manner of scikit-learn's ``*Display``.

A display is built from a result (``from_*``), draws with ``plot(ax=None)`` and keeps
``figure_`` and ``ax_``. Figures are made with matplotlib's object API (no pyplot state, no
window), so they work the same in a server, a test and a headless CI run; matplotlib is loaded
when a figure is first drawn, not when a module that can draw one is imported.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from semrob.errors import NotFittedError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


class Display:
    """What every display shares: the axes it draws on, and writing its figure."""

    figure_: Figure
    ax_: Axes

    def _axes(self, ax: Axes | None, size: tuple[float, float] = (6.0, 4.0)) -> Axes:
        """The axes to draw on: ``ax``, or those of a new figure of ``size`` inches; kept as
        ``ax_``, their figure as ``figure_``."""
        if ax is None:
            from matplotlib.figure import Figure
            ax = Figure(figsize=size, dpi=100, layout="constrained").add_subplot()
        self.ax_, self.figure_ = ax, ax.figure
        return ax

    def savefig(self, path: Path | str) -> Path:
        """Write the figure (PNG by the file's suffix) and return its path."""
        if not hasattr(self, "figure_"):
            raise NotFittedError(f"this {type(self).__name__} has not been drawn: call plot() "
                                 "first", where=type(self).__name__)
        path = Path(path)
        self.figure_.savefig(path)
        return path
