"""C4.5 decision trees, faithful to Weka's J48 (Weka 3.6, J48 revision 8).

What J48 does, and so what this does, step for step (DESIGN.md: semrob's own C4.5, checked
against Weka itself):

- a node becomes a leaf when it holds fewer than ``2 * min_leaf`` instances (by weight) or one
  class only;
- every attribute proposes a split: nominal attributes a multiway split (valid when at least
  two branches hold ``min_leaf``), numeric ones the best binary split ``<= t`` whose sides each
  hold ``minSplit = clip(0.1 * known / classes, min_leaf, 25)``, with the MDL correction
  ``log2(candidates) / N`` taken off its information gain; gains are scaled by the known share;
- among the splits whose gain reaches the average gain (less 1e-3), the best gain ratio wins;
- instances whose value is missing go down every branch with fractional weights;
- a numeric threshold is moved down to the largest training value not above it;
- after growing: collapse (a subtree no better on training data than its root becomes a
  leaf), then confidence-factor pruning with subtree raising (pessimistic error by the upper
  confidence limit of the binomial, C4.5's ``addErrs``);
- prediction sums the leaves' class distributions, missing values splitting the weight.

Comparisons use Weka's tolerance (``Utils.eq``: 1e-6), ties break as Weka's do, and the
confidence factor is rounded to a float as J48 stores it. The tree prints in J48's text format.

Weights are summed as Weka sums them, one instance at a time in Weka's own instance order (its
quicksort reorders a node's instances for every numeric attribute it tries), with each of a
Distribution's sums kept as Weka keeps it. Floating-point addition does not associate, so this
is what makes fractional weights (missing values, instance weights) give J48's leaf weights and
probabilities to the last bit. Where every weight is whole (and every sum below 2^53) the sums
are exact in any order, and the faster array sums are used. The entropies sum term by term in
Weka's order too. The two loops over every instance of a node, Weka's sort and the numeric
split's scan, are plain Python (``_c45_loops``), compiled with numba on large nodes; the rest is
numpy.
"""

from __future__ import annotations

import functools
import math
import numbers
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtri

from semrob.errors import ValidationError
from semrob.learn import _c45_loops
from semrob.learn._estimator import Parameters, check_fitted, keeps_state_when_failing

EPS = 1e-6
LOG2 = math.log(2)


def _eq(a: float, b: float) -> bool:
    return a - b < EPS and b - a < EPS


def _gr(a: float, b: float) -> bool:
    return a - b > EPS


def _sm(a: float, b: float) -> bool:
    return b - a > EPS


def _sm_or_eq(values: np.ndarray, point: float) -> np.ndarray:
    # Utils.smOrEq, term for term: (a - b < SMALL) || (a <= b), the second for infinities
    # (where inf - inf is NaN, so not smaller, as in Java).
    with np.errstate(invalid="ignore"):
        return (values - point < EPS) | (values <= point)


