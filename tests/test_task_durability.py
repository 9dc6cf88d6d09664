"""Durability of the task store, tested for real: child processes saving tasks on an on-disk
knowledge base are killed with SIGKILL at random moments, and the store is checked after each
kill; a save that fails inside the store's write (a real I/O error, no mocks) changes nothing.

The issue's requirement: killing the process while tasks are being saved loses no task saved
before and leaves no half-saved task.
"""

from __future__ import annotations

import functools
import io
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from collections import defaultdict
from pathlib import Path

import pyoxigraph as ox
import pytest

from semrob import vocab
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.kb.store import RdfSyntax
from semrob.tasks.rdf import (STEP_CLASS, graph_version, superseded, task_from_quads, task_iri,
                              task_quads)
from semrob.tasks.store import TaskStore

REPO = Path(__file__).resolve().parents[1]
ROUNDS = 24
SEED = 20261216

# What every task saved here holds is a function of (name, version, number of steps), so the
# parent can rebuild what the child saved from the child's "saved NAME VERSION NSTEPS" lines.
# The same source runs in the child (as text) and here (exec'd below).
TASK_FOR = textwrap.dedent('''
    import random as _random
    from semrob.tasks.model import Provenance as _Provenance, Step as _Step, Task as _Task

    _ACTIVITIES = ["Reach", "Take", "PutSomethingSomewhere", "Release", "Cut", "Pour"]
    _THINGS = ["Orange", "Apple", "Bread", "Knife", "Box", "Something", "Cup", "Banana"]

    def task_for(name, version, n):
        rng = _random.Random(f"{name}/{version}/{n}")
        steps = []
        for _ in range(n):
            roles = {"something": rng.choice(_THINGS)}
            if rng.random() < 0.5:
                roles["acted_on"] = rng.choice(_THINGS)
            if rng.random() < 0.2:
                roles["target"] = rng.choice(["Box", "Something"])
            steps.append(_Step.of(rng.choice(_ACTIVITIES),
                                  rng.choice(["left_hand", "right_hand", None]), **roles))
        provenance = _Provenance()
        if rng.random() < 0.3:
            provenance = _Provenance(f"demo_{rng.randrange(50)}", 1.5, 2.5 + n, "c45-sandwich")
        together = ((0, 1),) if n >= 2 and rng.random() < 0.2 else ()
        return _Task.sequence(name, steps, together=together, provenance=provenance)
''')
_namespace: dict = {}
exec(TASK_FOR, _namespace)
task_for = functools.lru_cache(maxsize=None)(_namespace["task_for"])  # tasks are immutable

# The child: open the knowledge base, then save tasks (new names and new versions of existing
# ones) as fast as it can, saying what it is about to save and, once save() returned, what it
# saved. It runs until killed.
CHILD = TASK_FOR + textwrap.dedent('''
    import sys
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.tasks.store import TaskStore

    path, seed, prefix = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    kb = KnowledgeBase.open(path)
    store = TaskStore(kb)
    versions = {t.name: t.version for t in store.list()}
    rng = _random.Random(seed)
    print("ready", flush=True)
    k = 0
    while True:
        if not versions or rng.random() < 0.35:
            name, k = f"{prefix}_{k}", k + 1
        else:
            name = rng.choice(sorted(versions))
        version, n = versions.get(name, 0) + 1, rng.randint(1, 6)
        print(f"saving {name} {version} {n}", flush=True)
        saved = store.save(task_for(name, version, n))
        if saved.version != version:
            sys.exit(f"saved version {saved.version}, expected {version}")
        versions[name] = version
        print(f"saved {name} {version} {n}", flush=True)
''')


def child_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def same_task(got, want) -> bool:
    return (got.name, got.steps, got.before, got.together, got.provenance) == \
        (want.name, want.steps, want.before, want.together, want.provenance)


def task_graphs(kb: KnowledgeBase) -> dict[str, list[ox.Quad]]:
    """Every graph under graph:task/, with its quads."""
    graphs: dict[str, list[ox.Quad]] = defaultdict(list)
    for q in kb.store.quads(None, None, None, None):
        g = q.graph_name
        if isinstance(g, ox.NamedNode) and g.value.startswith(vocab.GRAPH_TASK):
            graphs[g.value].append(q)
    return graphs


