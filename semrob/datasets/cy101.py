"""The CY101 100-object data set: behaviour-grounded sensorimotor features, as they really are.

A context is one behaviour–modality pair, one file ``sensorimotor_features/<behaviour>_<modality>.txt``
with no header and rows ``<object>_t<trial>,f1,f2,...``. Beside them: ``objects.txt`` (one object
per line), ``cy101_labels.csv`` (``object,words``) and ``objects_weight_height.txt`` (tab
separated; its header has an empty column). The real files are not clean, and this loader never
cleans them silently: every row it cannot use is reported as a :class:`Quirk` with its file and
row and left out (a NaN row, a row of the wrong width, a ``no_object`` pseudo-row, a duplicate
key, an unknown object), and what is merely unusual (unsorted rows, a missing trial) is reported
and otherwise harmless.
"""

from __future__ import annotations

import csv
import io
import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from semrob.datasets.files import read_text
from semrob.errors import DatasetError

FEATURES_DIR = "sensorimotor_features"
OBJECTS_FILE = "objects.txt"
LABELS_FILE = "cy101_labels.csv"
PROPERTIES_FILE = "objects_weight_height.txt"
TRIALS = (1, 2, 3, 4, 5)
PSEUDO_OBJECT = "no_object"

# Widths documented with the data; a modality not listed takes its file's most common width.
MODALITY_WIDTHS = {"audio": 100, "haptics": 70, "surf": 128, "vibro": 100, "flow": 10,
                   "fingers": 6, "color": 512}


@dataclass(frozen=True)
class Quirk:
    """One thing wrong or unusual in the real files, with where it is."""

    file: str
    row: int | None
    kind: str
    detail: str
    excluded: bool = True

    def __str__(self) -> str:
        where = f"{self.file}:{self.row}" if self.row is not None else self.file
        action = "excluded" if self.excluded else "kept"
        return f"{where}: {self.kind}: {self.detail} ({action})"


@dataclass
class Context:
    """The rows of one behaviour–modality file that can be used, sorted by object and trial."""

    behaviour: str
    modality: str
    objects: np.ndarray  # (n,) object names, dtype object
    trials: np.ndarray  # (n,) int trial numbers
    features: np.ndarray  # (n, width) float64, all finite

    @property
    def name(self) -> str:
        """The context's name, ``<behaviour>_<modality>``."""
        return f"{self.behaviour}_{self.modality}"

    @property
    def width(self) -> int:
        """Features per row."""
        return int(self.features.shape[1])


@dataclass
class CY101:
    """Everything usable in a CY101 folder, and the report of what was not."""

    root: Path
    contexts: dict[str, Context]
    objects: list[str]
    categories: dict[str, str]
    weights: dict[str, float]
    heights: dict[str, float]
    words: dict[str, tuple[str, ...]]
    quirks: list[Quirk] = field(default_factory=list)

    @property
    def category_names(self) -> list[str]:
        """The categories, sorted."""
        return sorted(set(self.categories.values()))

    def objects_of(self, category: str) -> list[str]:
        """The objects of one category, sorted."""
        return [o for o in self.objects if self.categories[o] == category]

    def quirk_counts(self) -> Counter:
        """How many quirks of each kind were found."""
        return Counter(q.kind for q in self.quirks)


def category_of(object_name: str) -> str:
    """The category of a CY101 object: its name up to the first underscore."""
    return object_name.split("_", 1)[0]


def split_key(key: str) -> tuple[str, int] | None:
    """``ball_base_t3`` → ``("ball_base", 3)``; None when the key has no ``_t<trial>`` suffix."""
    name, sep, trial = key.rpartition("_t")
    if not sep or not name or not trial.isdigit():
        return None
    return name, int(trial)


def available_contexts(root: Path | str) -> list[tuple[str, str]]:
    """The (behaviour, modality) pairs that have a feature file, sorted."""
    folder = Path(root) / FEATURES_DIR
    if not folder.is_dir():
        raise DatasetError("no sensorimotor_features folder", where=str(root))
    pairs = []
    for path in sorted(folder.glob("*.txt")):
        behaviour, sep, modality = path.stem.rpartition("_")
        if sep and behaviour:
            pairs.append((behaviour, modality))
    if not pairs:
        raise DatasetError("no <behaviour>_<modality>.txt feature files", where=str(folder))
    return pairs


