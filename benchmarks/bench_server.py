#!/usr/bin/env python3
"""Server benchmark: what the HTTP interface costs over the Python API it calls.

    python benchmarks/bench_server.py [--requests 2000]

Starts ``semrob serve --read-only --port 0`` on a fresh knowledge base holding semrob's
ontology, opens the same knowledge base read-only in this process beside it, and measures in
one run, interleaved:

1. a SPARQL SELECT (the subclasses of semrob:Food, JSON results) over HTTP on one keep-alive
   connection, against the same query through ``KnowledgeBase.query_serialized``;
2. a JSON Prolog session (query, next_solution until there are no more, finish) for
   ``subclass_of(C, semrob:'Food')``, against ``KnowledgeBase.ask`` of the same goal;
3. the SELECT from 4 client threads at once, against one thread (requests per second).

Latencies are medians and 99th percentiles of the single requests; the ratios are HTTP over
in-process. It writes results/server.json and the server section of RESULTS.md.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(HERE))

from results_md import replace_section  # noqa: E402

QUERY = ("SELECT ?c WHERE { ?c rdfs:subClassOf* semrob:Food }")
GOAL = "subclass_of(C, semrob:'Food')"


def percentile(values: list[float], p: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(p / 100 * (len(ordered) - 1))))]


class Client:
    """One keep-alive connection to the server."""

    def __init__(self, url: str) -> None:
        netloc = urllib.parse.urlsplit(url).netloc
        self.host, port = netloc.split(":")
        self.connection = http.client.HTTPConnection(self.host, int(port), timeout=60)

    def get(self, path: str, accept: str) -> bytes:
        self.connection.request("GET", path, headers={"Accept": accept})
        response = self.connection.getresponse()
        body = response.read()
        assert response.status == 200, body
        return body

    def post_json(self, path: str, value: dict) -> dict:
        self.connection.request("POST", path, body=json.dumps(value).encode(),
                                headers={"Content-Type": "application/json"})
        response = self.connection.getresponse()
        body = response.read()
        assert response.status == 200, body
        return json.loads(body)


def sparql_http(client: Client) -> bytes:
    return client.get("/sparql?" + urllib.parse.urlencode({"query": QUERY}),
                      "application/sparql-results+json")


def prolog_http(client: Client, n: int) -> int:
    query_id = f"bench-{n}"
    assert client.post_json("/prolog/query", {"id": query_id, "query": GOAL})["ok"]
    found = 0
    while client.post_json("/prolog/next_solution", {"id": query_id})["status"] == 3:
        found += 1
    client.post_json("/prolog/finish", {"id": query_id})
    return found


def timed(fn, n: int) -> list[float]:
    out = []
    for i in range(n):
        t0 = time.perf_counter()
        fn(i)
        out.append(time.perf_counter() - t0)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=2000)
    args = parser.parse_args()
    n = args.requests

    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.kb.store import ResultFormat
    work = Path(tempfile.mkdtemp(prefix="semrob-bench-server-"))
    path = work / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.load_semrob_ontology()
    exe = Path(sys.executable).with_name("semrob")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    server = subprocess.Popen([str(exe), "--kb", str(path), "serve", "--read-only", "--port",
                               "0"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                              text=True, env=env)
    url = server.stdout.readline().strip()
    load_start = os.getloadavg()[0]
    try:
        kb = KnowledgeBase.open(path, read_only=True)
        client = Client(url)
        # Both answer the same, and both are warm before anything is timed.
        direct = json.loads(kb.query_serialized(QUERY, ResultFormat.JSON))
        assert json.loads(sparql_http(client))["results"] == direct["results"]
        expected = len(kb.ask(GOAL, limit=10_000).solutions)
        assert prolog_http(client, -1) == expected
        sparql = {"http": [], "api": []}
        prolog = {"http": [], "api": []}
        for _ in range(4):  # interleaved rounds: the machine's noise falls on both sides
            sparql["http"] += timed(lambda i: sparql_http(client), n // 4)
            sparql["api"] += timed(lambda i: kb.query_serialized(QUERY, ResultFormat.JSON),
                                   n // 4)
            prolog["http"] += timed(lambda i: prolog_http(client, i), n // 20)
            prolog["api"] += timed(lambda i: kb.ask(GOAL, limit=10_000), n // 20)
        one = _throughput(url, 1, n)
        four = _throughput(url, 4, n)
        kb.close()
    finally:
        server.terminate()
        code = server.wait(timeout=60)
    results = {
        "machine": platform.node(), "python": platform.python_version(),
        "load_average": [load_start, os.getloadavg()[0]], "requests": n,
        "solutions": expected, "rows": len(direct["results"]["bindings"]),
        "sparql_ms": {k: {"median": statistics.median(v) * 1e3,
                          "p99": percentile(v, 99) * 1e3} for k, v in sparql.items()},
        "prolog_ms": {k: {"median": statistics.median(v) * 1e3,
                          "p99": percentile(v, 99) * 1e3} for k, v in prolog.items()},
        "throughput_per_s": {"1 client": one, "4 clients": four},
        "server_exit": code,
    }
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "server.json").write_text(json.dumps(results, indent=2))
    s, p = results["sparql_ms"], results["prolog_ms"]
    lines = [
        "## Server (`benchmarks/bench_server.py`)", "",
        f"`semrob serve --read-only` on semrob's ontology, one run ({n} SPARQL requests, "
        f"{n // 5} Prolog sessions, interleaved with the same calls in process; load average "
        f"{load_start:.2f} at start). No target is set for the server: the figures say what "
        "HTTP adds to the Python API it calls.", "",
        "| measure | over HTTP | in process | ratio |",
        "|---|---|---|---|",
        f"| SPARQL SELECT, {results['rows']} rows as JSON, median | {s['http']['median']:.2f} ms"
        f" | {s['api']['median']:.2f} ms | {s['http']['median'] / s['api']['median']:.2f}× |",
        f"| SPARQL SELECT, 99th percentile | {s['http']['p99']:.2f} ms | {s['api']['p99']:.2f} ms"
        f" | {s['http']['p99'] / s['api']['p99']:.2f}× |",
        f"| JSON Prolog session, {expected} solutions (query, next_solution × {expected + 1}, "
        f"finish), median | {p['http']['median']:.2f} ms | {p['api']['median']:.2f} ms "
        f"(`kb.ask`) | {p['http']['median'] / p['api']['median']:.2f}× |",
        f"| SPARQL SELECT throughput, 1 client / 4 clients | {one:.0f} / {four:.0f} requests/s"
        f" | | {four / one:.2f}× |",
        "",
    ]
    replace_section("Server", lines)
    print("\n".join(lines))
    return 0


def _throughput(url: str, clients: int, n: int) -> float:
    """Requests per second of the SELECT from ``clients`` threads, ``n`` requests in all."""
    each = n // clients
    barrier = threading.Barrier(clients + 1)

    def run() -> None:
        client = Client(url)
        sparql_http(client)
        barrier.wait()
        for _ in range(each):
            sparql_http(client)

    threads = [threading.Thread(target=run) for _ in range(clients)]
    for t in threads:
        t.start()
    barrier.wait()
    t0 = time.perf_counter()
    for t in threads:
        t.join()
    return each * clients / (time.perf_counter() - t0)


if __name__ == "__main__":
    sys.exit(main())
