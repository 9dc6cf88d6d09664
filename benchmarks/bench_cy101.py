#!/usr/bin/env python3
"""CY101 benchmark: the whole behaviour evaluation on the real files, and where its speed comes from.

    python benchmarks/bench_cy101.py [--data ../shared/datasets/cy101] [--repeats 200]

Measures, in one run on this machine:

1. the whole evaluation (recognition with the 200-repeat context curve, grouping of all 190
   category pairs, category recognition, ordering by weight and by height), wall time, with the
   accuracies it reached — the target is 60 s on 2 cores;
2. grouping against the straightforward scikit-learn route (one ``KNeighborsClassifier`` per
   pair, context and fold), timed on a sample of pairs and scaled to 190;
3. one fold of ordering by weight against ``SVC(kernel="rbf")`` trained on explicit
   ``[x_j, x_i]`` rows, every context.

It writes results/cy101.json and the CY101 section of RESULTS.md.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(HERE))

from results_md import replace_section  # noqa: E402


def naive_grouping_seconds(rows, n_pairs: int) -> tuple[float, int]:
    """Seconds for ``n_pairs`` category pairs through a fresh scikit-learn k-NN per step."""
    from sklearn.neighbors import KNeighborsClassifier
    from semrob.datasets.cy101 import category_of
    categories = sorted({category_of(o) for o in rows.objects})
    pairs = list(itertools.combinations(categories, 2))[:n_pairs]
    t0 = time.perf_counter()
    for a, b in pairs:
        member = np.array([category_of(o) in (a, b) for o in rows.objects])
        for name, features in rows.X.items():
            seen = member & ~np.isnan(features).any(axis=1)
            for trial in range(1, 6):
                train = seen & (rows.trials != trial)
                test = seen & (rows.trials == trial)
                if test.any():
                    KNeighborsClassifier(3, algorithm="brute").fit(
                        features[train], rows.objects[train]).predict_proba(features[test])
    return time.perf_counter() - t0, len(pairs)


def ordering_fold(rows, values, explicit: bool) -> float:
    """Seconds for one fold of ordering by weight, every context (ours or explicit pair rows)."""
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC
    from semrob.learn import behaviour_eval as be
    from semrob.learn.ordering import PairwiseOrderSVM, pair_features
    folds = be.object_folds(rows.objects, 5, 1)
    row = rows.row_of()
    sets = []
    for f, objs in enumerate(folds):
        drawn, _ = be.ordering_sets(values, objs, n_sets=4, seed=1 + f)
        sets += [(f, m) for m in drawn.values()]
    first, second, y, fold = [], [], [], []
    for f, members in sets:
        for j, i in itertools.permutations(members, 2):
            for t in range(1, 6):
                if (j, t) in row and (i, t) in row:
                    first.append(row[j, t]); second.append(row[i, t])
                    y.append(int(values[j] > values[i])); fold.append(f)
    first, second, y, fold = map(np.array, (first, second, y, fold))
    train, test = fold != 0, fold == 0
    t0 = time.perf_counter()
    if explicit:
        for name, X in rows.X.items():
            seen = ~np.isnan(X).any(axis=1)
            ok_tr = train & seen[first] & seen[second]
            ok_te = test & seen[first] & seen[second]
            model = make_pipeline(StandardScaler(), SVC(kernel="rbf", gamma="scale"))
            model.fit(pair_features(X, first[ok_tr], second[ok_tr]), y[ok_tr])
            model.predict(pair_features(X, first[ok_te], second[ok_te]))
    else:
        model = PairwiseOrderSVM(n_jobs=1, symmetric=False).fit(
            rows.X, first[train], second[train], y[train])
        model.context_predict(rows.X, first[test], second[test])
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "datasets" / "cy101")
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--naive-pairs", type=int, default=6)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "cy101.json")
    args = ap.parse_args()

    from semrob.datasets import cy101
    from semrob.workflows import behaviour as wf

    load_start = os.getloadavg()[0]
    t0 = time.perf_counter()
    ev = wf.evaluate(args.data, repeats=args.repeats)
    total = time.perf_counter() - t0
    print(f"whole evaluation: {total:.1f} s  {ev.seconds}", flush=True)

    rows = cy101.interactions(cy101.load(args.data))
    t0 = time.perf_counter()
    from semrob.learn import behaviour_eval as be
    votes = be.trial_votes(rows)
    be.grouping(votes)
    ours_group = time.perf_counter() - t0
    naive_s, n_pairs = naive_grouping_seconds(rows, args.naive_pairs)
    naive_group = naive_s / n_pairs * 190
    print(f"grouping: ours {ours_group:.2f} s, sklearn per pair {naive_group:.1f} s (scaled "
          f"from {n_pairs} pairs)", flush=True)
    data = cy101.load(args.data)
    ours_fold = ordering_fold(rows, data.weights, explicit=False)
    explicit_fold = ordering_fold(rows, data.weights, explicit=True)
    print(f"ordering fold: ours {ours_fold:.2f} s, explicit SVC {explicit_fold:.2f} s", flush=True)

    result = {
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "machine": {
            "cpus": os.cpu_count(), "python": platform.python_version(),
            "load_start": load_start, "load_end": os.getloadavg()[0]},
        "whole_s": total, "steps_s": ev.seconds,
        "accuracy": {"recognition": ev.recognition.accuracy,
                     "categorisation": ev.categorisation.accuracy,
                     "weight": ev.orderings["weight"].accuracy,
                     "height": ev.orderings["height"].accuracy,
                     "grouping_perfect": ev.grouping.perfect},
        "grouping": {"ours_s": ours_group, "sklearn_per_pair_s": naive_group,
                     "sampled_pairs": n_pairs},
        "ordering_fold": {"ours_s": ours_fold, "explicit_svc_s": explicit_fold},
        "repeats": args.repeats,
    }
    args.out.parent.mkdir(exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    write_section(result)


def write_section(r: dict) -> None:
    acc = r["accuracy"]
    lines = [
        "## CY101 behaviour-grounded perception (`benchmarks/bench_cy101.py`)", "",
        f"Run {r['when']} on {r['machine']['cpus']} cores, Python {r['machine']['python']}, "
        f"load average {r['machine']['load_start']:.2f} at start, "
        f"{r['machine']['load_end']:.2f} at end.", "",
        "| measure | semrob | alternative | ratio | target | met |", "|---|---|---|---|---|---|",
        f"| whole evaluation (4 tasks, curve with {r['repeats']} repeats per size), wall time "
        f"| {r['whole_s']:.1f} s | — | — | ≤ 60 s | {'yes' if r['whole_s'] <= 60 else '**no**'} |",
        f"| grouping of 190 category pairs vs scikit-learn k-NN refitted per pair, context and "
        f"fold (scaled from {r['grouping']['sampled_pairs']} pairs) | "
        f"{r['grouping']['ours_s']:.2f} s | {r['grouping']['sklearn_per_pair_s']:.1f} s | "
        f"{r['grouping']['sklearn_per_pair_s'] / r['grouping']['ours_s']:.0f}× | — | — |",
        f"| one fold of ordering by weight, 48 contexts, vs SVC(rbf) on explicit [x_j, x_i] rows "
        f"| {r['ordering_fold']['ours_s']:.2f} s | {r['ordering_fold']['explicit_svc_s']:.2f} s | "
        f"{r['ordering_fold']['explicit_svc_s'] / r['ordering_fold']['ours_s']:.1f}× | — | — |",
        "", "Accuracies reached in the same run: recognition "
        f"{100 * acc['recognition']:.1f}% (target ≥ 97%), category recognition of unseen "
        f"objects {100 * acc['categorisation']:.1f}% (≥ 89.1%), ordering by weight "
        f"{100 * acc['weight']:.1f}% (≥ 93.8%), by height {100 * acc['height']:.1f}% "
        f"(≥ 87.6%); {acc['grouping_perfect']} of 190 category pairs split perfectly.", "",
        "Steps (s): " + ", ".join(f"{k} {v:.2f}" for k, v in r["steps_s"].items()) + ".", ""]
    replace_section("CY101", lines)


if __name__ == "__main__":
    main()