def select_contexts(root: Path | str, behaviours: Iterable[str] | None = None,
                    modalities: Iterable[str] | None = None) -> list[tuple[str, str]]:
    """The available contexts restricted to the named behaviours and modalities (names checked)."""
    pairs = available_contexts(root)
    known_b = sorted({b for b, _ in pairs})
    known_m = sorted({m for _, m in pairs})
    chosen_b = _checked(behaviours, known_b, "behaviour")
    chosen_m = _checked(modalities, known_m, "modality")
    chosen = [(b, m) for b, m in pairs if b in chosen_b and m in chosen_m]
    if not chosen:
        raise DatasetError(f"no feature file for behaviours {sorted(chosen_b)} with modalities "
                           f"{sorted(chosen_m)}", where=str(root))
    return chosen


def _checked(names: Iterable[str] | None, known: list[str], what: str) -> set[str]:
    if names is None:
        return set(known)
    names = list(names)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise DatasetError(f"unknown {what} {unknown[0]!r}; the data has: {', '.join(known)}",
                           where=what)
    return set(names)


def load(root: Path | str, *, behaviours: Iterable[str] | None = None,
         modalities: Iterable[str] | None = None, properties: bool = True) -> CY101:
    """Read a CY101 folder: the chosen contexts, the objects and their properties, every quirk.

    Without ``properties`` (nothing will be ordered by weight or height) a folder without the
    properties file is read too, with no weights and heights.
    """
    root = Path(root)
    if not root.is_dir():
        raise DatasetError("no such data folder", where=str(root))
    quirks: list[Quirk] = []
    objects = _read_objects(root / OBJECTS_FILE, quirks)
    known = set(objects)
    weights, heights = (_read_properties(root / PROPERTIES_FILE, known, quirks)
                        if properties or (root / PROPERTIES_FILE).is_file() else ({}, {}))
    words = _read_words(root / LABELS_FILE, known, quirks)
    contexts = {}
    for behaviour, modality in select_contexts(root, behaviours, modalities):
        ctx = _read_context(root, behaviour, modality, known, quirks)
        if len(ctx.objects):
            contexts[ctx.name] = ctx
    if not contexts:
        raise DatasetError("no usable feature rows in any chosen context", where=str(root))
    return CY101(root=root, contexts=contexts, objects=objects,
                 categories={o: category_of(o) for o in objects}, weights=weights,
                 heights=heights, words=words, quirks=quirks)


def _require(path: Path) -> Path:
    if not path.is_file():
        raise DatasetError("missing file", where=str(path))
    return path


def _read_objects(path: Path, quirks: list[Quirk]) -> list[str]:
    names: list[str] = []
    seen: set[str] = set()
    rel = path.name
    for row, line in enumerate(read_text(_require(path)).splitlines(), 1):
        name = line.strip()
        if not name:
            continue
        if name == PSEUDO_OBJECT:
            quirks.append(Quirk(rel, row, "pseudo-object", f"{name!r} is not an object"))
        elif name in seen:
            quirks.append(Quirk(rel, row, "duplicate object", name))
        else:
            seen.add(name)
            names.append(name)
    if not names:
        raise DatasetError("no objects listed", where=str(path))
    return sorted(names)


