#!/usr/bin/env python3
"""Task-store benchmark: 10^5 tasks on disk, against a KnowRob-style SWI-Prolog semweb store.

    python benchmarks/bench_tasks.py [--tasks 100000] [--saves 1000] [--resaves 500]

1. An on-disk knowledge base (temporary directory) with semrob's ontology and a few bound
   objects (orange_1, ...), then ``--tasks`` tasks of 1-6 steps (pick-and-place, cutting,
   pouring, ...). The first ``tasks - saves`` are bulk-filled: their quads from
   ``semrob.tasks.rdf.task_quads`` (version 1, ``saved_at`` set) through ``KnowledgeBase.add``
   in batches of 200,000 quads (timed apart as the fill). The knowledge base is closed and
   reopened, and the last ``--saves`` go through ``TaskStore.save`` one at a time.
2. Measured in one run: ``get`` by name (p50/p99 over ``--gets`` random names), re-saving an
   existing name (a new version), ``list()`` (median of 3), ``involving`` Fruit and Reach
   (median of 5, after a first call that builds the taxonomy), and saves once the taxonomy is
   in memory (each save then keeps it up to date in place).
3. The alternative, in a process of its own (as ``bench_activity.py`` runs its baseline): the
   same store's quads (exported as N-Quads) read with ``read_nquad/2`` and put in SWI-Prolog
   semweb's rdf_db by ``rdf_assert/4``, one per quad; get-by-name is
   ``rdf(T, rdfs:label, literal(Name))`` (the current version) and its steps through
   ``rdf/3``, one pyswip call per query (and, for reference, the same goal timed inside
   Prolog); ``list`` is one findall over the tasks; ``involving`` enumerates
   ``rdfs_subclass_of``/``rdfs_individual_of`` and looks the values up with ``rdf/3``.

Every answer is checked: gets against the tasks generated, list and involving against counts
computed in Python from the generated tasks and the taxonomy, the baseline against semrob.
Writes results/tasks.json and the task-store section of RESULTS.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from results_md import replace_section  # noqa: E402

S = "http://semrob.org/ontology/semrob.owl#"
FILL_BATCH = 200_000
SAVED_AT = "2026-01-01T00:00:00.000000+00:00"

# Bound objects (individuals typed in the asserted graph) that some roles name instead of a class.
INDIVIDUALS = {f"{kind.lower()}_{k}": kind for kind in ("Orange", "Apple", "Bread", "Knife", "Box")
               for k in range(1, 5)}
FOODS = ["Orange", "Apple", "Bread", "Banana", "Cheese", "Ham"]
THINGS = FOODS + ["Knife", "Box", "Cup", "Bowl", "Plate", "Something"]
PLACES = ["Box", "Plate", "Bowl", "Something", "Basket"]


# --- the tasks ----------------------------------------------------------------------------------
def _thing(rng: random.Random, pool: list[str]) -> str:
    """A class (most of the time) or, one time in ten, a bound individual of one."""
    if rng.random() < 0.1:
        return rng.choice(sorted(INDIVIDUALS))
    return rng.choice(pool)


def random_steps(rng: random.Random):
    """1-6 steps of a realistic kind: pick and place, cutting, pouring (cut short at random)."""
    from semrob.tasks.model import Step
    hand = rng.choice(["right_hand", "right_hand", "left_hand", None])
    kind = rng.random()
    if kind < 0.55:  # pick and place
        obj = _thing(rng, THINGS)
        steps = [Step.of("Reach", hand, acted_on=obj), Step.of("Take", hand, something=obj),
                 Step.of("PutSomethingSomewhere", hand, something=obj,
                         somewhere=_thing(rng, PLACES)),
                 Step.of("Release", hand, something=obj)]
    elif kind < 0.8:  # cutting with a knife
        food = _thing(rng, FOODS)
        steps = [Step.of("Reach", hand, acted_on="Knife"), Step.of("Take", hand, something="Knife"),
                 Step.of("Cut", hand, something="Knife", acted_on=food, tool="Knife"),
                 Step.of("Release", hand, something="Knife"),
                 Step.of("Reach", hand, acted_on=food), Step.of("Take", hand, something=food)]
    else:  # pouring
        vessel = rng.choice(["Cup", "Bottle", "Pitcher", "Something"])
        steps = [Step.of("Reach", hand, acted_on=vessel), Step.of("Take", hand, something=vessel),
                 Step.of("Pour", hand, something=vessel, target=rng.choice(["Bowl", "Cup", "Pan"])),
                 Step.of("PutSomethingSomewhere", hand, something=vessel,
                         somewhere=_thing(rng, PLACES)),
                 Step.of("Release", hand, something=vessel)]
    n = rng.randint(1, min(6, len(steps)))
    start = rng.randint(0, len(steps) - n)
    return steps[start:start + n]


def random_task(rng: random.Random, name: str):
    from semrob.tasks.model import Provenance, Task
    steps = random_steps(rng)
    if rng.random() < 0.3:  # learned from a demonstration: times on every step
        t = rng.uniform(0, 100)
        timed = []
        for s in steps:
            d = rng.uniform(0.5, 3.0)
            timed.append(dataclasses.replace(s, start=round(t, 3), end=round(t + d, 3)))
            t += d
        return Task.sequence(name, timed, provenance=Provenance(
            f"demo_{rng.randrange(500)}", timed[0].start, timed[-1].end, "c45-sandwich"))
    return Task.sequence(name, steps)


# --- measuring ----------------------------------------------------------------------------------
def pct(times: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(times), q))


def latency(times: list[float]) -> dict:
    """p50/p99/max in ms, and the ten slowest calls (their position in the run and ms)."""
    slow = sorted(range(len(times)), key=lambda i: -times[i])[:10]
    return {"n": len(times), "p50_ms": pct(times, 50) * 1e3, "p99_ms": pct(times, 99) * 1e3,
            "max_ms": max(times) * 1e3,
            "slowest": [[i, round(times[i] * 1e3, 2)] for i in slow]}


def timed(fn, repeats: int):
    """(median seconds, last answer) over ``repeats`` calls."""
    times, answer = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        answer = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), answer, times


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def expected_involving(current: dict, tax, cls: str, types: dict[str, str]) -> set[str]:
    """Names of the generated tasks involving ``cls``, computed here from the values."""
    classes = set(tax.descendants(cls, strict=False))
    found = set()
    for name, task in current.items():
        for step in task.steps:
            values = [step.activity] + [v for _, v in step.roles]
            if any(v in classes or types.get(v) in classes for v in values):
                found.add(name)
                break
    return found


def bench_semrob(args, work: Path) -> tuple[dict, dict]:
    import pyoxigraph as ox
    from semrob import vocab
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.kb.store import RdfSyntax
    from semrob.tasks.rdf import task_quads
    from semrob.tasks.store import TaskStore

    rng = random.Random(args.seed)
    out: dict = {"tasks": args.tasks, "bulk_tasks": args.tasks - args.saves}
    path = work / "kb"
    t0 = time.perf_counter()
    kb = KnowledgeBase.open(path, create=True)
    kb.load_semrob_ontology()
    asserted = ox.NamedNode(vocab.GRAPH_ASSERTED)
    kb.add([ox.Quad(ox.NamedNode(S + ind), ox.NamedNode(vocab.RDF_TYPE), ox.NamedNode(S + cls),
                    asserted) for ind, cls in INDIVIDUALS.items()])
    out["ontology_s"] = time.perf_counter() - t0

    current: dict = {}  # name -> the task as generated (steps), its current version
    names = [f"task_{i:06d}" for i in range(args.tasks)]
    bulk, fresh = names[:args.tasks - args.saves], names[args.tasks - args.saves:]
    gen_s = fill_s = 0.0
    quads: list = []
    n_quads = 0
    for k, name in enumerate(bulk):
        t0 = time.perf_counter()
        task = random_task(rng, name)
        current[name] = task
        quads.extend(task_quads(dataclasses.replace(task, version=1, saved_at=SAVED_AT)))
        gen_s += time.perf_counter() - t0
        if len(quads) >= FILL_BATCH or k == len(bulk) - 1:
            t0 = time.perf_counter()
            kb.add(quads)
            fill_s += time.perf_counter() - t0
            n_quads += len(quads)
            quads = []
        if k % 20_000 == 0:
            log(f"  filled {k:,} tasks")
    out.update(generate_s=gen_s, fill_s=fill_s, fill_quads=n_quads,
               fill_quads_per_s=n_quads / fill_s)
    t0 = time.perf_counter()
    kb.close()
    out["close_after_fill_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    kb = KnowledgeBase.open(path)
    out["reopen_s"] = time.perf_counter() - t0
    store = TaskStore(kb)
    log(f"  fill {fill_s:.1f} s for {n_quads:,} quads; saving {len(fresh):,} one at a time")

    # Saves of new names (taxonomy not in memory, as in a fresh `semrob task save` process).
    save_times = []
    for name in fresh:
        task = random_task(rng, name)
        t0 = time.perf_counter()
        saved = store.save(task)
        save_times.append(time.perf_counter() - t0)
        assert saved.version == 1
        current[name] = task
    # Re-saves: a new version of an existing name.
    versions = {n: 1 for n in names}
    resave_times = []
    for name in rng.sample(names, args.resaves):
        task = random_task(rng, name)
        t0 = time.perf_counter()
        saved = store.save(task)
        resave_times.append(time.perf_counter() - t0)
        versions[name] += 1
        assert saved.version == versions[name], (name, saved.version, versions[name])
        current[name] = task
    out["save"] = latency(save_times)
    out["resave"] = latency(resave_times)
    log(f"  save p50 {out['save']['p50_ms']:.2f} ms p99 {out['save']['p99_ms']:.2f} ms; "
        f"re-save p99 {out['resave']['p99_ms']:.2f} ms")

    # Get by name.
    get_names = [rng.choice(names) for _ in range(args.gets)]
    get_times, wrong = [], 0
    for name in get_names:
        t0 = time.perf_counter()
        task = store.get(name)
        get_times.append(time.perf_counter() - t0)
        want = current[name]
        if task.steps != want.steps or task.before != want.before or \
                task.version != versions[name] or task.provenance != want.provenance:
            wrong += 1
    out["get"] = {**latency(get_times), "wrong": wrong}
    log(f"  get p50 {out['get']['p50_ms']:.3f} ms p99 {out['get']['p99_ms']:.3f} ms "
        f"({wrong} wrong)")

    # List every task. The first call builds the task index (one pass over the store, then
    # cached on disk per generation and kept up to date by every write): timed apart.
    t0 = time.perf_counter()
    store.list()
    out["index_build_s"] = time.perf_counter() - t0
    log(f"  task index built in {out['index_build_s']:.1f} s")
    med, listed, times = timed(store.list, 3)
    want_steps = {n: len(t.steps) for n, t in current.items()}
    out["list"] = {"median_s": med, "runs_s": times, "rows": len(listed),
                   "wrong": sum(1 for r in listed if want_steps.get(r.name) != r.steps
                                or versions[r.name] != r.version) +
                   abs(len(listed) - len(current))}
    log(f"  list {med:.2f} s ({len(listed):,} rows)")

    # Involving, through subsumption (the first call builds the taxonomy).
    t0 = time.perf_counter()
    store.involving("semrob:Fruit")
    out["taxonomy_first_involving_s"] = time.perf_counter() - t0
    types = {S + ind: S + cls for ind, cls in INDIVIDUALS.items()}
    out["involving"], answers = {}, {}
    for cls in ("semrob:Fruit", "semrob:Reach"):
        med, found, times = timed(lambda: store.involving(cls), 5)
        want = expected_involving(current, kb.taxonomy, vocab.expand(cls), types)
        out["involving"][cls] = {"median_s": med, "runs_s": times, "tasks": len(found),
                                 "expected": len(want), "wrong": len(set(found) ^ want)}
        answers[cls] = found
        log(f"  involving {cls} {med * 1e3:.0f} ms ({len(found):,} tasks, "
            f"{len(set(found) ^ want)} wrong)")

    # Saves with the taxonomy in memory (kept up to date in place by every save).
    warm_times = []
    for k in range(args.warm_saves):
        name = f"warm_{k:05d}"
        task = random_task(rng, name)
        t0 = time.perf_counter()
        store.save(task)
        warm_times.append(time.perf_counter() - t0)
        current[name] = task
        versions[name] = 1
    out["save_taxonomy_loaded"] = latency(warm_times)
    out["store_quads"] = len(kb)
    # involving again, now that those saves have extended the taxonomy in place.
    for cls in answers:
        answers[cls] = store.involving(cls)
        want = expected_involving(current, kb.taxonomy, vocab.expand(cls), types)
        out["involving"][cls]["wrong_after_saves"] = len(set(answers[cls]) ^ want)
        out["involving"][cls]["tasks_after_saves"] = len(answers[cls])

    # The same store's quads for the baseline, and what it must answer.
    t0 = time.perf_counter()
    with open(work / "store.nq", "wb") as f:
        kb.export(f, RdfSyntax.NQUADS)
    out["export_s"] = time.perf_counter() - t0
    check = {"names": get_names, "steps": [len(current[n].steps) for n in get_names],
             "list_rows": len(current),
             "involving": answers}
    t0 = time.perf_counter()
    kb.close()
    out["close_s"] = time.perf_counter() - t0
    return out, check


# --- the KnowRob-style baseline ------------------------------------------------------------------
SEMWEB_PROGRAM = r"""
:- use_module(library(semweb/rdf_db)).
:- use_module(library(semweb/rdfs)).
:- use_module(library(semweb/rdf_ntriples)).