def check_store(path: Path, saved: dict[str, int], inflight: tuple[str, int, int] | None,
                steps_of: dict[tuple[str, int], int], load: set[str] | None = None) -> bool:
    """Check the store against what the children reported; True when the in-flight save landed.

    ``saved``: name → highest version reported saved; ``steps_of``: (name, version) → steps.
    Every graph is parsed and compared with what was saved into it; ``get`` loads every
    version of the tasks named in ``load`` (of every listed task when ``load`` is None).
    """
    kb = KnowledgeBase.open(path)  # KnowledgeBaseLockedError here: the kill kept the lock
    try:
        store = TaskStore(kb)
        # 1. No graph is partial: each parses, and re-serialising the parsed task gives back
        #    exactly the graph's quads (plus, in a superseded version, its one supersededBy).
        versions: dict[str, set[int]] = defaultdict(set)
        parsed = {}
        graphs = task_graphs(kb)
        for graph, quads in graphs.items():
            task = task_from_quads(quads)
            n_steps = len({q.subject.value for q in quads
                           if q.predicate.value == vocab.RDF_TYPE and q.object == STEP_CLASS})
            assert n_steps == len(task.steps), graph
            assert graph_version(graph) == (task.name, task.version), graph
            versions[task.name].add(task.version)
            parsed[task.name, task.version] = task
        current = {name: max(vs) for name, vs in versions.items()}
        for (name, version), task in parsed.items():
            expected = set(task_quads(task))
            if version < current[name]:
                expected.add(superseded(name, version, version + 1))
            quads = graphs[f"{vocab.task_graph(name)}/v{version}"]
            assert set(quads) == expected, f"{name} v{version}: partial or mixed graph"
            assert len(quads) == len(expected), f"{name} v{version}: duplicate quads"
        # 2. The save under way when the child was killed is wholly there or wholly absent.
        landed = False
        if inflight is not None:
            name, version, n = inflight
            if current.get(name) == version:
                landed = True
            else:
                assert current.get(name, 0) == version - 1, (inflight, current.get(name))
        want = dict(saved)
        if landed:
            want[inflight[0]] = inflight[1]
            steps_of = {**steps_of, inflight[:2]: inflight[2]}
        # 3. Nothing saved before is lost, nothing else is there, and every version loads.
        assert current == want
        for name, version in want.items():
            assert versions[name] == set(range(1, version + 1)), name
        listed = store.list()
        assert [(t.name, t.version) for t in listed] == sorted(want.items())
        for (name, version), task in parsed.items():  # every version saved, as it was saved
            assert same_task(task, task_for(name, version, steps_of[name, version])), \
                (name, version)
        for summary in listed:
            assert summary.steps == steps_of[summary.name, summary.version]
            if load is not None and summary.name not in load:
                continue
            for v in range(1, summary.version + 1):
                got = store.get(summary.name, version=v)
                assert got.version == v
                assert same_task(got, task_for(summary.name, v, steps_of[summary.name, v])), \
                    (summary.name, v)
        # 4. Derived data (the taxonomy, cached on disk under a generation) is not stale.
        for cls, test in (("semrob:Reach", lambda t: any(
                s.activity == vocab.SEMROB + "Reach" for s in t.steps)),
                          ("semrob:Fruit", lambda t: any(
                              v in {vocab.SEMROB + "Orange", vocab.SEMROB + "Apple",
                                    vocab.SEMROB + "Banana"}
                              for s in t.steps for _, v in s.roles))):
            expected_names = sorted(name for name, v in want.items()
                                    if test(task_for(name, v, steps_of[name, v])))
            assert store.involving(cls) == expected_names, cls
        assert sorted(kb.instances("semrob:Task")) == sorted(
            task_iri(name, v) for name, version in want.items() for v in range(1, version + 1))
        return landed
    finally:
        kb.close()


@pytest.mark.slow
def test_sigkill_while_saving_loses_nothing_and_leaves_nothing_half_saved(tmp_path):
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.load_semrob_ontology()
    rng, pick = random.Random(SEED), random.Random(SEED + 1)  # kill delays; tasks to load
    saved: dict[str, int] = {}
    steps_of: dict[tuple[str, int], int] = {}
    stats = {"kills": 0, "before_ready": 0, "inflight": 0, "landed": 0, "saves": 0}
    started = time.monotonic()
    for round_ in range(ROUNDS):
        early = round_ % 6 == 5  # some kills during start-up and opening, not only saves
        delay = rng.uniform(0.05, 0.9) if early else rng.uniform(0.01, 0.5)
        stderr = tmp_path / f"child{round_}.err"
        with open(stderr, "wb") as err:
            proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path),
                                     str(rng.randrange(1 << 30)), f"r{round_}"],
                                    stdout=subprocess.PIPE, stderr=err, cwd=REPO,
                                    env=child_env(), text=True)
            try:
                if not early:
                    first = proc.stdout.readline()
                    assert first == "ready\n", (first, stderr.read_text())
                time.sleep(delay)
                proc.send_signal(signal.SIGKILL)
                rest = proc.stdout.read()
                proc.wait(timeout=30)
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
        assert proc.returncode == -signal.SIGKILL, \
            f"round {round_}: the child ended by itself ({proc.returncode}): {stderr.read_text()}"
        stats["kills"] += 1
        lines = ([] if early else ["ready"]) + rest.splitlines()
        if early and "ready" not in lines:
            stats["before_ready"] += 1
        inflight = None
        for line in lines:
            words = line.split()
            if not words or words[0] == "ready":
                continue
            assert words[0] in ("saving", "saved") and len(words) == 4, line
            name, version, n = words[1], int(words[2]), int(words[3])
            if words[0] == "saving":
                inflight = (name, version, n)
            else:
                assert inflight == (name, version, n), line
                inflight = None
                saved[name] = version
                steps_of[name, version] = n
                stats["saves"] += 1
        # get() every version of the tasks this round touched and of a sample of the others
        # (all of them in the last round); the graph-by-graph check covers every version.
        touched = {line.split()[1] for line in lines if line.startswith("sav")}
        load = None if round_ == ROUNDS - 1 else \
            touched | set(pick.sample(sorted(saved), min(25, len(saved))))
        landed = check_store(path, saved, inflight, steps_of, load)
        if inflight is not None:
            stats["inflight"] += 1
            if landed:
                stats["landed"] += 1
                saved[inflight[0]] = inflight[1]
                steps_of[inflight[:2]] = inflight[2]
    elapsed = time.monotonic() - started
    print(f"\n{stats} in {elapsed:.1f} s; {len(saved)} tasks, "
          f"{sum(saved.values())} versions at the end")
    assert stats["kills"] >= 20 and stats["saves"] > 0
    assert stats["inflight"] > 0, "no kill landed while a save was under way"