def _read_properties(path: Path, known: set[str], quirks: list[Quirk]
                     ) -> tuple[dict[str, float], dict[str, float]]:
    weights: dict[str, float] = {}
    heights: dict[str, float] = {}
    rel = path.name
    lines = read_text(_require(path)).splitlines()
    header = [c.strip().lower() for c in lines[0].split("\t")] if lines else []
    # The real header is "object<TAB><TAB>weight<TAB>height" while the rows have three columns:
    # empty header cells are dropped so the named columns line up with the values.
    names = [c for c in header if c]
    try:
        i_obj, i_w, i_h = names.index("object"), names.index("weight"), names.index("height")
    except ValueError:
        raise DatasetError("header must name the columns object, weight and height",
                           where=f"{path}:1") from None
    for row, line in enumerate(lines[1:], 2):
        if not line.strip():
            continue
        cells = [c.strip() for c in line.split("\t") if c.strip()]
        if len(cells) != len(names):
            quirks.append(Quirk(rel, row, "wrong width", f"{len(cells)} columns, not {len(names)}"))
            continue
        name = cells[i_obj]
        if name == PSEUDO_OBJECT:
            quirks.append(Quirk(rel, row, "pseudo-object", f"{name!r} is not an object"))
            continue
        if name not in known:
            quirks.append(Quirk(rel, row, "unknown object", name))
            continue
        try:
            w, h = float(cells[i_w]), float(cells[i_h])
        except ValueError:
            quirks.append(Quirk(rel, row, "not a number", f"{cells[i_w]!r}, {cells[i_h]!r}"))
            continue
        if not (math.isfinite(w) and math.isfinite(h)):
            quirks.append(Quirk(rel, row, "NaN values", name))
            continue
        if w <= 0 or h <= 0:
            quirks.append(Quirk(rel, row, "not positive", f"{name}: weight {w:g}, height {h:g}"))
            continue
        if name in weights:
            quirks.append(Quirk(rel, row, "duplicate key", name))
            continue
        weights[name], heights[name] = w, h
    reported = {q.detail.split(":")[0] for q in quirks if q.file == rel}
    for name in sorted(known - set(weights) - reported):  # ordering leaves it out
        quirks.append(Quirk(rel, None, "no properties", name, excluded=False))
    return weights, heights


def _read_words(path: Path, known: set[str], quirks: list[Quirk]) -> dict[str, tuple[str, ...]]:
    words: dict[str, tuple[str, ...]] = {}
    rel = path.name
    with io.StringIO(read_text(_require(path)), newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, [])
        if [c.strip().lower() for c in header[:2]] != ["object", "words"]:
            raise DatasetError("header must be object,words", where=f"{path}:1")
        for row, cells in enumerate(reader, 2):
            if not cells:
                continue
            name = cells[0].strip()
            if name not in known:
                quirks.append(Quirk(rel, row, "unknown object", name))
                continue
            text = cells[1] if len(cells) > 1 else ""
            words[name] = tuple(w.strip() for w in text.split(",") if w.strip())
    return words


def _read_context(root: Path, behaviour: str, modality: str, known: set[str],
                  quirks: list[Quirk]) -> Context:
    path = root / FEATURES_DIR / f"{behaviour}_{modality}.txt"
    rel = f"{FEATURES_DIR}/{path.name}"
    lines = read_text(path).splitlines()
    split = [line.split(",") for line in lines]
    widths = Counter(len(cells) - 1 for cells in split if len(cells) > 1)
    width = MODALITY_WIDTHS.get(modality) or (widths.most_common(1)[0][0] if widths else 0)
    keys: list[tuple[str, int]] = []
    rows: list[list[str]] = []
    seen: dict[tuple[str, int], int] = {}
    for row, cells in enumerate(split, 1):
        if not cells or not cells[0].strip():
            continue
        key = cells[0].strip()
        parsed = split_key(key)
        if parsed is None:
            quirks.append(Quirk(rel, row, "bad key", f"{key!r} is not <object>_t<trial>"))
            continue
        name, trial = parsed
        if name == PSEUDO_OBJECT:
            quirks.append(Quirk(rel, row, "pseudo-object", key))
            continue
        if name not in known:
            quirks.append(Quirk(rel, row, "unknown object", key))
            continue
        if len(cells) - 1 != width:
            quirks.append(Quirk(rel, row, "wrong width", f"{key}: {len(cells) - 1} values, "
                                f"not {width}"))
            continue
        if (name, trial) in seen:
            quirks.append(Quirk(rel, row, "duplicate key",
                                f"{key} (first at row {seen[name, trial]})"))
            continue
        seen[name, trial] = row
        keys.append((name, trial))
        rows.append(cells[1:])
    features = np.empty((len(rows), width), dtype=np.float64)
    good = np.ones(len(rows), dtype=bool)
    rows_of = [seen[k] for k in keys]
    for i, cells in enumerate(rows):
        try:
            features[i] = np.asarray(cells, dtype=np.float64)
        except ValueError:
            quirks.append(Quirk(rel, rows_of[i], "not a number", f"{keys[i][0]}_t{keys[i][1]}"))
            good[i] = False
    finite = np.isfinite(features).all(axis=1) & good
    for i in np.flatnonzero(~finite & good):
        quirks.append(Quirk(rel, rows_of[i], "NaN values", f"{keys[i][0]}_t{keys[i][1]}"))
    keys = [k for k, ok in zip(keys, finite) if ok]
    features = features[finite]
    if keys != sorted(keys):
        first = next(i for i in range(1, len(keys)) if keys[i] < keys[i - 1])
        quirks.append(Quirk(rel, rows_of[first] if first < len(rows_of) else None, "unsorted rows",
                            f"{keys[first][0]}_t{keys[first][1]} comes after "
                            f"{keys[first - 1][0]}_t{keys[first - 1][1]}; rows sorted on reading",
                            excluded=False))
    order = sorted(range(len(keys)), key=keys.__getitem__)
    keys = [keys[i] for i in order]
    features = features[order] if order else features
    _report_missing_trials(rel, keys, known, quirks)
    return Context(behaviour=behaviour, modality=modality,
                   objects=np.array([k[0] for k in keys], dtype=object),
                   trials=np.array([k[1] for k in keys], dtype=np.int64), features=features)


