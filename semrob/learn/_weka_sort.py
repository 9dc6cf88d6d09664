"""Weka's quicksort (Utils.sortWithNoMissingValues, Weka 3.6), compiled with numba.

J48 sums a node's weights in the order this sort leaves its instances, and the sort is not
stable, so equal keys must come out exactly where Weka puts them (see ``c45``'s module doc).
It runs once per node and numeric attribute, on every instance of the node: interpreted, it
was two thirds of the training time on numeric data with missing values. Imported only when a
node's keys tie (distinct keys have one sorted order, which numpy's argsort gives).
"""

from __future__ import annotations

import numba
import numpy as np


def _weka_quicksort_in_place(keys: np.ndarray, index: np.ndarray) -> None:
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


try:  # compiled once, then loaded from numba's cache (beside this file, or the user's cache)
    weka_quicksort_in_place = numba.njit(cache=True, nogil=True)(_weka_quicksort_in_place)
except RuntimeError:  # no folder to cache in (read-only install, no home): compile per process
    weka_quicksort_in_place = numba.njit(nogil=True)(_weka_quicksort_in_place)