# --- a save that fails inside the store's write --------------------------------------------------
# The failure is real: the child lowers its own RLIMIT_FSIZE (SIGXFSZ ignored), so RocksDB's
# write-ahead-log append fails with EFBIG part-way through, as on a full disk. The generation
# file (a few bytes) is still writable, so the failure happens in the store commit itself.
FAILING = TASK_FOR + textwrap.dedent('''
    import io, json, resource, signal, sys
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.kb.store import RdfSyntax
    from semrob.tasks.store import TaskStore

    path, limit, name, version = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
    kb = KnowledgeBase.open(path)
    store = TaskStore(kb)
    def dump():
        out = io.BytesIO()
        kb.export(out, RdfSyntax.NQUADS)
        return out.getvalue()
    before = dump()
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
    try:
        store.save(task_for(name, version, 6))
        error = None
    except Exception as exc:
        error = f"{type(exc).__name__}: {exc}"
    resource.setrlimit(resource.RLIMIT_FSIZE, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    same = dump() == before
    kb.close()
    print(json.dumps({"error": error, "same_in_process": same}), flush=True)
''')


def export_nquads(path: Path) -> bytes:
    with KnowledgeBase.open(path) as kb:
        out = io.BytesIO()
        kb.export(out, RdfSyntax.NQUADS)
        return out.getvalue()


@pytest.mark.parametrize("limit", [64, 2048])  # 64: almost nothing of the WAL record written
def test_save_failing_in_the_store_write_leaves_the_store_byte_identical(tmp_path, limit):
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.load_semrob_ontology()
        store = TaskStore(kb)
        for i in range(5):
            store.save(task_for(f"t{i}", 1, i + 1))
        store.save(task_for("t0", 2, 3))
    before = export_nquads(path)
    for name, version in (("t0", 3), ("new_task", 1)):  # a new version, and a new name
        out = subprocess.run([sys.executable, "-c", FAILING, str(path), str(limit), name,
                              str(version)], capture_output=True, text=True, cwd=REPO,
                             env=child_env(), timeout=120)
        assert out.returncode == 0, out.stderr
        report = json.loads(out.stdout.strip().splitlines()[-1])
        assert report["error"] is not None, "the save did not fail: the test proves nothing"
        assert "File too large" in report["error"], report["error"]  # failed in the write
        assert report["same_in_process"], report
        assert export_nquads(path) == before, f"store changed by a failed save of {name}"
    # and the store still works: the same saves go through once the limit is gone
    with KnowledgeBase.open(path) as kb:
        store = TaskStore(kb)
        assert store.save(task_for("t0", 3, 6)).version == 3
        assert store.save(task_for("new_task", 1, 6)).version == 1
        assert [t.name for t in store.list()] == ["new_task", "t0", "t1", "t2", "t3", "t4"]


def test_save_rejected_before_writing_leaves_the_store_byte_identical(tmp_path):
    """A step whose activity is not an IRI (Step() itself does not check) fails in save."""
    from semrob.tasks.model import Step, Task
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.load_semrob_ontology()
        TaskStore(kb).save(task_for("t0", 1, 2))
    before = export_nquads(path)
    with KnowledgeBase.open(path) as kb:
        store = TaskStore(kb)
        for task in (Task.sequence("t0", [Step("not an IRI")]),
                     Task.sequence("t1", [Step.of("Take"), Step("http://x/ y")])):
            with pytest.raises(Exception):
                store.save(task)
    assert export_nquads(path) == before
