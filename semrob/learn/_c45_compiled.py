"""The loops of ``_c45_loops`` compiled with numba, for nodes large enough to repay loading it."""

from __future__ import annotations

import numba

from semrob.learn import _c45_loops


def _compiled(function):
    """``function`` compiled by numba, and cached on disk where a folder can be written."""
    try:  # compiled once, then loaded from numba's cache (beside this file, or the user's)
        return numba.njit(cache=True, nogil=True)(function)
    except RuntimeError:  # no folder to cache in (read-only install, no home): per process
        return numba.njit(nogil=True)(function)


weka_quicksort_in_place = _compiled(_c45_loops.weka_quicksort_in_place)
numeric_split_scan = _compiled(_c45_loops.numeric_split_scan)
