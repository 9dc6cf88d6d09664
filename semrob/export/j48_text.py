"""A fitted C4.5 tree as the text Weka's J48 prints for it, character for character.

The text is J48's ``toString``: a title, the tree one branch a line (``|   `` per level), leaves
as ``class (weight/wrong)``, and the counts of leaves and nodes. Numbers go through Weka's own
``Utils.roundDouble`` and ``Utils.doubleToString`` and, where those fall back to it, Java 17's
``Double.toString`` (:mod:`semrob.export._java_double`), so a tree compares with J48's output as
text. The branches are walked with a stack of their own, not by recursion: J48 grows chains of
hundreds of binary splits, deeper than Python's default recursion limit (the counts of leaves
and nodes come from the tree, which makes room on the stack for its own walks).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np

from semrob.export._java_double import java_double_to_string
from semrob.learn.c45 import C45, EPS, Dist

JAVA_LONG_MAX = 2.0 ** 63


def to_j48_text(tree: C45, values: Sequence[Sequence[str]]) -> str:
    """The tree in J48's text format (``values``: the nominal values of each attribute)."""
    leaves, nodes = tree.num_leaves(), tree.num_nodes()  # each refuses a tree not fitted
    title = "J48 unpruned tree" if tree.unpruned else "J48 pruned tree"
    # Weights near Double.MAX_VALUE overflow to Infinity and NaN in Java without a word, and
    # J48 prints what they give; so does this text.
    with np.errstate(over="ignore", invalid="ignore"):
        if tree.root_.is_leaf:
            body = ": " + _leaf_label(tree, tree.root_.dist, None)
        else:
            body = "".join(_branch_lines(tree, values))
    return (f"{title}\n{'-' * 18}\n{body}\n\nNumber of Leaves  : \t{leaves}"
            f"\n\nSize of the tree : \t{nodes}\n")


def _branch_lines(tree: C45, values: Sequence[Sequence[str]]) -> Iterator[str]:
    """Each branch's line in J48's order: depth first, a node's branches in split order."""
    stack = [(tree.root_, 0, 0)]  # a node, its depth, the next of its branches to print
    while stack:
        node, depth, branch = stack.pop()
        if branch == len(node.children):
            continue
        stack.append((node, depth, branch + 1))
        split, child = node.split, node.children[branch]
        line = "\n" + "|   " * depth + tree.names_[split.att]
        if split.numeric:
            line += (" <= " if branch == 0 else " > ") + double_to_string(split.point, 6)
        else:
            line += " = " + values[split.att][branch]
        if child.is_leaf:
            yield line + ": " + _leaf_label(tree, split.dist, branch)
        else:
            yield line
            stack.append((child, depth + 1, 0))


def _leaf_label(tree: C45, dist: Dist, bag: int | None) -> str:
    """``class (weight)``, or ``class (weight/wrong)`` when some of the weight is misclassified."""
    total = dist.per_bag[bag] if bag is not None else dist.total
    wrong = dist.num_incorrect(bag)
    text = f"{tree.classes_[dist.max_class(bag)]} ({java_double_to_string(round_double(total))}"
    if wrong > EPS:  # Weka's Utils.gr(wrong, 0)
        text += f"/{java_double_to_string(round_double(wrong))}"
    return text + ")"


def round_double(value: float, places: int = 2) -> float:
    """Weka's Utils.roundDouble: Math.round(value * 10^places) / 10^places, where Math.round
    gives a Java long, so beyond one the value stops at Long.MAX_VALUE (or MIN_VALUE), and
    NaN rounds to 0."""
    scale = 10.0 ** places
    scaled = value * scale + 0.5
    if math.isnan(scaled):
        return 0.0
    rounded = math.floor(scaled) if math.isfinite(scaled) else scaled
    return float(min(max(rounded, -JAVA_LONG_MAX), float(2 ** 63 - 1))) / scale


def double_to_string(value: float, places: int) -> str:
    """Weka's Utils.doubleToString(value, afterDecimalPoint): rounded, trailing zeros dropped.

    Beyond a Java long, once scaled, Weka gives Double.toString's text instead.
    """
    temp = value * 10.0 ** places
    if not abs(temp) < JAVA_LONG_MAX:
        return java_double_to_string(value)
    precision = int(temp + 0.5) if temp > 0 else -int(abs(temp) + 0.5)
    digits = str(abs(precision)).rjust(places + 1, "0")
    whole, frac = digits[:-places], digits[-places:].rstrip("0")
    text = whole + ("." + frac if frac else "")
    return ("-" + text) if precision < 0 else text
