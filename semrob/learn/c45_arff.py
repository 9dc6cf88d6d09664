"""C4.5 on Weka ARFF data: the class is the last attribute, as in Weka."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from semrob.datasets.arff import ArffData, Attribute, column_codes
from semrob.errors import DatasetError, ValidationError
from semrob.learn.c45 import C45, evaluated, sequential_sum


@dataclass
class Table:
    """ARFF rows as C4.5 reads them."""

    X: np.ndarray
    y: np.ndarray
    kinds: list[str]
    n_values: list[int]
    values: list[tuple[str, ...]]
    names: list[str]
    classes: tuple[str, ...]
    class_name: str
    weights: np.ndarray  # one per row: the file's instance weights, else 1
    declared: list[str]  # each feature's kind as the file declares it (a date is numeric above)


def table(data: ArffData, class_index: int = -1, *, source: str | None = None,
          labelled: bool = True) -> Table:
    """Features (nominal as value indices, NaN missing) and class codes of an ARFF relation.

    Errors name ``source`` (the file) when given, else the relation. Data to learn from must
    have a class value somewhere; data only to predict (``labelled=False``) need not.
    """
    where = source or data.relation
    if not data.attributes:
        raise DatasetError("no attributes", where=where)
    target = data.attributes[class_index]
    if target.kind != "nominal":
        raise ValidationError(f"the class attribute {target.name!r} must be nominal, not "
                              f"{target.kind}", where=where)
    if len(target.values) < 2:
        raise ValidationError(f"the class attribute {target.name!r} declares one value; C4.5 "
                              "needs two or more (Weka's J48 refuses a unary class)", where=where)
    features = [a for a in data.attributes if a is not target]
    unusable = [a for a in features if a.kind not in ("numeric", "nominal", "date")]
    if unusable:
        raise ValidationError(f"attribute {unusable[0].name!r} is {unusable[0].kind}; C4.5 reads "
                              "numeric, date and nominal attributes", where=where)
    if not data.rows:
        raise DatasetError("the data section is empty", where=where)
    index = [data.attributes.index(a) for a in features]
    t_index = data.attributes.index(target)
    declared = [a.kind for a in features]
    # A date is numeric to J48 (milliseconds since the epoch), split in two as a number is.
    features = [Attribute(a.name, "numeric") if a.kind == "date" else a for a in features]
    X = np.empty((len(data.rows), len(features)))
    for j, i in enumerate(index):
        X[:, j] = column_codes(data, i)
    y = column_codes(data, t_index)
    if labelled and np.isnan(y).all():
        raise DatasetError(f"no instance has a value of the class attribute {target.name!r}",
                           where=where)
    weights = np.ones(len(data.rows)) if data.weights is None else np.array(data.weights, float)
    return Table(X, y, [a.kind for a in features], [len(a.values) for a in features],
                 [a.values for a in features], [a.name for a in features], target.values,
                 target.name, weights, declared)


def aligned(train: Table, test: Table) -> Table:
    """The test relation in the training relation's terms: the same attributes and kinds, and
    each nominal value (the class's too) coded as training codes it.

    Values are matched by name, so a test header that declares them in another order, or only
    some of them, reads as the training header does (Weka refuses such a header; coding by
    position would silently test other values). A value training never declared is refused.
    """
    if train.names != test.names or train.kinds != test.kinds:
        raise ValidationError("test attributes differ from the training attributes",
                              where="--test")
    for name, ours, theirs in zip(train.names, train.declared, test.declared):
        if ours != theirs:  # a date learned in ms must not be tested on plain numbers
            raise ValidationError(f"attribute {name!r} is {ours} in training and {theirs} in "
                                  "the test file", where="--test")
    X = test.X.copy()
    for j, (name, a, b) in enumerate(zip(train.names, train.values, test.values)):
        if train.kinds[j] != "nominal":
            continue
        X[:, j] = _recoded(test.X[:, j], a, b, f"attribute {name!r}")
    y = _recoded(test.y, train.classes, test.classes, f"the class {train.class_name!r}")
    return Table(X, y, train.kinds, train.n_values, train.values, train.names, train.classes,
                 train.class_name, test.weights, train.declared)


def _recoded(codes: np.ndarray, training: tuple[str, ...], declared: tuple[str, ...],
             what: str) -> np.ndarray:
    position = {v: k for k, v in enumerate(training)}
    extra = [v for v in declared if v not in position]
    if extra:
        raise ValidationError(f"{what} has value {extra[0]!r}, which training never declared",
                              where="--test")
    to_training = np.array([position[v] for v in declared], dtype=np.float64)
    out = np.full(len(codes), np.nan)
    known = ~np.isnan(codes)
    out[known] = to_training[codes[known].astype(np.int64)] if len(to_training) else np.nan
    return out


def fit(t: Table, **params) -> C45:
    """A C4.5 tree fitted on a table."""
    return C45(**params).fit(t.X, t.y, kinds=t.kinds, n_values=t.n_values, classes=t.classes,
                             names=t.names, weights=t.weights)


def percent_correct(t: Table, proba: np.ndarray) -> float:
    """Weka's Evaluation.pctCorrect, to the last bit: 100 times the weight of the rows whose
    strictly likeliest class is their own, over the weight of the rows with a class value,
    both summed row by row as Weka sums them (NaN when that weight is 0)."""
    known = ~np.isnan(t.y)
    return _pct_correct(t.weights[known], evaluated(proba[known]) == t.y[known])


def _pct_correct(weights: np.ndarray, right: np.ndarray) -> float:
    with_class = sequential_sum(0.0, weights)
    if with_class == 0:
        return math.nan
    # Weka adds each right row's weight to m_Correct, one at a time from 0.
    return 100 * sequential_sum(0.0, np.where(right, weights, 0.0)) / with_class


# ================================================================================================
# Weka's cross-validation: java.util.Random, Instances.randomize, stratify, trainCV / testCV
# ================================================================================================
class JavaRandom:
    """java.util.Random, bit for bit."""

    MULT, ADD, MASK = 0x5DEECE66D, 0xB, (1 << 48) - 1

    def __init__(self, seed: int) -> None:
        self.seed = (seed ^ self.MULT) & self.MASK

    def _next(self, bits: int) -> int:
        self.seed = (self.seed * self.MULT + self.ADD) & self.MASK
        value = self.seed >> (48 - bits)
        return value - (1 << 32) if value >= 1 << 31 else value  # Java's (int) cast

    def next_int(self, bound: int) -> int:
        """Random.nextInt(bound)."""
        if bound & -bound == bound:
            return (bound * self._next(31)) >> 31
        while True:
            bits = self._next(31)
            value = bits % bound
            if bits - value + (bound - 1) < (1 << 31):
                return value


def _randomize(rows: list[int], random: JavaRandom) -> None:
    """Instances.randomize: Fisher-Yates from the end, drawing from ``random``."""
    for j in range(len(rows) - 1, 0, -1):
        k = random.next_int(j + 1)
        rows[j], rows[k] = rows[k], rows[j]


def weka_folds(y: np.ndarray, folds: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(training rows, test rows) of each fold, in the order Weka's
    Evaluation.crossValidateModel gives them to the classifier.

    The order of the training rows matters: where two values lie within 1e-6 of each other, the
    split point J48 picks is the first it meets.
    """
    order = list(range(len(y)))
    random = JavaRandom(seed)
    _randomize(order, random)
    # Instances.stratify: group by class (a stable selection sort of Weka's own), then deal.
    index = 1
    while index < len(order):
        first = y[order[index - 1]]
        for j in range(index, len(order)):
            other = y[order[j]]
            if first == other or (np.isnan(first) and np.isnan(other)):
                order[index], order[j] = order[j], order[index]
                index += 1
        index += 1
    dealt = []
    for start in range(folds):
        dealt.extend(order[start::folds])
    n = len(dealt)
    out = []
    for fold in range(folds):
        size = n // folds + (1 if fold < n % folds else 0)
        offset = fold if fold < n % folds else n % folds
        first = fold * (n // folds) + offset
        # Instances.trainCV: the rows before the fold, those after it, then shuffled by the
        # same Random, which runs on from fold to fold.
        train = dealt[:first] + dealt[first + size:]
        _randomize(train, random)
        out.append((np.array(train, dtype=np.int64),
                    np.array(dealt[first:first + size], dtype=np.int64)))
    return out


def cross_validate(t: Table, folds: int = 10, seed: int = 1, **params) -> float:
    """Weka's cross-validated pctCorrect (a percentage) over its stratified folds, rows with a
    missing class left out, weighted and summed as Weka's Evaluation does (NaN when no row has
    weight).

    As Weka's Evaluation: a test row is right when its strictly likeliest class is its own; a
    fold whose training rows have no class value gets an empty tree, which classifies nothing.
    """
    if folds < 2 or folds > len(t.y):
        raise ValidationError(f"folds must lie in 2..{len(t.y)}", where="--folds")
    weights, right = [], []
    for train, test in weka_folds(t.y, folds, seed):
        scored = test[~np.isnan(t.y[test])]
        weights.append(t.weights[scored])
        if np.isnan(t.y[train]).all():
            right.append(np.zeros(len(scored), dtype=bool))
            continue
        model = C45(**params).fit(t.X[train], t.y[train], kinds=t.kinds, n_values=t.n_values,
                                  classes=t.classes, names=t.names, weights=t.weights[train])
        right.append(evaluated(model.predict_proba(t.X[scored])) == t.y[scored])
    return _pct_correct(np.concatenate(weights), np.concatenate(right))