def _report_missing_trials(rel: str, keys: Sequence[tuple[str, int]], known: set[str],
                           quirks: list[Quirk]) -> None:
    present: dict[str, set[int]] = {}
    for name, trial in keys:
        present.setdefault(name, set()).add(trial)
    for name in sorted(known):
        missing = [t for t in TRIALS if t not in present.get(name, set())]
        if missing:
            quirks.append(Quirk(rel, None, "missing trial",
                                f"{name}: no usable row for trial "
                                + ", ".join(f"t{t}" for t in missing), excluded=False))


@dataclass
class Interactions:
    """Every (object, trial) of the chosen contexts on one row index; NaN where unobserved."""

    objects: np.ndarray  # (n,) object names
    trials: np.ndarray  # (n,) trial numbers
    X: dict[str, np.ndarray]  # context name → (n, width), NaN rows where the context has none

    def row_of(self) -> dict[tuple[str, int], int]:
        """(object, trial) → row index."""
        return {(o, int(t)): i for i, (o, t) in enumerate(zip(self.objects, self.trials))}

    def restricted(self, contexts: Iterable[str]) -> "Interactions":
        """The same rows with only the named contexts."""
        names = list(contexts)
        unknown = [c for c in names if c not in self.X]
        if unknown:
            raise DatasetError(f"unknown context {unknown[0]!r}", where="contexts")
        return Interactions(self.objects, self.trials, {c: self.X[c] for c in names})


def interactions(data: CY101, contexts: Iterable[str] | None = None) -> Interactions:
    """Align the chosen contexts (default all) on the union of their (object, trial) rows."""
    names = sorted(data.contexts) if contexts is None else list(contexts)
    for name in names:
        if name not in data.contexts:
            raise DatasetError(f"unknown context {name!r}; the data has: "
                               + ", ".join(sorted(data.contexts)), where="contexts")
    keys = sorted({(o, int(t)) for name in names
                   for o, t in zip(data.contexts[name].objects, data.contexts[name].trials)})
    index = {k: i for i, k in enumerate(keys)}
    X = {}
    for name in names:
        ctx = data.contexts[name]
        matrix = np.full((len(keys), ctx.width), np.nan)
        rows = [index[(o, int(t))] for o, t in zip(ctx.objects, ctx.trials)]
        matrix[rows] = ctx.features
        X[name] = matrix
    return Interactions(objects=np.array([k[0] for k in keys], dtype=object),
                        trials=np.array([k[1] for k in keys], dtype=np.int64), X=X)
