#!/usr/bin/env python3
"""Remote store benchmark: semrob's SPARQL endpoint backend against rdflib's SPARQLUpdateStore.

    python benchmarks/bench_remote_store.py [--requests 1000] [--triples 10000]

Starts a real ``oxigraph serve --union-default-graph`` on 127.0.0.1 and measures, in one run
and interleaved, the two Python clients of it that DESIGN.md names (semrob's
``SparqlEndpointStore``; rdflib's ``SPARQLUpdateStore``, "rdflib for remote clients"):

1. a SELECT (the classes below semrob:Food in semrob's ontology) and an ASK, one request each,
   on each client's kept-alive connection: medians and 99th percentiles;
2. writing ``--triples`` triples into a named graph in one call (semrob ``add``; rdflib
   ``addN``, which batches them into one request too) and reading them back by pattern
   (``quads``; rdflib ``triples``);
3. a whole knowledge base on the endpoint: loading KnowRob's ontology, building the taxonomy
   from it and saving tasks, against the embedded store doing the same, as a ratio.

It writes results/remote-store.json and the remote-store section of RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(HERE))

from results_md import replace_section  # noqa: E402

SELECT = "SELECT ?c WHERE { ?c rdfs:subClassOf* <http://semrob.org/ontology/semrob.owl#Food> }"
ASK = "ASK { <http://semrob.org/ontology/semrob.owl#Orange> ?p ?o }"
GRAPH = "http://example.org/bench"
RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"
RDFS = "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> "


def percentile(values: list[float], p: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(p / 100 * (len(ordered) - 1))))]


def timed(fn, n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def once(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    value = fn()
    return time.perf_counter() - t0, value


def start_oxigraph(location: Path) -> tuple[subprocess.Popen, int]:
    binary = shutil.which("oxigraph", path=str(Path(sys.executable).parent)) or \
        shutil.which("oxigraph")
    if binary is None:
        raise SystemExit("the oxigraph server is missing: pip install -e '.[test]'")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    process = subprocess.Popen([binary, "serve", "--location", str(location), "--bind",
                                f"127.0.0.1:{port}", "--union-default-graph"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    for _ in range(600):
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return process, port
        except OSError:
            time.sleep(0.05)
    raise SystemExit("oxigraph serve did not start")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=1000)
    parser.add_argument("--triples", type=int, default=10_000)
    args = parser.parse_args()
    n, m = args.requests, args.triples

    import pyoxigraph as ox
    from rdflib import Graph, URIRef
    from rdflib.plugins.stores.sparqlstore import SPARQLUpdateStore

    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.kb.sparql_store import SparqlEndpointStore
    from semrob.tasks.model import Step, Task
    from semrob.tasks.store import TaskStore

    knowrob = Path(os.environ.get("SEMROB_SHARED", REPO.parent / "shared")) / "knowrob" / \
        "knowrob.owl"
    work = Path(tempfile.mkdtemp(prefix="semrob-bench-remote-"))
    process, port = start_oxigraph(work / "oxigraph")
    query_url, update_url = f"http://127.0.0.1:{port}/query", f"http://127.0.0.1:{port}/update"
    load_start = os.getloadavg()[0]
    try:
        KnowledgeBase.connect(query_url, update_url).load_semrob_ontology()
        semrob = SparqlEndpointStore(query_url, update_url)
        rdflib_store = SPARQLUpdateStore(query_url, update_url)
        dataset = Graph(store=rdflib_store)
        # Both answer the same before anything is timed.
        ours = sorted(r[0].value for r in semrob.query(SELECT).rows)
        theirs = sorted(str(r[0]) for r in dataset.query(RDFS + SELECT))
        assert ours == theirs and ours, (len(ours), len(theirs))
        assert semrob.query(ASK).boolean is True and dataset.query(ASK).askAnswer is True
        select = {"semrob": [], "rdflib": []}
        ask = {"semrob": [], "rdflib": []}
        for _ in range(4):  # interleaved rounds: the machine's noise falls on both sides
            select["semrob"] += timed(lambda: semrob.query(SELECT).rows, n // 4)
            select["rdflib"] += timed(lambda: list(dataset.query(RDFS + SELECT)), n // 4)
            ask["semrob"] += timed(lambda: semrob.query(ASK).boolean, n // 4)
            ask["rdflib"] += timed(lambda: dataset.query(ASK).askAnswer, n // 4)

        # Writing m triples in one call, and reading them back by pattern.
        node = ox.NamedNode(GRAPH)
        writes = {"semrob": [], "rdflib": []}
        reads = {"semrob": [], "rdflib": []}
        context = Graph(store=rdflib_store, identifier=URIRef(GRAPH))
        for round_ in range(3):
            quads = [ox.Quad(ox.NamedNode(f"http://example.org/o{round_}_{i}"),
                             ox.NamedNode(RDF_TYPE), ox.NamedNode("http://example.org/Orange"),
                             node) for i in range(m)]
            t, _ = once(lambda: semrob.add(quads))
            writes["semrob"].append(t)
            t, got = once(lambda: list(semrob.quads(None, ox.NamedNode(RDF_TYPE), None, node)))
            reads["semrob"].append(t)
            assert len(got) == m, len(got)
            semrob.clear_graph(node)
            triples = [(URIRef(f"http://example.org/o{round_}_{i}"), URIRef(RDF_TYPE),
                        URIRef("http://example.org/Orange"), context) for i in range(m)]
            t, _ = once(lambda: rdflib_store.addN(triples))
            writes["rdflib"].append(t)
            t, got = once(lambda: list(context.triples((None, URIRef(RDF_TYPE), None))))
            reads["rdflib"].append(t)
            assert len(got) == m, len(got)
            semrob.clear_graph(node)

        # A knowledge base on the endpoint against one embedded: KnowRob's ontology.
        semrob.update("DROP ALL")
        remote_kb = KnowledgeBase.connect(query_url, update_url)
        local_kb = KnowledgeBase.in_memory()
        kb_rows = {}
        for name, kb in (("endpoint", remote_kb), ("embedded", local_kb)):
            load_s, _ = once(lambda: kb.load([knowrob]))
            taxonomy_s, taxonomy = once(lambda: kb.taxonomy)
            kb_rows[name] = {"load_s": load_s, "taxonomy_s": taxonomy_s,
                             "classes": len(kb.descendants("owl:Thing", include_self=True))}
            kb.load_semrob_ontology()
            tasks = TaskStore(kb)
            tasks.list()
            saves = []
            for i in range(200):
                task = Task(f"Take_{i}", (Step.of("Take", "right_hand",
                                                  object_in_hand="Orange"),))
                saves.append(once(lambda: tasks.save(task))[0])
            kb_rows[name]["task_save_ms"] = statistics.median(saves) * 1e3
        assert kb_rows["endpoint"]["classes"] == kb_rows["embedded"]["classes"]
        triples_knowrob = len(local_kb)
        semrob.close()
        rdflib_store.close()
    finally:
        process.terminate()
        process.wait(timeout=60)
        shutil.rmtree(work, ignore_errors=True)

    def stats(values):
        return {"median": statistics.median(values) * 1e3, "p99": percentile(values, 99) * 1e3}

    results = {
        "machine": platform.node(), "python": platform.python_version(),
        "load_average": [load_start, os.getloadavg()[0]], "requests": n, "triples": m,
        "select_rows": len(ours), "select_ms": {k: stats(v) for k, v in select.items()},
        "ask_ms": {k: stats(v) for k, v in ask.items()},
        "write_ms": {k: statistics.median(v) * 1e3 for k, v in writes.items()},
        "read_ms": {k: statistics.median(v) * 1e3 for k, v in reads.items()},
        "knowrob": {"triples": triples_knowrob, **kb_rows},
    }
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "remote-store.json").write_text(json.dumps(results, indent=2))
    s, a, w, r = results["select_ms"], results["ask_ms"], results["write_ms"], results["read_ms"]
    e, d = kb_rows["endpoint"], kb_rows["embedded"]

    def ratio(theirs: float, ours: float) -> str:
        return f"{theirs / ours:.2f}×"

    lines = [
        "## Remote store (`benchmarks/bench_remote_store.py`)", "",
        f"A real `oxigraph serve --union-default-graph` on 127.0.0.1, one run ({n} requests a "
        f"query, interleaved; {m:,} triples written and read three times, medians; load "
        f"average {load_start:.2f} at start). No issue sets a target here; semrob set itself "
        "one: no slower than rdflib's `SPARQLUpdateStore` (the remote client DESIGN.md names) "
        "on any row. Ratios are rdflib's time over semrob's.", "",
        "| measure | semrob `SparqlEndpointStore` | rdflib `SPARQLUpdateStore` | ratio |",
        "|---|---|---|---|",
        f"| SELECT, {len(ours)} rows, median | {s['semrob']['median']:.2f} ms | "
        f"{s['rdflib']['median']:.2f} ms | {ratio(s['rdflib']['median'], s['semrob']['median'])} |",
        f"| SELECT, 99th percentile | {s['semrob']['p99']:.2f} ms | {s['rdflib']['p99']:.2f} ms"
        f" | {ratio(s['rdflib']['p99'], s['semrob']['p99'])} |",
        f"| ASK, median | {a['semrob']['median']:.2f} ms | {a['rdflib']['median']:.2f} ms | "
        f"{ratio(a['rdflib']['median'], a['semrob']['median'])} |",
        f"| write {m:,} triples in one call (`add` / `addN`) | {w['semrob']:.0f} ms | "
        f"{w['rdflib']:.0f} ms | {ratio(w['rdflib'], w['semrob'])} |",
        f"| read them back by pattern (`quads` / `triples`) | {r['semrob']:.0f} ms | "
        f"{r['rdflib']:.0f} ms | {ratio(r['rdflib'], r['semrob'])} |",
        "",
        f"A knowledge base on the endpoint against one embedded in memory, on KnowRob's "
        f"ontology ({triples_knowrob:,} triples, {e['classes']:,} classes, the same on both):",
        "",
        "| step | on the endpoint | embedded | ratio |",
        "|---|---|---|---|",
        f"| load `knowrob.owl` | {e['load_s']:.2f} s | {d['load_s']:.2f} s | "
        f"{e['load_s'] / d['load_s']:.2f}× |",
        f"| build the taxonomy | {e['taxonomy_s']:.2f} s | {d['taxonomy_s']:.2f} s | "
        f"{e['taxonomy_s'] / d['taxonomy_s']:.2f}× |",
        f"| save a one-step task (semrob's ontology added), median of 200 | "
        f"{e['task_save_ms']:.2f} ms | {d['task_save_ms']:.2f} ms | "
        f"{e['task_save_ms'] / d['task_save_ms']:.2f}× |",
        "",
    ]
    replace_section("Remote store", lines)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
