"""The HTTP server, started as `semrob serve` on 127.0.0.1: the SPARQL 1.1 Protocol (spoken by
SPARQLWrapper and rdflib's SPARQLStore), the JSON Prolog services, the tasks and the web page
in a real headless Chromium."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

from semrob import vocab

S = vocab.SEMROB


class Served:
    """A `semrob serve` process and its URL."""

    def __init__(self, kb: Path, *options: str) -> None:
        exe = Path(sys.executable).with_name("semrob")
        env = {k: v for k, v in os.environ.items() if k != "SEMROB_KB"}
        self.process = subprocess.Popen([str(exe), "--kb", str(kb), "serve", "--port", "0",
                                         *options], stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True, env=env)
        self.url = self.process.stdout.readline().strip()
        if not self.url.startswith("http://127.0.0.1:"):
            self.process.kill()
            raise AssertionError(f"no URL from semrob serve: {self.process.stderr.read()}")

    def stop(self) -> int:
        """Stop it as a service manager does; its exit code, once its log is checked."""
        self.process.send_signal(signal.SIGTERM)
        code = self.process.wait(timeout=30)
        # SWI-Prolog, stopped with a thread still attached, warns and leaks at exit.
        log = self.process.stderr.read()
        assert "WARNING" not in log, log
        return code


def request(url: str, *, data: bytes | None = None, headers: dict | None = None,
            method: str | None = None) -> tuple[int, dict, bytes]:
    req = urllib.request.Request(url, data=data, headers=headers or {}, method=method)
    try:
        with urllib.request.urlopen(req, timeout=60) as response:
            return response.status, dict(response.headers), response.read()
    except urllib.error.HTTPError as exc:
        return exc.code, dict(exc.headers), exc.read()


def raw(url: str, data: bytes) -> bytes:
    """What the server sends back on one connection for the bytes ``data``, to its close."""
    import socket
    host, port = urllib.parse.urlsplit(url).netloc.split(":")
    with socket.create_connection((host, int(port)), timeout=30) as connection:
        connection.sendall(data)
        answer = b""
        while chunk := connection.recv(65536):
            answer += chunk
    return answer


def post_json(url: str, value: dict) -> dict:
    status, _, body = request(url, data=json.dumps(value).encode(),
                              headers={"Content-Type": "application/json"})
    assert status == 200, body
    return json.loads(body)


@pytest.fixture(scope="module")
def kb_path(tmp_path_factory):
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.tasks.model import Step, Task
    from semrob.tasks.store import TaskStore
    path = tmp_path_factory.mktemp("server") / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.load_semrob_ontology()
        TaskStore(kb).save(Task("Pack_Orange", (
            Step.of("Take", "right_hand", object_in_hand="Orange"),
            Step.of("PutSomethingSomewhere", "right_hand", object_in_hand="Orange",
                    target="Box")), before=((0, 1),)))
    return path


@pytest.fixture(scope="module")
def server(kb_path):
    served = Served(kb_path)
    yield served
    assert served.stop() == 0


FRUIT = "SELECT ?c WHERE { ?c rdfs:subClassOf semrob:Fruit } ORDER BY ?c"


def test_queries_come_by_get_form_or_body_in_the_format_asked(server):
    sparql = f"{server.url}/sparql"
    status, headers, body = request(sparql + "?" + urllib.parse.urlencode({"query": FRUIT}),
                                    headers={"Accept": "application/sparql-results+json"})
    assert status == 200 and headers["Content-Type"].startswith(
        "application/sparql-results+json")
    got = [b["c"]["value"] for b in json.loads(body)["results"]["bindings"]]
    assert S + "Orange" in got and S + "Apple" in got
    for data, kind in ((urllib.parse.urlencode({"query": FRUIT}).encode(),
                        "application/x-www-form-urlencoded"),
                       (FRUIT.encode(), "application/sparql-query")):
        status, headers, body = request(sparql, data=data, headers={
            "Content-Type": kind, "Accept": "text/csv"})
        assert status == 200 and headers["Content-Type"].startswith("text/csv")
        assert body.decode().splitlines()[1:] == got
    # The Accept header's preference decides, q-values and wildcards included.
    for accept, media in (("text/tab-separated-values;q=0.5, application/sparql-results+xml",
                           "application/sparql-results+xml"),
                          ("*/*", "application/sparql-results+json"),
                          ("text/*", "text/csv")):
        status, headers, _ = request(sparql + "?" + urllib.parse.urlencode({"query": FRUIT}),
                                     headers={"Accept": accept})
        assert (status, headers["Content-Type"].split(";")[0]) == (200, media), accept
    construct = "CONSTRUCT { ?c a owl:Class } WHERE { ?c rdfs:subClassOf semrob:Fruit }"
    status, headers, body = request(sparql + "?" + urllib.parse.urlencode(
        {"query": construct}), headers={"Accept": "application/n-triples"})
    assert status == 200 and headers["Content-Type"].startswith("application/n-triples")
    assert f"<{S}Orange> <{vocab.RDF_TYPE}> <{vocab.OWL_CLASS}> ." in body.decode()


def test_the_dataset_is_named_by_default_and_named_graph_uris(server):
    query = urllib.parse.urlencode({"query": "ASK { ?s a owl:Class }",
                                    "default-graph-uri": vocab.GRAPH + "no-such-graph"})
    status, _, body = request(f"{server.url}/sparql?{query}",
                              headers={"Accept": "application/json"})
    assert status == 200 and json.loads(body)["boolean"] is False
    query = urllib.parse.urlencode({"query": "ASK { ?s a owl:Class }",
                                    "default-graph-uri": vocab.GRAPH_ASSERTED})
    assert json.loads(request(f"{server.url}/sparql?{query}")[2])["boolean"] is True


@pytest.mark.parametrize("how, status, says", [
    (dict(path="/sparql?query=SELECT%20%3Fx%20WHERE%20%7B"), 400, "syntax error"),
    (dict(path="/sparql"), 400, "give one query or one update"),
    (dict(path="/sparql?update=DROP%20ALL"), 405, "an update comes by POST"),
    (dict(path="/sparql?query=ASK%7B%7D", headers={"Accept": "image/png"}), 406,
     "no answer format for Accept: image/png"),
    (dict(path="/sparql", data=b"ASK {}", headers={"Content-Type": "text/plain"}), 415,
     "not text/plain"),
    (dict(path="/sparql?query=ASK%7B%7D&query=ASK%7B%7D"), 400, "query is given 2 times"),
    (dict(path="/nowhere"), 404, "no such resource"),
    (dict(path="/tasks/No_Such_Task"), 404, "No_Such_Task"),
    (dict(path="/prolog/query", data=b"{", headers={"Content-Type": "application/json"}),
     400, "not JSON"),
    (dict(path="/prolog/next_solution", data=b'{"id": [1]}',
          headers={"Content-Type": "application/json"}), 400, "id must be text, not list"),
    # What a page elsewhere could send: refused (a form's POST, a simple-request Prolog call).
    (dict(path="/sparql", data=b"update=DROP%20ALL", headers={
        "Content-Type": "application/x-www-form-urlencoded", "Origin": "http://evil.example"}),
     403, "requests from http://evil.example are refused"),
    (dict(path="/tasks", headers={"Host": "rebound.example:80"}), 403, "not Host: rebound"),
    (dict(path="/tasks", headers={"Sec-Fetch-Site": "cross-site"}), 403, "cross-site"),
    (dict(path="/prolog/query", data=b'{"id": "x", "query": "true"}',
          headers={"Content-Type": "text/plain"}), 415, "application/json body, not text/plain"),
    (dict(path="/sparql", data=b"LOAD <http://127.0.0.1:1/x.nt>",
          headers={"Content-Type": "application/sparql-update"}), 403, "LOAD would fetch"),
    (dict(path="/sparql?using-graph-uri=http%3A%2F%2Fg", data=b"DROP SILENT GRAPH <http://g>",
          headers={"Content-Type": "application/sparql-update"}), 400, "no using-graph-uri"),
])
def test_a_bad_request_gets_its_status_and_one_line_naming_what_is_wrong(server, how, status,
                                                                          says):
    got, headers, body = request(server.url + how["path"], data=how.get("data"),
                                 headers=how.get("headers"))
    assert got == status
    assert headers["Content-Type"].startswith("text/plain")
    assert says in body.decode() and body.decode().count("\n") == 1
    assert headers["Connection"] == "close"


@pytest.mark.parametrize("method", ["PUT", "DELETE", "PATCH"])
def test_a_method_a_resource_does_not_take_is_refused_in_one_line_with_what_it_allows(
        server, method):
    for path, allow, use in (("/sparql", "GET, HEAD, POST", "GET, HEAD or POST"),
                             ("/tasks", "GET, HEAD", "GET or HEAD"),
                             ("/prolog/query", "POST", "POST")):
        status, headers, body = request(server.url + path, data=b"", method=method)
        assert (status, headers["Allow"]) == (405, allow), path
        assert headers["Content-Type"].startswith("text/plain")
        assert body.decode() == f"{path}: {method} is not allowed here; use {use}\n"
    # OPTIONS says what each resource allows, and nothing more.
    status, headers, body = request(server.url + "/sparql", method="OPTIONS")
    assert (status, headers["Allow"], body) == (204, "GET, HEAD, POST", b"")
    assert request(server.url + "/nowhere", method="OPTIONS")[0] == 404
    host = urllib.parse.urlsplit(server.url).netloc
    whole = raw(server.url, f"OPTIONS * HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
                .encode())
    assert whole.startswith(b"HTTP/1.1 204") and b"Allow: GET, HEAD, POST" in whole
    # A body it does not read ends the connection, and the answer says so: the request after
    # it on the same connection is not taken for one.
    answer = raw(server.url, f"OPTIONS /tasks HTTP/1.1\r\nHost: {host}\r\nContent-Length: 3"
                 f"\r\n\r\nabcGET /tasks HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
    assert answer.count(b"HTTP/1.1 ") == 1 and b"Connection: close" in answer
    # An update by GET: the resource's Allow, as for any other method it does not take.
    status, headers, _ = request(server.url + "/sparql?update=DROP%20ALL")
    assert (status, headers["Allow"]) == (405, "GET, HEAD, POST")


def test_what_the_standard_library_refuses_is_one_line_of_text_too(server):
    host = urllib.parse.urlsplit(server.url).netloc
    for head, status in ((f"BREW /sparql HTTP/1.1\r\nHost: {host}", b"501"),
                         (f"GET /tasks HTTP/1.1\r\nHost: {host}\r\nX: {'y' * 70_000}", b"431")):
        answer = raw(server.url, head.encode() + b"\r\n\r\n")
        top, _, body = answer.partition(b"\r\n\r\n")
        assert top.split(b" ")[1] == status, answer[:200]
        assert b"Content-Type: text/plain" in top and b"<" not in body
        assert body.count(b"\n") == 1, body
    # A request line it cannot read is answered as HTTP/0.9 is, with no status line: the body
    # alone, one line still.
    answer = raw(server.url, b"GET /tasks HTTP/1.1 with words after\r\n\r\n")
    assert answer.startswith(b"Bad request version") and answer.count(b"\n") == 1, answer


def test_an_unknown_task_is_named_once(server):
    status, _, body = request(server.url + "/tasks/No_Such_Task")
    assert status == 404 and body.decode().count("No_Such_Task") == 1, body


def test_a_body_left_unread_never_becomes_the_next_request(server):
    host = urllib.parse.urlsplit(server.url).netloc
    smuggled = f"GET /tasks HTTP/1.1\r\nHost: {host}\r\n\r\n".encode()
    for head in (f"POST / HTTP/1.1\r\nHost: {host}\r\nContent-Length: {len(smuggled)}",
                 f"POST /sparql HTTP/1.1\r\nHost: {host}\r\nTransfer-Encoding: chunked",
                 f"POST /sparql HTTP/1.1\r\nHost: {host}\r\nContent-Length: {10 ** 9}"):
        answer = raw(server.url, head.encode() + b"\r\n\r\n" + smuggled)
        assert answer.count(b"HTTP/1.1 ") == 1, answer  # one answer, then the connection ends
        assert answer.split(b" ")[1] in (b"405", b"411", b"413")
    # A request answered in full keeps the connection for the next.
    both = raw(server.url, (f"GET /tasks HTTP/1.1\r\nHost: {host}\r\n\r\n"
                            f"GET /tasks HTTP/1.1\r\nHost: {host}\r\nConnection: close"
                            "\r\n\r\n").encode())
    assert both.count(b"HTTP/1.1 200") == 2


def test_head_allow_from_and_refused_types_under_a_wildcard(server):
    status, headers, body = request(f"{server.url}/", method="HEAD")
    assert (status, body) == (200, b"") and int(headers["Content-Length"]) > 1000
    status, headers, _ = request(f"{server.url}/", data=b"", method="POST")
    assert status == 405 and headers["Allow"] == "GET, HEAD"
    # FROM names the default graph, which otherwise is the union of all.
    query = f"ASK FROM <{vocab.GRAPH}no-such-graph> {{ ?s a owl:Class }}"
    answer = request(f"{server.url}/sparql?" + urllib.parse.urlencode({"query": query}))
    assert json.loads(answer[2])["boolean"] is False
    status, headers, _ = request(f"{server.url}/sparql?" + urllib.parse.urlencode(
        {"query": "ASK {}"}), headers={"Accept": "application/sparql-results+json;q=0, */*"})
    assert headers["Content-Type"].startswith("application/sparql-results+xml")


def test_updates_apply_by_form_and_by_body(server):
    sparql = f"{server.url}/sparql"
    insert = f"INSERT DATA {{ GRAPH <{vocab.GRAPH}web> {{ <{S}orange_9> a <{S}Orange> }} }}"
    status, _, _ = request(sparql, data=urllib.parse.urlencode({"update": insert}).encode(),
                           headers={"Content-Type": "application/x-www-form-urlencoded"})
    assert status == 204
    ask = f"ASK {{ <{S}orange_9> a <{S}Orange> }}"
    assert json.loads(request(sparql + "?" + urllib.parse.urlencode({"query": ask}))[2])[
        "boolean"] is True
    delete = f"DELETE DATA {{ GRAPH <{vocab.GRAPH}web> {{ <{S}orange_9> a <{S}Orange> }} }}"
    status, _, _ = request(sparql, data=delete.encode(),
                           headers={"Content-Type": "application/sparql-update"})
    assert status == 204
    assert json.loads(request(sparql + "?" + urllib.parse.urlencode({"query": ask}))[2])[
        "boolean"] is False
    status, _, body = request(sparql, data=b"INSERT DATA { nonsense }",
                              headers={"Content-Type": "application/sparql-update"})
    assert status == 400 and b"syntax error" in body


def test_a_read_only_server_answers_beside_other_readers_and_refuses_updates(tmp_path):
    from semrob.kb.knowledge_base import KnowledgeBase
    path = tmp_path / "kb"
    with KnowledgeBase.open(path, create=True) as kb:
        kb.load_semrob_ontology()
    served = Served(path, "--read-only")
    try:
        with KnowledgeBase.open(path, read_only=True) as reader:  # beside it
            assert reader.subsumes("semrob:Orange", "semrob:Fruit")
        status, _, body = request(f"{served.url}/sparql", data=b"DROP ALL",
                                  headers={"Content-Type": "application/sparql-update"})
        assert status == 403 and b"read-only" in body
    finally:
        assert served.stop() == 0
    with KnowledgeBase.open(path) as kb:
        assert len(kb) > 1000


def test_sparqlwrapper_and_rdflib_speak_to_it_unchanged(server):
    from rdflib import Graph, URIRef
    from rdflib.plugins.stores.sparqlstore import SPARQLStore
    from SPARQLWrapper import JSON, SPARQLWrapper
    client = SPARQLWrapper(f"{server.url}/sparql")
    client.setQuery(f"PREFIX rdfs: <{vocab.RDFS}> PREFIX semrob: <{S}> " + FRUIT)
    client.setReturnFormat(JSON)
    rows = client.query().convert()["results"]["bindings"]
    assert {r["c"]["value"] for r in rows} >= {S + "Orange", S + "Apple"}
    graph = Graph(store=SPARQLStore(f"{server.url}/sparql"))
    found = {row.c for row in graph.query(
        f"SELECT ?c WHERE {{ ?c <{vocab.RDFS_SUBCLASS_OF}> <{S}Fruit> }}")}
    assert URIRef(S + "Orange") in found
    assert (URIRef(S + "Orange"), URIRef(vocab.RDFS_SUBCLASS_OF), URIRef(S + "Fruit")) in graph


def test_json_prolog_sessions_as_rosprolog_has_them(server):
    prolog = f"{server.url}/prolog"
    assert post_json(f"{prolog}/query", {"id": "q1", "query": "subclass_of(C, semrob:'Fruit')."}
                     ) == {"ok": True, "message": ""}
    assert post_json(f"{prolog}/query", {"id": "q1", "query": "true"})["ok"] is False
    found = []
    while (answer := post_json(f"{prolog}/next_solution", {"id": "q1"}))["status"] == 3:
        found.append(json.loads(answer["solution"])["C"])
    assert answer["status"] == 0 and S + "Orange" in found and len(found) == len(set(found))
    assert post_json(f"{prolog}/finish", {"id": "q1"}) == {}
    assert post_json(f"{prolog}/next_solution", {"id": "q1"})["status"] == 1  # wrong id
    # Tasks through the rules library; an unsafe goal is refused at the query.
    assert post_json(f"{prolog}/query", {"id": "q2", "query": "task(N)"})["ok"] is True
    assert json.loads(post_json(f"{prolog}/next_solution", {"id": "q2"})["solution"]) == {
        "N": "Pack_Orange"}
    refused = post_json(f"{prolog}/query", {"id": "q3", "query": "shell('touch /tmp/x')"})
    assert refused["ok"] is False and refused["message"]
    odd = post_json(f"{prolog}/query", {"id": "q4", "query": "atom_length('\ud800', N)"})
    assert odd["ok"] is False  # text Prolog cannot take, and the id is free again
    assert post_json(f"{prolog}/next_solution", {"id": "q4"})["status"] == 1
    assert post_json(f"{prolog}/finish", {"id": "*"}) == {}


def test_sessions_make_room_and_close_when_left():
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.server.prolog_sessions import NO_SOLUTION, OK, WRONG_ID, PrologSessions
    with KnowledgeBase.in_memory() as kb:
        sessions = PrologSessions(lambda goal, limit: kb.ask(goal, limit=limit, safe=True),
                                  max_sessions=2, max_bytes=2000, idle_seconds=3600)
        for name in "abc":  # the least recently used goes when a third opens
            assert sessions.query(name, "between(1, 3, X)")["ok"]
            assert sessions.next_solution(name) == {"status": OK, "solution": '{"X": 1}'}
        assert len(sessions) == 2 and sessions.next_solution("a")["status"] == WRONG_ID
        big = sessions.query("d", "numlist(1, 1000, L)")
        assert big["ok"] is False and "more than a session holds (2000)" in big["message"]
        assert sessions.query("e", "between(1, 100, X)")["ok"]  # 900 bytes: b goes, c stays
        assert sessions.next_solution("b")["status"] == WRONG_ID
        assert sessions.next_solution("c")["status"] == OK
        assert sessions.query("e", "true")["ok"] is False  # an id open already
        sessions.finish("*")
        assert len(sessions) == 0
        left = PrologSessions(lambda goal, limit: kb.ask(goal, limit=limit, safe=True),
                              idle_seconds=0.0)
        assert left.query("x", "true")["ok"] and left.query("y", "fail")["ok"]
        assert len(left) == 1 and left.next_solution("y")["status"] == NO_SOLUTION


def test_tasks_are_listed_and_shown_as_json(server):
    status, headers, body = request(f"{server.url}/tasks")
    assert status == 200 and headers["Content-Type"] == "application/json"
    rows = json.loads(body)
    assert [(r["name"], r["version"], r["steps"]) for r in rows] == [("Pack_Orange", 1, 2)]
    task = json.loads(request(f"{server.url}/tasks/Pack_Orange")[2])
    assert [step["activity"] for step in task["steps"]] == [S + "Take",
                                                            S + "PutSomethingSomewhere"]
    assert task["before"] == [[0, 1]]


@pytest.fixture(scope="module")
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    # This machine's network is closed: Chromium's own background connections are turned off.
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")
                                              or "/usr/bin/chromedriver"), options=options)
    yield driver
    driver.quit()


def test_the_page_runs_sparql_and_prolog_and_shows_the_tasks(server, browser):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ready
    from selenium.webdriver.support.ui import WebDriverWait
    wait = WebDriverWait(browser, 30)
    browser.get(server.url + "/")
    assert browser.title == "semrob"
    # The task store's list, and one task when its name is clicked.
    wait.until(ready.element_to_be_clickable((By.CSS_SELECTOR, "button.task"))).click()
    detail = wait.until(ready.visibility_of_element_located((By.ID, "task-detail")))
    wait.until(lambda _: "PutSomethingSomewhere" in detail.text)
    # SPARQL: the query in the box, run, gives a table of the fruits.
    browser.find_element(By.ID, "sparql-run").click()
    wait.until(lambda _: "rows" in browser.find_element(By.ID, "sparql-status").text)
    cells = [td.text for td in browser.find_elements(By.CSS_SELECTOR, "#sparql-result td")]
    assert S + "Orange" in cells and S + "Apple" in cells
    # A malformed query shows the server's one line.
    box = browser.find_element(By.ID, "sparql-text")
    box.clear()
    box.send_keys("SELECT ?x WHERE {")
    browser.find_element(By.ID, "sparql-run").click()
    error = wait.until(ready.visibility_of_element_located((By.CSS_SELECTOR,
                                                            "#sparql-result .error")))
    assert "syntax error" in error.text
    # An update whose PREFIX stands on its own line is an update.
    box.clear()
    box.send_keys(f"PREFIX ex: <{S}> INSERT DATA {{ GRAPH <{vocab.GRAPH}page> "
                  "{ ex:page_orange a ex:Orange } }")
    browser.find_element(By.ID, "sparql-run").click()
    wait.until(lambda _: "update applied" in browser.find_element(By.ID, "sparql-status").text)
    # Prolog: the goal in the box, asked, gives one row per solution.
    browser.find_element(By.ID, "prolog-run").click()
    wait.until(lambda _: "solutions" in browser.find_element(By.ID, "prolog-status").text)
    cells = [td.text for td in browser.find_elements(By.CSS_SELECTOR, "#prolog-result td")]
    assert S + "Orange" in cells
