"""C4.5's two loops over every instance of a node: Weka's quicksort and J48's numeric split scan.

Both must do exactly what Weka does, in Weka's order (see ``c45``'s module doc): the sort because
it is not stable, so equal keys must come out where Weka puts them; the scan because it sums
weights one instance at a time and compares gains with Weka's tolerance. This is plain Python,
run as it is on small nodes; ``_c45_compiled`` compiles these same functions with numba for
large ones (interpreted, the loops were four fifths of the training time on numeric data, and
loading numba costs half a second). One source, the same floating-point operations in the same
order and the same libm ``log``: both give the same numbers, as a test checks.
"""

from __future__ import annotations

import math

import numpy as np

EPS = 1e-6  # Weka's Utils.SMALL
LOG2 = math.log(2)


def weka_quicksort_in_place(keys: np.ndarray, index: np.ndarray) -> None:
    """Sort ``keys`` as Weka's median-of-three quicksort does, permuting ``index`` alongside.

    Weka permutes an index array and compares keys through it; keys and indices are swapped
    side by side here instead, which gives the same permutation. Weka recurses; the two halves
    are independent, so an explicit stack does as well (each partition pushes at most two
    ranges and fixes its pivot, so 2n + 2 entries always suffice).
    """
    a = keys
    n = len(a)
    stack = np.empty(2 * n + 2, dtype=np.int64)
    top = 0
    if n > 1:
        stack[0], stack[1], top = 0, n - 1, 2
    while top:
        top -= 2
        left, right = stack[top], stack[top + 1]
        width = right - left
        if width <= 0:
            continue
        if width <= 2:  # Weka's conditional swaps: (l, r) for two; (l, l+1), (l, r), (l+1, r)
            if width == 1:
                if a[left] > a[right]:
                    a[left], a[right] = a[right], a[left]
                    index[left], index[right] = index[right], index[left]
            else:
                for i, j in ((left, left + 1), (left, right), (left + 1, right)):
                    if a[i] > a[j]:
                        a[i], a[j] = a[j], a[i]
                        index[i], index[j] = index[j], index[i]
            continue
        center = (left + right) // 2
        for i, j in ((left, center), (left, right), (center, right)):
            if a[i] > a[j]:
                a[i], a[j] = a[j], a[i]
                index[i], index[j] = index[j], index[i]
        last = right - 1
        a[center], a[last] = a[last], a[center]
        index[center], index[last] = index[last], index[center]
        pivot = a[last]
        lo, hi = left + 1, last - 1
        while True:
            while a[lo] < pivot:
                lo += 1
            while a[hi] > pivot:
                hi -= 1
            if lo >= hi:
                break
            a[lo], a[hi] = a[hi], a[lo]
            index[lo], index[hi] = index[hi], index[lo]
            lo += 1
            hi -= 1
        a[lo], a[last] = a[last], a[lo]
        index[lo], index[last] = index[last], index[lo]
        stack[top], stack[top + 1] = lo + 1, right
        stack[top + 2], stack[top + 3] = left, lo - 1
        top += 4


def numeric_split_scan(values: np.ndarray, classes: np.ndarray, weights: np.ndarray,
                        per_class: np.ndarray, known_total: float, total: float,
                        default_ent: float, min_split: float) -> tuple[int, float, int]:
    """C45Split.handleNumericAttribute's loop over the known instances sorted by the attribute:
    (the position of the last instance left of the best split or -1, its information gain,
    the number of candidate splits that hold ``min_split`` on each side).

    Bag 1 starts with every instance (``per_class``, ``known_total``, summed as Weka adds
    them); Distribution.shiftRange moves them to bag 0 one at a time; at each change of value
    InfoGainSplitCrit.splitCritValue scores the split, newEnt summing bag by bag and class by
    class, as Java does.
    """
    n_classes = len(per_class)
    left = np.zeros(n_classes)
    right = per_class.copy()
    # Each class's entropy term, kept until an instance of the class moves: a term depends on
    # its weight alone, so it is the same number as when computed anew (as Weka does at every
    # split), and most splits move one instance, so one class, of several.
    left_terms = np.zeros(n_classes)
    right_terms = np.zeros(n_classes)
    moved = np.ones(n_classes, dtype=np.bool_)
    left_total, right_total = 0.0, known_total
    unknown_rate = (total - known_total) / total
    best_gain, best_at, index = 0.0, -1, 0
    last = 0
    for following in range(1, len(values)):
        if not values[following - 1] + 1e-5 < values[following]:
            continue
        for i in range(last, following):
            c, w = classes[i], weights[i]
            right[c] -= w
            left[c] += w
            right_total -= w
            left_total += w
            moved[c] = True
        # Utils.grOrEq on each side; EntropyBasedSplitCrit.logFunc written out in place (x <
        # 1e-6 counts 0), so that one source serves both the interpreter and numba.
        if ((min_split - left_total < EPS or left_total >= min_split)
                and (min_split - right_total < EPS or right_total >= min_split)):
            for c in range(n_classes):
                if moved[c]:
                    x = left[c]
                    left_terms[c] = 0.0 if x < 1e-6 else x * math.log(x) / LOG2
                    x = right[c]
                    right_terms[c] = 0.0 if x < 1e-6 else x * math.log(x) / LOG2
                    moved[c] = False
            ent = 0.0
            for c in range(n_classes):
                ent = ent + left_terms[c]
            ent = ent - (0.0 if left_total < 1e-6 else left_total * math.log(left_total) / LOG2)
            for c in range(n_classes):
                ent = ent + right_terms[c]
            ent = ent - (0.0 if right_total < 1e-6
                         else right_total * math.log(right_total) / LOG2)
            numerator = (1 - unknown_rate) * (default_ent - -ent)
            gain = 0.0 if (numerator < EPS and -numerator < EPS) else numerator / known_total
            if gain - best_gain > EPS:  # Utils.gr
                best_gain, best_at = gain, following - 1
            index += 1
        last = following
    return best_at, best_gain, index