s(Local, IRI) :- atom_concat('http://semrob.org/ontology/semrob.owl#', Local, IRI).
label('http://www.w3.org/2000/01/rdf-schema#label').
type('http://www.w3.org/1999/02/22-rdf-syntax-ns#type').

%   The N-Quads file into rdf_db, one rdf_assert/4 per quad.
kr_fill(File, N) :-
    setup_call_cleanup(open(File, read, In, [encoding(utf8)]), kr_fill_(In, 0, N), close(In)).
kr_fill_(In, N0, N) :-
    read_nquad(In, Q),
    (   Q == end_of_file
    ->  N = N0
    ;   Q = quad(S0, P, O0, G), node(S0, S), node(O0, O),
        rdf_assert(S, P, O, G), N1 is N0 + 1, kr_fill_(In, N1, N)
    ).

node(node(Id), B) :- !, atom_concat('_:', Id, B).  % blank nodes (the ontology's restrictions)
node(T, T).

%   The current version of a task, by name: its triples and each step's triples.
kr_get(Name, T, Props, Steps) :-
    label(L), type(Ty), s('Task', TaskC), s(supersededBy, Sup), s(hasStep, HS),
    rdf(T, L, literal(Name)), rdf(T, Ty, TaskC), \+ rdf(T, Sup, _), !,
    findall(P-O, rdf(T, P, O), Props),
    findall(St-SP, (rdf(T, HS, St), findall(P2-O2, rdf(St, P2, O2), SP)), Steps).

%   The same goals timed inside Prolog (no pyswip), seconds per name.
kr_get_native(Names, Times, StepCounts) :-
    findall(Dt-NS, (member(N, Names), get_time(T0), kr_get(N, _, _, Steps), get_time(T1),
                    Dt is T1 - T0, length(Steps, NS)), Pairs),
    pairs_keys_values(Pairs, Times, StepCounts).

%   Every current task: name, version, number of steps, sorted by name.
kr_list(Rows) :-
    label(L), type(Ty), s('Task', TaskC), s(supersededBy, Sup), s(hasStep, HS),
    s(taskVersion, TV),
    findall(row(Name, V, NS),
            ( rdf(T, Ty, TaskC), \+ rdf(T, Sup, _), rdf(T, L, literal(Name)),
              rdf(T, TV, literal(type(_, V))), aggregate_all(count, rdf(T, HS, _), NS) ),
            Rows0),
    msort(Rows0, Rows).

kr_property(P) :- member(L, [stepActivity, roleObjectInHand, roleObjectActedOn, roleTarget,
                             roleTool]), s(L, P).

%   Names of current tasks with a step whose activity or role is of Class (subsumption).
kr_involving(Class, Names) :-
    label(L), s(supersededBy, Sup), s(hasStep, HS),
    findall(V, (rdfs_subclass_of(V, Class) ; rdfs_individual_of(V, Class)), Vs0),
    sort(Vs0, Vs),
    findall(Name, ( member(V, Vs), kr_property(P), rdf(St, P, V), rdf(T, HS, St),
                    \+ rdf(T, Sup, _), rdf(T, L, literal(Name)) ), Names0),
    sort(Names0, Names).
"""


def knowrob_baseline(work: Path) -> dict:
    """The semweb store: fill by rdf_assert/4, then get/list/involving through pyswip."""
    from pyswip import Prolog
    from semrob.prolog import terms
    check = json.loads((work / "check.json").read_text())
    program = work / "kr_tasks.pl"
    program.write_text(SEMWEB_PROGRAM)
    list(Prolog.query(terms.goal("consult", str(program))))
    t0 = time.perf_counter()
    n = list(Prolog.query(terms.goal("kr_fill", str(work / "store.nq"), terms.Var("N"))))[0]["N"]
    fill_s = time.perf_counter() - t0
    out = {"fill_s": fill_s, "fill_quads": n, "fill_quads_per_s": n / fill_s}
    print(f"  semweb fill {fill_s:.1f} s ({n:,} rdf_assert/4)", file=sys.stderr, flush=True)
    times, wrong = [], 0
    for name, steps in zip(check["names"], check["steps"]):
        g = terms.goal("kr_get", name, terms.Var("T"), terms.Var("Props"), terms.Var("Steps"))
        t0 = time.perf_counter()
        got = list(Prolog.query(g, maxresult=1))
        times.append(time.perf_counter() - t0)
        if not got or len(got[0]["Steps"]) != steps:
            wrong += 1
    out["get"] = {"n": len(times), "p50_ms": pct(times, 50) * 1e3,
                  "p99_ms": pct(times, 99) * 1e3, "wrong": wrong}
    native = list(Prolog.query(terms.goal("kr_get_native", check["names"], terms.Var("Ts"),
                                          terms.Var("Ns"))))[0]
    out["get_native"] = {"p50_ms": pct(native["Ts"], 50) * 1e3,
                         "p99_ms": pct(native["Ts"], 99) * 1e3,
                         "wrong": sum(a != b for a, b in zip(native["Ns"], check["steps"]))}
    med, rows, runs = timed(lambda: list(Prolog.query("kr_list(Rows)"))[0]["Rows"], 3)
    out["list"] = {"median_s": med, "runs_s": runs, "rows": len(rows),
                   "wrong": abs(len(rows) - check["list_rows"])}
    out["involving"] = {}
    for cls, want in check["involving"].items():
        iri = S + cls.split(":", 1)[1]
        g = terms.goal("kr_involving", iri, terms.Var("Names"))
        med, got, runs = timed(lambda: list(Prolog.query(g))[0]["Names"], 5)
        diff = sorted(set(got) ^ set(want))
        out["involving"][cls] = {"median_s": med, "runs_s": runs, "tasks": len(got),
                                 "differ": len(diff), "differ_sample": diff[:10]}
    out["vmhwm_mb"] = _vmhwm_mb()
    return out


def _vmhwm_mb() -> float | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return None


def run_baseline(work: Path, check: dict) -> dict:
    (work / "check.json").write_text(json.dumps(check))
    # A process of its own (as bench_activity.py): plain pyswip and semweb, no semrob engine.
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, __file__, "--baseline-worker", str(work)],
                         capture_output=True, text=True, timeout=3600)
    sys.stderr.write(out.stderr)
    if out.returncode != 0:
        raise RuntimeError(out.stderr)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["process_s"] = time.perf_counter() - t0
    return result


# --- report --------------------------------------------------------------------------------------
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", type=int, default=100_000)
    ap.add_argument("--saves", type=int, default=1_000, help="new tasks saved one at a time")
    ap.add_argument("--resaves", type=int, default=500, help="new versions of existing names")
    ap.add_argument("--warm-saves", type=int, default=300,
                    help="saves with the taxonomy in memory")
    ap.add_argument("--gets", type=int, default=2_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "tasks.json")
    ap.add_argument("--no-results-md", action="store_true")
    ap.add_argument("--baseline-worker", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.baseline_worker:
        print(json.dumps(knowrob_baseline(args.baseline_worker)))
        return
    load = os.getloadavg()[0]
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="semrob-bench-tasks-") as tmp:
        work = Path(tmp)
        ours, check = bench_semrob(args, work)
        base = run_baseline(work, check)
    import pyoxigraph
    result = {"when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
              "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                          "pyoxigraph": pyoxigraph.__version__,
                          "swipl": subprocess.run(["swipl", "--version"], capture_output=True,
                                                  text=True).stdout.strip(),
                          "load_start": load, "load_end": os.getloadavg()[0]},
              "whole_s": time.perf_counter() - started, "semrob": ours, "baseline": base}
    args.out.parent.mkdir(exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    lines = section(result)
    print("\n".join(lines))
    if not args.no_results_md:
        replace_section("Task store", lines)


def _ratio(alt: float, ours: float) -> str:
    r = alt / ours
    return f"{r:.1f}×" if r < 100 else f"{r:.0f}×"


def _met(ok: bool) -> str:
    return "yes" if ok else "**no**"


def section(r: dict) -> list[str]:
    o, b = r["semrob"], r["baseline"]
    n, m = o["tasks"], r["machine"]
    fruit, reach = o["involving"]["semrob:Fruit"], o["involving"]["semrob:Reach"]
    bf, br = b["involving"]["semrob:Fruit"], b["involving"]["semrob:Reach"]
    alt = "SWI semweb (rdf_db, one pyswip call per query)"
    rows = [
        f"| get by name, p99 over {o['get']['n']:,} random names (p50 {o['get']['p50_ms']:.2f} ms; "
        f"alternative p50 {b['get']['p50_ms']:.2f} ms) vs {alt}: `rdf(T, rdfs:label, "
        f"literal(Name))` + its steps by `rdf/3` | {o['get']['p99_ms']:.2f} ms | "
        f"{b['get']['p99_ms']:.2f} ms | {_ratio(b['get']['p99_ms'], o['get']['p99_ms'])} | "
        f"≤ 1 ms | {_met(o['get']['p99_ms'] <= 1)} |",
        f"| (the same get timed inside Prolog, no pyswip: p99; p50 "
        f"{b['get_native']['p50_ms']:.3f} ms) | {o['get']['p99_ms']:.2f} ms | "
        f"{b['get_native']['p99_ms']:.3f} ms | "
        f"{_ratio(b['get_native']['p99_ms'], o['get']['p99_ms'])} | — | — |",
        f"| list all {o['list']['rows']:,} tasks (median of 3) vs one `kr_list/1` findall "
        f"call ({b['list']['rows']:,} rows: its store holds the later saves too) | "
        f"{o['list']['median_s']:.2f} s | {b['list']['median_s']:.2f} s | "
        f"{_ratio(b['list']['median_s'], o['list']['median_s'])} | ≤ 1 s | "
        f"{_met(o['list']['median_s'] <= 1)} |",
        f"| involving semrob:Fruit through subsumption, median of 5 ({fruit['tasks']:,} tasks; "
        f"{fruit['tasks_after_saves']:,} after the later saves) vs `rdfs_subclass_of`/"
        f"`rdfs_individual_of` + `rdf/3` on the final store ({bf['tasks']:,} tasks) | "
        f"{fruit['median_s'] * 1e3:.0f} ms | {bf['median_s'] * 1e3:.0f} ms | "
        f"{_ratio(bf['median_s'], fruit['median_s'])} | ≤ 50 ms | "
        f"{_met(fruit['median_s'] <= 0.05)} |",
        f"| involving semrob:Reach, median of 5 ({reach['tasks']:,} tasks; "
        f"{reach['tasks_after_saves']:,} after the later saves; alternative {br['tasks']:,}) | "
        f"{reach['median_s'] * 1e3:.0f} ms | {br['median_s'] * 1e3:.0f} ms | "
        f"{_ratio(br['median_s'], reach['median_s'])} | ≤ 50 ms | "
        f"{_met(reach['median_s'] <= 0.05)} |",
        f"| save a new task, p99 over {o['save']['n']:,} saves (p50 {o['save']['p50_ms']:.2f} ms) "
        f"| {o['save']['p99_ms']:.2f} ms | — | — | ≤ 5 ms | "
        f"{_met(o['save']['p99_ms'] <= 5)} |",
        f"| re-save an existing name (a new version), p99 over {o['resave']['n']:,} (p50 "
        f"{o['resave']['p50_ms']:.2f} ms) | {o['resave']['p99_ms']:.2f} ms | — | — | "
        f"≤ 5 ms | {_met(o['resave']['p99_ms'] <= 5)} |",
        f"| save a new task with the taxonomy in memory, p99 over "
        f"{o['save_taxonomy_loaded']['n']:,} (p50 {o['save_taxonomy_loaded']['p50_ms']:.2f} ms) "
        f"| {o['save_taxonomy_loaded']['p99_ms']:.2f} ms | — | — | (≤ 5 ms) | "
        f"{_met(o['save_taxonomy_loaded']['p99_ms'] <= 5)} |",
        f"| fill: {o['bulk_tasks']:,} tasks' quads by `KnowledgeBase.add` in batches of "
        f"{FILL_BATCH:,} vs `read_nquad/2` + `rdf_assert/4` per quad | {o['fill_s']:.1f} s "
        f"({o['fill_quads_per_s'] / 1e3:.0f} k quads/s) | {b['fill_s']:.1f} s "
        f"({b['fill_quads_per_s'] / 1e3:.0f} k quads/s) | {_ratio(b['fill_s'], o['fill_s'])} | "
        f"— | — |",
    ]
    wrong = {"get": o["get"]["wrong"], "list": o["list"]["wrong"],
             "involving Fruit": fruit["wrong"], "involving Reach": reach["wrong"],
             "involving Fruit after the later saves": fruit["wrong_after_saves"],
             "involving Reach after the later saves": reach["wrong_after_saves"],
             "alternative get": b["get"]["wrong"], "alternative get (native)":
             b["get_native"]["wrong"], "alternative list": b["list"]["wrong"],
             "alternative involving Fruit (names differing from semrob's)": bf["differ"],
             "alternative involving Reach (names differing)": br["differ"]}
    return [
        "## Task store (`benchmarks/bench_tasks.py`)", "",
        f"Run {r['when']} on {m['cpus']} cores, Python {m['python']}, pyoxigraph "
        f"{m['pyoxigraph']}, {m['swipl']}; load average {m['load_start']:.2f} at start, "
        f"{m['load_end']:.2f} at end; whole run {r['whole_s'] / 60:.1f} min.", "",
        f"An on-disk knowledge base with semrob's ontology and {n:,} tasks of 1-6 steps "
        f"(pick and place, cutting, pouring; roles on classes such as semrob:Orange, "
        f"semrob:Knife, semrob:Something, one in ten on a bound individual), "
        f"{o['store_quads']:,} quads in all at the end. The first {o['bulk_tasks']:,} tasks were "
        f"filled in bulk (their `task_quads`, version 1); the knowledge base was then reopened "
        f"and the last {o['save']['n']:,} saved one at a time through `TaskStore.save`. The "
        f"alternative is a KnowRob-style store in the same run: the same quads in SWI-Prolog "
        f"semweb's rdf_db (`rdf_assert/4` per quad), queried through pyswip, one call per query. "
        f"Ratios are alternative ÷ semrob (>1× means semrob is faster).", "",
        "| measure | semrob | alternative | ratio | target | met |", "|---|---|---|---|---|---|",
        *rows, "",
        f"The first `list` call built the task index ({o['index_build_s']:.1f} s) and the "
        f"first `involving` call the taxonomy ({o['taxonomy_first_involving_s']:.1f} s), "
        f"neither in the medians: both are then cached on disk per knowledge-base generation "
        f"and kept up to date by every write, so a new process loads them. Reopening the filled knowledge base took "
        f"{o['reopen_s']:.2f} s. Wrong answers (0 = every answer checked was right): "
        + ", ".join(f"{k} {v}" for k, v in wrong.items()) + ". Raw figures in "
        "`benchmarks/results/tasks.json`.", ""]


if __name__ == "__main__":
    main()
