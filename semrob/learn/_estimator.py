"""What semrob's estimators share of scikit-learn's contract, and one thing it adds.

As in scikit-learn, the constructor only stores parameters, ``fit`` returns self, and what
``fit`` learns is kept in attributes whose names end in ``_``, which exist only once it has
run; using a model before then raises :class:`~semrob.errors.NotFittedError`. The parameters
are read and set with ``get_params``/``set_params``, so ``sklearn.base.clone`` copies an
estimator unfitted. (:class:`Parameters` gives them itself: inheriting scikit-learn's
``BaseEstimator`` would import ``sklearn.base``, 0.4 s, into every ``semrob c45`` run.)

Added: a ``fit`` that fails leaves the estimator exactly as it was (scikit-learn may leave it
half-fitted, which then answers with the old model's parts beside the new one's).
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any, TypeVar

from semrob.errors import NotFittedError, ValidationError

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


class Parameters:
    """``get_params`` and ``set_params`` as scikit-learn's: the parameters are the
    constructor's arguments, kept under their own names."""

    @classmethod
    def _parameter_names(cls) -> list[str]:
        signature = inspect.signature(cls.__init__)
        return sorted(name for name, p in signature.parameters.items()
                      if name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD))

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The parameters by name (none of them is an estimator, so ``deep`` changes nothing)."""
        return {name: getattr(self, name) for name in self._parameter_names()}

    def set_params(self, **params: Any) -> "Parameters":
        """Set parameters by name (checked when ``fit`` runs, as in scikit-learn); returns self."""
        known = self._parameter_names()
        unknown = sorted(set(params) - set(known))
        if unknown:
            raise ValidationError(f"{type(self).__name__} has no parameter {unknown[0]!r}; its "
                                  f"parameters are {', '.join(known)}",
                                  where=f"{type(self).__name__}.set_params")
        for name, value in params.items():
            setattr(self, name, value)
        return self
