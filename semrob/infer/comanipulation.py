"""The dependency table of a two-hand demonstration and the execution constraints it implies.

Method §1: the table records, in order, each recognised activity and the hand that did it;
from it come the constraints a robot must keep — which steps run together on both hands
(their intervals overlap by at least ``overlap``) and which step of one hand must finish before
a step of the other starts (so it never, say, cuts before the bread is held).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from semrob.display import Display
from semrob.infer.online import Segment
from semrob.infer.recognise import UNKNOWN

if TYPE_CHECKING:  # matplotlib is loaded when a figure is drawn, not with the table
    from matplotlib.axes import Axes

IDLE = "Idle"


@dataclass(frozen=True)
class Step:
    """One row of the dependency table."""

    index: int
    hand: str
    activity: str
    start: float
    end: float


@dataclass(frozen=True)
class Constraint:
    """``kind`` is "together" (steps a and b at once) or "before" (a ends before b starts)."""

    kind: str
    a: int
    b: int


@dataclass
class DependencyTable:
    """Steps in start order, and the constraints between the hands' steps."""

    steps: list[Step]
    constraints: list[Constraint]

    def rows(self) -> list[tuple[int, str, str, float, float]]:
        """The table as plain rows (index, hand, activity, start, end)."""
        return [(s.index, s.hand, s.activity, s.start, s.end) for s in self.steps]

    def lines(self) -> list[str]:
        """The table, then its constraints, as text: one step or constraint per line."""
        out = [f"step {s.index} {s.hand} {s.activity} {s.start:.2f}-{s.end:.2f} s"
               for s in self.steps]
        by_index = {s.index: s for s in self.steps}
        for c in self.constraints:
            a, b = by_index[c.a], by_index[c.b]
            relation = ("runs together with" if c.kind == "together"
                        else "must finish before")
            out.append(f"constraint {c.kind} {c.a} {c.b}: {a.hand} {a.activity} {relation} "
                       f"{b.hand} {b.activity}")
        return out


def dependency_table(per_hand: Mapping[str, Sequence[Segment]], *, overlap: float = 0.2,
                     skip: Sequence[str] = (IDLE, UNKNOWN)) -> DependencyTable:
    """Order both hands' segments by start time and derive the cross-hand constraints (idle
    and unrecognised stretches are no steps a robot could take or wait for)."""
    segments = sorted(((seg.start, hand, seg) for hand, segs in per_hand.items() for seg in segs
                       if seg.activity not in skip), key=lambda x: (x[0], x[1]))
    steps = [Step(i, hand, seg.activity, seg.start, seg.end)
             for i, (_, hand, seg) in enumerate(segments)]
    constraints = []
    for a in steps:
        for b in steps:
            if a.index >= b.index or a.hand == b.hand:
                continue
            shared = min(a.end, b.end) - max(a.start, b.start)
            if shared >= overlap * min(a.end - a.start, b.end - b.start):
                constraints.append(Constraint("together", a.index, b.index))
            elif a.end <= b.start:
                # Only what order on each hand does not already imply: not when a later step
                # of a's hand also ends before b, nor when an earlier step of b's hand already
                # waits for a.
                later = [c for c in steps if c.hand == a.hand and a.end <= c.end <= b.start
                         and c.index != a.index]
                waiting = [c for c in steps if c.hand == b.hand and c.index < b.index
                           and a.end <= c.start]
                if not later and not waiting:
                    constraints.append(Constraint("before", a.index, b.index))
    return DependencyTable(steps, constraints)


class DependencyDisplay(Display):
    """The two hands' steps as bars on one time axis, constraints as links (a figure)."""

    def __init__(self, table: DependencyTable) -> None:
        self.table = table

    @classmethod
    def from_table(cls, table: DependencyTable, *, ax: Axes | None = None
                   ) -> "DependencyDisplay":
        """A display of a dependency table, drawn (on the matplotlib ``ax`` when given)."""
        return cls(table).plot(ax=ax)

    def plot(self, ax: Axes | None = None) -> "DependencyDisplay":
        """Draw on the matplotlib axes ``ax``, or on a figure of its own (``figure_``,
        ``ax_``)."""
        hands = sorted({s.hand for s in self.table.steps})
        ax = self._axes(ax, (9, 1.2 + 0.9 * len(hands)))
        names = sorted({s.activity for s in self.table.steps})
        colour = {n: f"C{i % 10}" for i, n in enumerate(names)}
        span = max((s.end for s in self.table.steps), default=1.0) - min(
            (s.start for s in self.table.steps), default=0.0)
        for s in self.table.steps:
            y = hands.index(s.hand)
            ax.barh(y, s.end - s.start, left=s.start, color=colour[s.activity], edgecolor="k",
                    label=s.activity)
            # Bars carry their step's index (the legend names the colours, and the steps are
            # listed by DependencyTable.lines); the narrowest none, or labels would overprint.
            if s.end - s.start > 0.025 * span:
                ax.text((s.start + s.end) / 2, y, str(s.index), ha="center", va="center",
                        fontsize=8)
        by_index = {s.index: s for s in self.table.steps}
        for c in self.table.constraints:
            a, b = by_index[c.a], by_index[c.b]
            ya, yb = hands.index(a.hand), hands.index(b.hand)
            xa, xb = (a.end, b.start) if c.kind == "before" else ((a.start + a.end) / 2,
                                                                    (b.start + b.end) / 2)
            ax.annotate("", (xb, yb), (xa, ya), arrowprops={
                "arrowstyle": "->" if c.kind == "before" else "-",
                "linestyle": "-" if c.kind == "before" else ":", "color": "0.3"})
        handles, labels = ax.get_legend_handles_labels()
        unique = dict(zip(labels, handles))
        ax.legend(unique.values(), unique.keys(), fontsize=7, loc="upper left",
                  bbox_to_anchor=(1.0, 1.0))
        ax.set_yticks(range(len(hands)), hands)
        ax.set_xlabel("time (s)")
        ax.set_title("Dependency table: steps per hand; arrows = before, dotted = together")
        return self
