"""What semrob's estimators share of scikit-learn's contract, and one thing it adds.

As in scikit-learn, the constructor only stores parameters, ``fit`` returns self, and what
``fit`` learns is kept in attributes whose names end in ``_``, which exist only once it has
run; using a model before then raises :class:`~semrob.errors.NotFittedError`. Added: a ``fit``
that fails leaves the estimator exactly as it was (scikit-learn may leave it half-fitted, which
then answers with the old model's parts beside the new one's).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TypeVar

from semrob.errors import NotFittedError

Fit = TypeVar("Fit", bound=Callable)


def is_learned(name: str) -> bool:
    """Whether an attribute of that name is one ``fit`` learns (public, ending in ``_``)."""
    return name.endswith("_") and not name.startswith("_")


def check_fitted(estimator: object, *, how: str = "fit it first") -> None:
    """Raise NotFittedError unless ``estimator`` has learned something (fitted or loaded);
    ``how`` says what would teach it."""
    if not any(is_learned(name) for name in vars(estimator)):
        raise NotFittedError(f"this {type(estimator).__name__} has learned nothing yet: {how}",
                             where=type(estimator).__name__)


def keeps_state_when_failing(fit: Fit) -> Fit:
    """Decorate a ``fit`` method so that, when it raises, every attribute of the estimator is
    put back as it was before the call."""
    @functools.wraps(fit)
    def fitting(self, *args, **kwargs):
        before = dict(vars(self))
        try:
            return fit(self, *args, **kwargs)
        except BaseException:
            vars(self).clear()
            vars(self).update(before)
            raise
    return fitting  # type: ignore[return-value]