def _log_func(x: np.ndarray | float):
    x = np.asarray(x, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(x < 1e-6, 0.0, x * np.log(np.where(x < 1e-6, 1.0, x)) / LOG2)
    return out


def classify(proba: np.ndarray) -> np.ndarray:
    """ClassifierTree.classifyInstance per row: walking the classes in order, a class takes
    the place of the best so far only when more than EPS likelier (Utils.gr), so last-bit
    differences do not decide; class 0 when none has weight."""
    best = np.zeros(len(proba), dtype=np.int64)
    best_p = np.full(len(proba), -1.0)
    for c in range(proba.shape[1]):
        better = proba[:, c] - best_p > EPS
        best[better] = c
        best_p[better] = proba[better, c]
    return best


def evaluated(proba: np.ndarray) -> np.ndarray:
    """The class Weka's Evaluation scores per row: the first strictly largest probability,
    -1 (unclassified, counted wrong) when none is above 0. It can differ from
    :func:`classify` on ties within EPS, as Weka's own accuracy and ``-p`` output do."""
    # Weka keeps a running best from 0 that only a strictly larger probability replaces, so
    # a NaN (weights that summed to infinity) is never taken: such a row is unclassified.
    known = np.where(np.isnan(proba), -np.inf, proba)
    best = np.argmax(known, axis=1)
    best[~(known.max(axis=1) > 0)] = -1
    return best


# ================================================================================================
# Distributions (Weka's weka.classifiers.trees.j48.Distribution)
# ================================================================================================

def weka_split_point(values: np.ndarray, point: float) -> float:
    """C45Split.setSplitPoint: the split moved onto a training value, as Weka's scan picks it.

    Weka walks the rows in order and takes a value when it is within EPS above ``point``
    (Utils.smOrEq) and more than EPS above the one taken so far (Utils.gr); values closer
    than EPS to each other make the row order matter.
    """
    known = values[~np.isnan(values)]
    known = known[_sm_or_eq(known, point)]
    # Weka starts from -Double.MAX_VALUE: a value of -Infinity is never taken, and a split
    # whose left side holds only such values sits at -MAX_VALUE.
    at = kept_by_scan(known, -sys.float_info.max)
    return -sys.float_info.max if at < 0 else float(known[at])


def kept_by_scan(values: np.ndarray, start: float) -> int:
    """Where Weka's running-best scan ends: walking in order, a value replaces the one kept
    (first ``start``) only when more than EPS above it (Utils.gr); -1 when none ever does.

    A value can only be kept where it exceeds every value before it (one that did not was at
    most EPS above a kept value then, and the kept value only grows), so only those running
    records are walked. A NaN is never kept, and never counts as a value before another
    (fmax passes over it), as in the scan itself.
    """
    if not len(values):
        return -1
    before = np.fmax.accumulate(np.concatenate([[-np.inf], values[:-1]]))
    records = np.flatnonzero(values > before)
    kept, at = start, -1
    for i, value in zip(records.tolist(), values[records].tolist()):
        if value - kept > EPS:
            kept, at = value, i
    return at

def sequential_sum(start: float, values: np.ndarray) -> float:
    """``start + v0 + v1 + ...`` added one at a time, as Java adds (numpy's sum pairs terms)."""
    if not len(values):
        return float(start)
    with np.errstate(over="ignore", invalid="ignore"):  # to Infinity or NaN, as Java does
        return float(np.cumsum(np.concatenate(([start], values)))[-1])


def sums_from_zero(index: np.ndarray, weights: np.ndarray, size: int) -> np.ndarray:
    """``weights`` summed per ``index``, each sum from 0 one weight at a time in order, as
    Weka's Distribution adds instances (np.bincount loops in index order; np.sum pairs)."""
    return np.bincount(index, weights=weights, minlength=size).astype(np.float64, copy=False)


def weka_quicksort(keys: np.ndarray) -> np.ndarray:
    """The order Weka's Utils.sortWithNoMissingValues gives ``keys``: its median-of-three
    quicksort, which is not stable, so equal keys come out in Weka's order and not in input
    order (the order J48 then sums their weights in). ``keys`` hold no NaN: J48 keys a missing
    value as Double.MAX_VALUE before it sorts."""
    if np.isnan(keys).any():
        raise ValidationError("Weka's quicksort sorts no NaN (key missing values as "
                              "Double.MAX_VALUE)", where="weka_quicksort")
    loops, given = _loops(len(keys))
    # Copies: the sort works on both in place.
    sorted_keys, index = given(np.array(keys, dtype=np.float64), np.arange(len(keys)))
    loops.weka_quicksort_in_place(sorted_keys, index)
    return np.asarray(index, dtype=np.int64)


# From this many instances a node's loops run compiled (numba's half second of loading is then
# repaid); once loaded, always. Both run one source and give the same numbers (_c45_loops).
COMPILED_FROM = 2_000
_compiled_loops = None


def _as_lists(*arrays: np.ndarray) -> tuple[list, ...]:
    return tuple(a.tolist() for a in arrays)  # the interpreter indexes lists fastest


def _as_contiguous(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    return tuple(np.ascontiguousarray(a) for a in arrays)  # what numba compiled them for


def _loops(instances: int):
    """The loops to run on a node of ``instances`` (interpreted, or compiled), and how to give
    them their arrays."""
    global _compiled_loops
    if _compiled_loops is None and instances >= COMPILED_FROM:
        from semrob.learn import _c45_compiled
        _compiled_loops = _c45_compiled
    if _compiled_loops is None:
        return _c45_loops, _as_lists
    return _compiled_loops, _as_contiguous


class Dist:
    """Weka's Distribution: class weights per bag (branch), and its per-bag, per-class and
    total sums, which Weka keeps beside the matrix (given here when summed in Weka's order,
    else summed from the matrix, exact when every weight is whole and every sum below 2^53)."""

    __slots__ = ("m", "per_bag", "per_class", "total")

    def __init__(self, m: np.ndarray, per_bag: np.ndarray | None = None,
                 per_class: np.ndarray | None = None, total: float | None = None) -> None:
        self.m = m  # (bags, classes)
        self.per_bag = m.sum(axis=1) if per_bag is None else per_bag
        self.per_class = m.sum(axis=0) if per_class is None else per_class
        self.total = float(m.sum()) if total is None else float(total)

    def max_class(self, bag: int | None = None) -> int:
        """Weka's maxClass: the first class with the most weight (strictly greater wins)."""
        if bag is not None and not _gr(self.per_bag[bag], 0):
            bag = None  # an empty bag answers with the whole distribution's class
        values = self.per_class if bag is None else self.m[bag]
        best, best_value = 0, 0.0
        for i, v in enumerate(values):
            if _gr(v, best_value):
                best, best_value = i, v
        return best

    def max_bag(self) -> int:
        """Weka's maxBag: the *last* bag with the most weight (greater or equal wins)."""
        best, best_value = -1, 0.0
        for i, v in enumerate(self.per_bag):
            if v - best_value > -EPS:
                best, best_value = i, v
        return best

    def num_incorrect(self, bag: int | None = None) -> float:
        if bag is None:
            return float(self.total - self.per_class[self.max_class()])
        return float(self.per_bag[bag] - self.m[bag, self.max_class(bag)])

    def check(self, min_leaf: float) -> bool:
        """At least two bags hold ``min_leaf`` or more."""
        return int(sum(1 for v in self.per_bag if v - min_leaf > -EPS)) > 1

    def prob(self, cls: int, bag: int | None = None) -> float:
        if bag is not None:
            pb = self.per_bag[bag]
            if _gr(pb, 0):
                return float(self.m[bag, cls] / pb)
        total = self.total
        return float(self.per_class[cls] / total) if not _eq(total, 0) else 0.0


# The entropies sum term by term in EntropyBasedSplitCrit's and GainRatioSplitCrit's order.
def _old_ent(d: Dist) -> float:
    return float(_log_func(d.total) - sequential_sum(0.0, _log_func(d.per_class)))


def _new_ent(d: Dist) -> float:
    # Bag by bag: + each class's term, then - the bag's.
    terms = np.hstack([_log_func(d.m), -_log_func(d.per_bag)[:, None]])
    return -sequential_sum(0.0, terms.ravel())


def _split_ent(d: Dist, total_with_unknown: float) -> float:
    total = d.total
    if not _gr(total, 0):
        return 0.0
    unknown = total_with_unknown - total
    return float(sequential_sum(0.0, -_log_func(d.per_bag)) - _log_func(unknown)
                 + _log_func(total_with_unknown))


def _info_gain(d: Dist, total_with_unknown: float, old_ent: float | None = None) -> float:
    unknown_rate = (total_with_unknown - d.total) / total_with_unknown
    numerator = ((_old_ent(d) if old_ent is None else old_ent) - _new_ent(d))
    numerator = (1 - unknown_rate) * numerator
    if _eq(numerator, 0):
        return 0.0
    return numerator / d.total


def _gain_ratio(d: Dist, total_with_unknown: float, info_gain: float) -> float:
    denominator = _split_ent(d, total_with_unknown)
    if _eq(denominator, 0):
        return 0.0
    return info_gain / (denominator / total_with_unknown)


def add_errs(N: float, e: float, CF: float) -> float:
    """C4.5's pessimistic extra errors for ``e`` errors among ``N`` (Weka's Stats.addErrs)."""
    if CF > 0.5:
        return 0.0
    if e < 1:
        base = N * (1 - math.pow(CF, 1 / N))
        if e == 0:
            return base
        return base + e * (add_errs(N, 1, CF) - base)
    if e + 0.5 >= N:
        return max(N - e, 0.0)
    z = float(ndtri(1 - CF))
    f = (e + 0.5) / N
    r = (f + (z * z) / (2 * N) + z * math.sqrt((f / N) - (f * f / N) + (z * z / (4 * N * N)))) / (
        1 + (z * z) / N)
    return (r * N) - e


# ================================================================================================
# Splits
# ================================================================================================
@dataclass
class _Split:
    att: int
    numeric: bool
    dist: Dist
    info_gain: float = 0.0
    gain_ratio: float = 0.0
    point: float = math.inf
    n_subsets: int = 0

    def which(self, values: np.ndarray) -> np.ndarray:
        """Branch per value; -1 where missing."""
        out = np.full(len(values), -1, dtype=np.int64)
        known = ~np.isnan(values)
        if self.numeric:
            # C45Split.whichSubset: left when Utils.smOrEq(value, point), so a value less than
            # EPS above the point goes left, as the split's distribution counted it.
            out[known] = np.where(_sm_or_eq(values[known], self.point), 0, 1)
        else:
            out[known] = values[known].astype(np.int64)
        return out

    def weights(self) -> np.ndarray:
        return self.dist.per_bag / self.dist.total


@dataclass
class _Data:
    """A node's instances: row indices into the training arrays and their weights."""

    rows: np.ndarray
    w: np.ndarray

    @property
    def total(self) -> float:
        return float(self.w.sum())


class _Tree:
    """The training arrays and the settings, shared by every node while a tree is built."""

    def __init__(self, X, y, kinds, n_values, n_classes, min_leaf, all_rows,
                 in_weka_order: bool) -> None:
        self.X, self.y, self.kinds = X, y, kinds
        # One contiguous array per attribute: a node gathers a column at a time, three times
        # faster than from the rows of X.
        self.columns = [np.ascontiguousarray(X[:, att]) for att in range(X.shape[1])]
        # Fractional weights: sums depend on their order, so keep Weka's (see the module doc).
        self.in_weka_order = in_weka_order
        self.n_values, self.n_classes, self.min_leaf = n_values, n_classes, min_leaf
        self.all_rows = all_rows
        n_all = len(all_rows)
        self.multi_val = all(kinds[a] == "nominal" and not _sm(n_values[a], 0.3 * n_all)
                             for a in range(X.shape[1])) if X.shape[1] else True
        self.n_all = n_all

    def class_dist(self, data: _Data, bags: np.ndarray | None = None, n_bags: int = 1) -> Dist:
        """Distribution.add for each instance in order."""
        y = self.y[data.rows]
        cells = y if bags is None else bags * self.n_classes + y
        m = sums_from_zero(cells, data.w, n_bags * self.n_classes).reshape(n_bags,
                                                                           self.n_classes)
        if not self.in_weka_order:
            return Dist(m)
        total = sequential_sum(0.0, data.w)
        per_bag = (sums_from_zero(bags, data.w, n_bags) if bags is not None else
                   np.array([total]))
        per_class = sums_from_zero(y, data.w, self.n_classes)
        return Dist(m, per_bag, per_class, total)

    def weka_sorted(self, att: int, data: _Data) -> _Data:
        """The node's instances after Instances.sort(att), which J48 does in place for every
        numeric attribute it tries: Weka's quicksort, missing values keyed as Double.MAX_VALUE.
        """
        if not self.in_weka_order:
            return data  # whole weights: the order changes no sum
        keys = self.columns[att][data.rows]
        order = weka_quicksort(np.where(np.isnan(keys), sys.float_info.max, keys))
        return _Data(data.rows[order], data.w[order])

    # --- candidate splits ------------------------------------------------------------------
    def nominal_split(self, att: int, data: _Data, total: float) -> _Split:
        values = self.columns[att][data.rows]
        known = ~np.isnan(values)
        k = int(self.n_values[att])
        d = self.class_dist(_Data(data.rows[known], data.w[known]),
                            values[known].astype(np.int64), k)
        split = _Split(att, False, d)
        if d.check(self.min_leaf):
            split.n_subsets = k
            split.info_gain = _info_gain(d, total)
            split.gain_ratio = _gain_ratio(d, total, split.info_gain)
        return split

    def numeric_split(self, att: int, data: _Data, total: float) -> _Split:
        """C45Split.handleNumericAttribute on instances sorted by ``att`` (missing last)."""
        values = self.columns[att][data.rows]
        if self.in_weka_order:
            # Weka reads the sorted instances up to the first missing value; a value sorted
            # after it (+Infinity, above the MAX_VALUE key) counts neither known nor missing.
            missing = np.flatnonzero(np.isnan(values))
            first_miss = int(missing[0]) if len(missing) else len(values)
            order = np.arange(first_miss)
        else:
            order = np.argsort(values, kind="stable")  # no value is missing here
        rows = data.rows[order]
        w = data.w[order]
        v = values[order]
        split = _Split(att, True, Dist(np.zeros((2, self.n_classes))))
        n_known = len(rows)
        all_known = self.class_dist(_Data(rows, w))
        known_total = all_known.total
        min_split = 0.1 * known_total / self.n_classes
        if not _gr(min_split, self.min_leaf):
            min_split = self.min_leaf
        elif _gr(min_split, 25):
            min_split = 25
        if _sm(float(n_known), 2 * min_split):
            return split
        default_ent = _old_ent(all_known)
        classes = self.y[rows]
        loops, given = _loops(n_known)
        best_at, best_gain, index = loops.numeric_split_scan(
            *given(v, classes, w, all_known.per_class.astype(np.float64)), float(known_total),
            float(total), float(default_ent), float(min_split))
        if index == 0:
            return split
        # The MDL correction, as Weka writes it (Utils.log2, Utils.smOrEq).
        gain = best_gain - (math.log(index) / LOG2) / total
        if gain - 0 < EPS or gain <= 0:
            return split
        point = (v[best_at + 1] + v[best_at]) / 2
        if point == v[best_at + 1]:
            point = v[best_at]
        # Distribution.addRange for each side: the bag's sum taken first, then added.
        m = np.zeros((2, self.n_classes))
        m[0] = sums_from_zero(classes[:best_at + 1], w[:best_at + 1], self.n_classes)
        if self.in_weka_order:
            m[1] = sums_from_zero(classes[best_at + 1:], w[best_at + 1:], self.n_classes)
            left_sum, right_sum = sequential_sum(0.0, w[:best_at + 1]), sequential_sum(
                0.0, w[best_at + 1:])
            split.dist = Dist(m, np.array([left_sum, right_sum]), all_known.per_class.copy(),
                              left_sum + right_sum)
        else:  # whole weights: every sum is exact, in any order
            m[1] = all_known.per_class - m[0]
            split.dist = Dist(m)
        split.n_subsets = 2
        split.point = float(point)
        split.info_gain = gain
        split.gain_ratio = _gain_ratio(split.dist, total, gain)
        return split

    def select(self, data: _Data) -> tuple[_Split | None, _Data]:
        """C45ModelSelection.selectModel: the split to make at a node (None for a leaf), and
        the node's instances in the order Weka's sorting leaves them."""
        d = self.class_dist(data)
        total = d.total
        if _sm(total, 2 * self.min_leaf) or _eq(total, d.per_class[d.max_class()]):
            return None, data
        candidates: list[_Split | None] = []
        average, valid = 0.0, 0
        for att in range(self.X.shape[1]):
            if self.kinds[att] == "numeric":
                data = self.weka_sorted(att, data)
                s = self.numeric_split(att, data, total)
            else:
                s = self.nominal_split(att, data, total)
            if s.n_subsets > 0:
                if (self.kinds[att] == "numeric" or self.multi_val
                        or _sm(self.n_values[att], 0.3 * self.n_all)):
                    average += s.info_gain
                    valid += 1
                candidates.append(s)
            else:
                candidates.append(None)
        if valid == 0:
            return None, data
        average /= valid
        best, min_result = None, 0.0
        for s in candidates:
            if s is not None and s.info_gain >= average - 1e-3 and _gr(s.gain_ratio, min_result):
                best, min_result = s, s.gain_ratio
        if best is None or _eq(min_result, 0):
            return None, data
        self.add_unknown(best, data)
        if best.numeric:
            best.point = weka_split_point(self.columns[best.att][self.all_rows], best.point)
        return best, data

    def add_unknown(self, split: _Split, data: _Data) -> None:
        """Distribution.addInstWithUnknown: missing values spread over the bags."""
        missing = np.isnan(self.columns[split.att][data.rows])
        if not missing.any():
            return
        d = split.dist
        bags = d.m.shape[0]
        probs = np.full(bags, 1.0 / bags) if _eq(d.total, 0) else d.per_bag / d.total
        y, w = self.y[data.rows[missing]], data.w[missing]
        # One instance at a time, as Weka adds them (missing values put the tree in Weka's order).
        m, per_bag, per_class = d.m.copy(), d.per_bag.copy(), d.per_class.copy()
        np.add.at(per_class, y, w)
        total = sequential_sum(d.total, w)
        for j in range(bags):
            share = probs[j] * w
            np.add.at(m[j], y, share)
            per_bag[j] = sequential_sum(per_bag[j], share)
        split.dist = Dist(m, per_bag, per_class, total)

    def split_data(self, split: _Split, data: _Data) -> list[_Data]:
        """ClassifierSplitModel.split: known values to their branch, missing to all."""
        which = split.which(self.columns[split.att][data.rows])
        weights = split.weights()
        out = []
        missing = which < 0
        for j in range(split.n_subsets):
            # In the node's order, a missing value's instance where it stands, as Weka's split.
            keep = (which == j) | (missing & _gr(weights[j], 0))
            w = np.where(missing, weights[j] * data.w, data.w)
            out.append(_Data(data.rows[keep], w[keep]))
        return out

    def reset_dist(self, split: _Split, data: _Data) -> Dist:
        """C45Split.resetDistribution: known values by branch, then the unknowns spread."""
        which = split.which(self.columns[split.att][data.rows])
        known = which >= 0
        d = self.class_dist(_Data(data.rows[known], data.w[known]), which[known],
                            split.n_subsets)
        tmp = _Split(split.att, split.numeric, d, point=split.point, n_subsets=split.n_subsets)
        self.add_unknown(tmp, data)
        return tmp.dist


@dataclass
class Node:
    """A node of the tree: a leaf, or a split with one child per branch."""

    dist: Dist  # the local model's distribution (one bag for a leaf)
    split: _Split | None = None
    children: list["Node"] = field(default_factory=list)
    data: _Data | None = None
    empty: bool = False

    @property
    def is_leaf(self) -> bool:
        return self.split is None


# ================================================================================================
# The estimator
# ================================================================================================
# Python frames one tree level costs at most (the deepest walk is growing: _grow → _grow).
_FRAMES_PER_LEVEL = 8


def _as_java_runs(method):
    """Run a method that walks the tree as J48's Java does: with room on the stack for the
    deepest tree, and with arithmetic that overflows without a word.

    J48's recursion grows a chain of hundreds of binary attributes; Python's default limit of
    1,000 frames does not. From Python 3.11 on, Python frames live on the heap, so a deeper
    limit costs memory, not a crash; a tree is no deeper than it has training rows.
    """
    @functools.wraps(method)
    def walking(self, *args, **kwargs):
        rows = len(args[0]) if method.__name__ == "fit" else getattr(self, "_rows", 0)
        needed = 200 + _FRAMES_PER_LEVEL * rows
        old = sys.getrecursionlimit()
        if needed > old:
            sys.setrecursionlimit(needed)
        try:
            # Java's arithmetic overflows to Infinity and NaN without a word (weights near
            # Double.MAX_VALUE); J48's answers then are this tree's, so numpy stays quiet too.
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                return method(self, *args, **kwargs)
        finally:
            if needed > old:
                sys.setrecursionlimit(old)
    return walking


class C45(Parameters):
    """J48's C4.5 (gain ratio, multiway nominal, binary numeric, fractional missing values,
    collapse, confidence-factor pruning with subtree raising)."""

    def __init__(self, confidence: float = 0.25, min_leaf: int = 2, unpruned: bool = False,
                 subtree_raising: bool = True) -> None:
        self.confidence = confidence
        self.min_leaf = min_leaf
        self.unpruned = unpruned
        self.subtree_raising = subtree_raising

    @_as_java_runs
    @keeps_state_when_failing
    def fit(self, X: np.ndarray, y: np.ndarray, *, kinds: Sequence[str],
            n_values: Sequence[int], classes: Sequence[str], names: Sequence[str],
            weights: np.ndarray | None = None) -> "C45":
        """Grow, collapse and prune a tree on X (nominal as value indices, NaN missing)."""
        X = _numbers(X, "X", ndim=2)
        y = _numbers(y, "y", ndim=1)
        if not isinstance(self.confidence, numbers.Real) or isinstance(self.confidence, bool):
            raise ValidationError(f"confidence factor must be a number, not "
                                  f"{self.confidence!r}", where="-C")
        if not 0 < self.confidence <= 0.5 and not self.unpruned:
            raise ValidationError(f"confidence factor must lie in (0, 0.5], not "
                                  f"{self.confidence}", where="-C")
        if (not isinstance(self.min_leaf, numbers.Integral) or isinstance(self.min_leaf, bool)
                or self.min_leaf < 1):
            raise ValidationError(f"minimum instances per leaf must be a whole number of at "
                                  f"least 1, not {self.min_leaf!r}", where="-M")
        kinds, n_values, classes, names = list(kinds), list(n_values), list(classes), list(names)
        _check_columns(X, kinds, n_values, names)
        if len(y) != len(X):
            raise ValidationError(f"{len(y)} class values for {len(X)} rows", where="y")
        if not classes:
            raise ValidationError("no classes named", where="classes")
        _check_codes(y, len(classes), "y", "class")
        w = np.ones(len(y)) if weights is None else _numbers(weights, "weights", ndim=1)
        if len(w) != len(y):
            raise ValidationError(f"{len(w)} weights for {len(y)} rows", where="weights")
        if not (np.isfinite(w) & (w >= 0)).all():
            raise ValidationError("every weight must be a finite number of at least 0",
                                  where="weights")
        self.CF_ = float(np.float32(self.confidence))  # J48 keeps it as a Java float
        self.kinds_, self.n_values_ = kinds, np.asarray(n_values, dtype=np.float64)
        self.classes_, self.names_ = classes, names
        self.n_features_in_ = X.shape[1]
        all_rows = np.arange(len(y))
        keep = ~np.isnan(y)
        if not keep.any():
            raise ValidationError("no instance has a class value", where="fit")
        yi = np.where(keep, y, 0).astype(np.int64)
        # A missing value splits an instance's weight into fractions; so do fractional weights.
        # Whole weights sum exactly in any order only while the sums stay below 2^53.
        fractional = bool(np.isnan(X[keep]).any() or (w[keep] != np.floor(w[keep])).any()
                          or not w[keep].sum() < 2.0 ** 53)
        self._tree = _Tree(X, yi, self.kinds_, self.n_values_, len(self.classes_),
                           self.min_leaf, all_rows, in_weka_order=fractional)
        self._rows = int(keep.sum())
        root_data = _Data(all_rows[keep], w[keep])
        self.root_ = self._grow(root_data)
        self._collapse(self.root_)
        if not self.unpruned:
            self._prune(self.root_)
        return self

    # --- growing, collapsing, pruning --------------------------------------------------------
    def _grow(self, data: _Data) -> Node:
        split, data_sorted = self._tree.select(data)
        if split is None or split.n_subsets <= 1:
            return Node(self._tree.class_dist(data), data=data, empty=_eq(data.total, 0))
        data = data_sorted
        node = Node(split.dist, split=split, data=data)
        node.children = [self._grow(part) for part in self._tree.split_data(split, data)]
        return node

    def _to_leaf(self, node: Node) -> None:
        # NoSplit(localModel().distribution()): the leaf keeps the split's distribution, whose
        # per-class and total sums answer for it.
        node.split = None
        node.children = []

    def _training_errors(self, node: Node) -> float:
        if node.is_leaf:
            return node.dist.num_incorrect()
        return sum(self._training_errors(c) for c in node.children)

    def _collapse(self, node: Node) -> None:
        if node.is_leaf:
            return
        if self._training_errors(node) >= node.dist.num_incorrect() - 1e-3:
            self._to_leaf(node)
        else:
            for c in node.children:
                self._collapse(c)

    def _errors_for_dist(self, d: Dist) -> float:
        total = d.total
        if _eq(total, 0):
            return 0.0
        wrong = d.num_incorrect()
        return wrong + add_errs(total, wrong, self.CF_)

    def _estimated_errors(self, node: Node) -> float:
        if node.is_leaf:
            return self._errors_for_dist(node.dist)
        return sum(self._estimated_errors(c) for c in node.children)

    def _errors_for_branch(self, node: Node, data: _Data) -> float:
        if node.is_leaf:
            return self._errors_for_dist(self._tree.class_dist(data))
        saved = node.split.dist
        node.split.dist = self._tree.reset_dist(node.split, data)
        parts = self._tree.split_data(node.split, data)
        node.split.dist = saved
        return sum(self._errors_for_branch(c, p) for c, p in zip(node.children, parts))

    def _new_distribution(self, node: Node, data: _Data) -> None:
        node.data = data
        if node.is_leaf:
            node.dist = self._tree.class_dist(data)
            if not _eq(data.total, 0):
                node.empty = False
            return
        node.split.dist = self._tree.reset_dist(node.split, data)
        node.dist = node.split.dist
        for c, p in zip(node.children, self._tree.split_data(node.split, data)):
            self._new_distribution(c, p)

    def _prune(self, node: Node) -> None:
        if node.is_leaf:
            return
        for c in node.children:
            self._prune(c)
        largest = node.dist.max_bag()
        if self.subtree_raising:
            errors_largest = self._errors_for_branch(node.children[largest], node.data)
        else:
            errors_largest = math.inf
        errors_leaf = self._errors_for_dist(node.dist)
        errors_tree = self._estimated_errors(node)
        if errors_leaf <= errors_tree + 0.1 + EPS and errors_leaf <= errors_largest + 0.1 + EPS:
            self._to_leaf(node)
            return
        if errors_largest <= errors_tree + 0.1 + EPS:
            branch = node.children[largest]
            node.split, node.children = branch.split, branch.children
            node.dist = branch.dist
            node.empty = branch.empty
            self._new_distribution(node, node.data)
            self._prune(node)

    # --- prediction ---------------------------------------------------------------------------
    @_as_java_runs
    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """Class probabilities per row, J48's getProbs (missing values split the weight)."""
        check_fitted(self)
        X = _numbers(X, "X", ndim=2)
        if X.shape[1] != self.n_features_in_:
            raise ValidationError(f"{X.shape[1]} attributes, but the tree was grown on "
                                  f"{self.n_features_in_}", where="X")
        _check_columns(X, self.kinds_, self.n_values_.astype(np.int64).tolist(), self.names_)
        return self._probs(self.root_, X, np.arange(len(X)), np.ones(len(X)))

    def _probs(self, node: Node, X, rows, weight) -> np.ndarray:
        # The sums nest as getProbs's recursion nests them: a row missing the node's value gets
        # 0 + the first child's total + the next child's..., each child's total summed first.
        # Floating-point addition does not associate, and Weka's Evaluation decides a tie by
        # the last bit, so the order is part of the answer.
        out = np.zeros((len(rows), len(self.classes_)))
        if len(rows) == 0:
            return out
        if node.is_leaf:
            d = node.dist
            total = d.total
            p = d.per_class / total if not _eq(total, 0) else np.zeros(len(self.classes_))
            return weight[:, None] * p[None, :]
        which = node.split.which(X[rows, node.split.att])
        missing = which < 0
        if missing.any():
            weights = node.split.weights()
            for j, child in enumerate(node.children):
                if not child.empty:
                    out[missing] += self._probs(child, X, rows[missing],
                                                weights[j] * weight[missing])
        for j, child in enumerate(node.children):
            here = which == j
            if not here.any():
                continue
            if child.empty:
                probs = np.array([node.dist.prob(c, j) for c in range(len(self.classes_))])
                out[here] = weight[here][:, None] * probs[None, :]
            else:
                out[here] = self._probs(child, X, rows[here], weight[here])
        return out

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Class index per row, as J48's classifyInstance (what ``weka ... -p`` prints)."""
        return classify(self.predict_proba(X))

    def score(self, X: np.ndarray, y: np.ndarray,
              sample_weight: np.ndarray | None = None) -> float:
        """Accuracy against the class indices ``y``, weighted, as Weka's Evaluation scores it
        (and ``semrob c45`` prints it): each row's class is the first strictly likeliest,
        which on probabilities tied within 1e-6 can differ from ``predict``'s; rows with no
        class value (NaN) are left out."""
        check_fitted(self)
        X, y = _numbers(X, "X", ndim=2), _numbers(y, "y", ndim=1)
        _check_codes(y, len(self.classes_), "y", "class")
        if len(y) != len(X):
            raise ValidationError(f"{len(y)} class values for {len(X)} rows", where="y")
        w = np.ones(len(y)) if sample_weight is None else _numbers(sample_weight, "sample_weight",
                                                                   ndim=1)
        if len(w) != len(y) or not (np.isfinite(w) & (w >= 0)).all():
            raise ValidationError(f"sample_weight must hold a finite weight of at least 0 for "
                                  f"each of the {len(y)} rows", where="sample_weight")
        known = ~np.isnan(y)
        if not w[known].sum() > 0:
            raise ValidationError("no row with a class value and some weight to score",
                                  where="y")
        right = evaluated(self.predict_proba(X))[known] == y[known]
        return float(np.sum(w[known] * right) / np.sum(w[known]))

    # --- The tree's size (its text in J48's format: semrob.export.j48_text) ---------------------
    @_as_java_runs
    def num_leaves(self, node: Node | None = None) -> int:
        """Leaves of the tree."""
        check_fitted(self)
        node = node or self.root_
        return 1 if node.is_leaf else sum(self.num_leaves(c) for c in node.children)

    @_as_java_runs
    def num_nodes(self, node: Node | None = None) -> int:
        """Nodes of the tree, leaves included."""
        check_fitted(self)
        node = node or self.root_
        return 1 if node.is_leaf else 1 + sum(self.num_nodes(c) for c in node.children)



def _numbers(values, name: str, *, ndim: int) -> np.ndarray:
    """``values`` as a float array of ``ndim`` dimensions, or ValidationError naming them."""
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"must hold numbers only ({exc})", where=name) from None
    if array.ndim != ndim:
        shape = "a matrix, a row per instance" if ndim == 2 else "one value per instance"
        raise ValidationError(f"must be {shape}, not of shape {array.shape}", where=name)
    return array


def _check_columns(X: np.ndarray, kinds: list, n_values: list, names: list) -> None:
    """The attributes' descriptions fit X, and its nominal cells are value indices or NaN."""
    for given, what in ((kinds, "kinds"), (n_values, "n_values"), (names, "names")):
        if len(given) != X.shape[1]:
            raise ValidationError(f"{len(given)} entries for {X.shape[1]} attributes",
                                  where=what)
    for att, kind in enumerate(kinds):
        if kind not in ("nominal", "numeric"):
            raise ValidationError(f"attribute {names[att]!r} is {kind!r}; C4.5 reads nominal "
                                  "and numeric attributes", where="kinds")
        if kind == "nominal":
            _check_codes(X[:, att], int(n_values[att]), "X", f"attribute {names[att]!r}")


def _check_codes(codes: np.ndarray, count: int, where: str, what: str) -> None:
    """Nominal codes are NaN (missing) or whole numbers from 0 to ``count`` - 1."""
    known = codes[~np.isnan(codes)]
    bad = known[(known != np.floor(known)) | (known < 0) | (known >= count)]
    if len(bad):
        raise ValidationError(f"{what}: {float(bad[0])!r} is no index of its {count} values (0 to "
                              f"{count - 1}, NaN missing)", where=where)
