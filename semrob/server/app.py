"""The HTTP server: one knowledge base behind the SPARQL 1.1 Protocol, JSON Prolog and tasks.

Routes:

- ``GET /`` — the web page (``page.html``): SPARQL, Prolog and the task store in a browser.
- ``GET|POST /sparql`` — the SPARQL 1.1 Protocol: a query as ``query=`` (URL or form) or as an
  ``application/sparql-query`` body, an update as ``update=`` (form) or as an
  ``application/sparql-update`` body; ``default-graph-uri`` and ``named-graph-uri`` name the
  dataset. Results in the format the ``Accept`` header prefers (JSON, XML, CSV, TSV for SELECT
  and ASK; Turtle, N-Triples, RDF/XML, N-Quads, TriG for CONSTRUCT and DESCRIBE), so
  SPARQLWrapper and rdflib's SPARQLStore work unchanged.
- ``POST /prolog/query``, ``/prolog/next_solution``, ``/prolog/finish`` — rosprolog's
  json_prolog services as JSON bodies (:mod:`semrob.server.prolog_sessions`); every goal passes
  SWI-Prolog's sandbox.
- ``GET /tasks`` and ``GET /tasks/NAME`` — the task store's list and one task, as JSON.

Errors answer with a status (400 for a malformed request or query, 403 for an update to a
read-only server, 404, 405, 406 for an ``Accept`` no format meets, 413, 500) and one line of
text naming what is wrong. Requests are served on threads; the knowledge base answers one at
a time, under a lock, as its Prolog engine and caches are one process's.
"""

from __future__ import annotations

import json
import threading
from dataclasses import asdict
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib.resources import files
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

from semrob.errors import (CapabilityError, PrologError, QueryError, SemrobError,
                           UnknownTaskError, ValidationError)
from semrob.kb.knowledge_base import KnowledgeBase
from semrob.kb.oxigraph_store import query_form
from semrob.kb.store import RdfSyntax, ResultFormat
from semrob.server.prolog_sessions import PrologSessions

MAX_BODY = 16 * 1024 * 1024
PROLOG_TIME_LIMIT = 10.0

# Media types by format, the first of each the one answered with.
RESULT_TYPES = {
    ResultFormat.JSON: ("application/sparql-results+json", "application/json"),
    ResultFormat.XML: ("application/sparql-results+xml", "application/xml", "text/xml"),
    ResultFormat.CSV: ("text/csv",),
    ResultFormat.TSV: ("text/tab-separated-values",),
}
GRAPH_TYPES = {
    RdfSyntax.TURTLE: ("text/turtle", "application/x-turtle"),
    RdfSyntax.NTRIPLES: ("application/n-triples", "text/plain"),
    RdfSyntax.RDFXML: ("application/rdf+xml", "application/xml", "text/xml"),
    RdfSyntax.NQUADS: ("application/n-quads",),
    RdfSyntax.TRIG: ("application/trig",),
}


class HttpError(SemrobError):
    """A request the server answers with an error status."""

    def __init__(self, status: HTTPStatus, message: str, *, where: str = "request") -> None:
        super().__init__(message, where=where)
        self.status = status


class SemrobServer(ThreadingHTTPServer):
    """An HTTP server over one open knowledge base (``read_only``: updates are refused)."""

    daemon_threads = True

    def __init__(self, kb: KnowledgeBase, address: tuple[str, int], *,
                 read_only: bool = False) -> None:
        super().__init__(address, _Handler)
        self.kb = kb
        self.read_only = read_only or kb.read_only
        self.kb_lock = threading.Lock()
        self.prolog = PrologSessions(self._ask)

    @property
    def url(self) -> str:
        """Where it listens, as ``http://HOST:PORT``."""
        host, port = self.server_address[:2]
        return f"http://{host}:{port}"

    def _ask(self, goal: str, limit: int):
        with self.kb_lock:
            return self.kb.ask(goal, limit=limit, time_limit=PROLOG_TIME_LIMIT, safe=True)


class _Handler(BaseHTTPRequestHandler):
    server: SemrobServer
    server_version = "semrob"
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 (the stdlib's name)
        pass  # no line per request on the server's terminal

    # --- dispatch -----------------------------------------------------------------------------
    def do_GET(self) -> None:
        self._dispatch("GET")

    def do_POST(self) -> None:
        self._dispatch("POST")

    def _dispatch(self, method: str) -> None:
        url = urlsplit(self.path)
        path = url.path.rstrip("/") or "/"
        try:
            if path == "/":
                self._only(method, "GET")
                self._send(HTTPStatus.OK, _page(), "text/html; charset=utf-8")
            elif path == "/sparql":
                self._sparql(method, parse_qs(url.query, keep_blank_values=True))
            elif path.startswith("/prolog/"):
                self._only(method, "POST")
                self._prolog(path.removeprefix("/prolog/"))
            elif path == "/tasks":
                self._only(method, "GET")
                self._tasks(None)
            elif path.startswith("/tasks/"):
                self._only(method, "GET")
                self._tasks(unquote(path.removeprefix("/tasks/")))
            else:
                raise HttpError(HTTPStatus.NOT_FOUND, f"no such resource: {url.path}",
                                where=url.path)
        except HttpError as exc:
            self._fail(exc.status, str(exc))
        except (QueryError, ValidationError, PrologError) as exc:
            self._fail(HTTPStatus.BAD_REQUEST, str(exc))
        except CapabilityError as exc:
            self._fail(HTTPStatus.FORBIDDEN, str(exc))
        except SemrobError as exc:
            self._fail(HTTPStatus.INTERNAL_SERVER_ERROR, str(exc))

    def _only(self, method: str, allowed: str) -> None:
        if method != allowed:
            raise HttpError(HTTPStatus.METHOD_NOT_ALLOWED, f"{method} is not allowed here; "
                            f"use {allowed}", where=self.path)

    # --- SPARQL 1.1 Protocol ------------------------------------------------------------------
    def _sparql(self, method: str, params: dict[str, list[str]]) -> None:
        kind = self.headers.get_content_type() if method == "POST" else ""
        body = self._body() if method == "POST" else b""
        if kind == "application/x-www-form-urlencoded":
            params = {**params, **parse_qs(_text(body), keep_blank_values=True)}
            body = b""
        query = _one(params, "query")
        update = _one(params, "update")
        if kind == "application/sparql-query":
            query = _text(body)
        elif kind == "application/sparql-update":
            update = _text(body)
        elif method == "POST" and kind != "application/x-www-form-urlencoded":
            raise HttpError(HTTPStatus.UNSUPPORTED_MEDIA_TYPE,
                            f"a SPARQL request is a form or an application/sparql-query or "
                            f"-update body, not {kind}", where="Content-Type")
        if (query is None) == (update is None):
            raise HttpError(HTTPStatus.BAD_REQUEST, "give one query or one update",
                            where="/sparql")
        dataset = (params.get("default-graph-uri", []), params.get("named-graph-uri", []))
        if query is not None:
            self._query(query, params, dataset)
        else:
            self._only(method, "POST")  # an update never comes by GET (the Protocol, 2.2)
            self._update(update, dataset)

    def _query(self, query: str, params: dict[str, list[str]], dataset) -> None:
        form = query_form(query)
        if form is None:
            raise HttpError(HTTPStatus.BAD_REQUEST, "not a SPARQL query (SELECT, ASK, "
                            "CONSTRUCT or DESCRIBE); updates go by POST as update=",
                            where="query")
        types = GRAPH_TYPES if form in ("construct", "describe") else RESULT_TYPES
        fmt, media = _negotiate(types, self.headers.get("Accept"), _one(params, "format")
                                or _one(params, "output"))
        with self.server.kb_lock:
            answer = self.server.kb.query_serialized(
                query, fmt, default_graphs=dataset[0] or None, named_graphs=dataset[1] or None)
        self._send(HTTPStatus.OK, answer, f"{media}; charset=utf-8")

    def _update(self, update: str, dataset) -> None:
        if dataset[0] or dataset[1]:
            raise HttpError(HTTPStatus.BAD_REQUEST, "this endpoint takes no using-graph-uri "
                            "for updates; name graphs in the update (WITH, USING)",
                            where="default-graph-uri")
        if self.server.read_only:
            raise HttpError(HTTPStatus.FORBIDDEN, "the server is read-only: it takes no "
                            "updates", where="update")
        with self.server.kb_lock:
            self.server.kb.update(update)
        self._send(HTTPStatus.NO_CONTENT, b"", None)

    # --- JSON Prolog ----------------------------------------------------------------------------
    def _prolog(self, service: str) -> None:
        request = self._json()
        sessions = self.server.prolog
        if service == "query":
            answer = sessions.query(request.get("id"), request.get("query"),
                                    request.get("mode", 0))
        elif service == "next_solution":
            answer = sessions.next_solution(request.get("id"))
        elif service == "finish":
            answer = sessions.finish(request.get("id"))
        else:
            raise HttpError(HTTPStatus.NOT_FOUND, f"no Prolog service {service!r} (query, "
                            "next_solution, finish)", where=self.path)
        self._send_json(answer)

    # --- tasks ----------------------------------------------------------------------------------
    def _tasks(self, name: str | None) -> None:
        from semrob.tasks.store import TaskStore
        with self.server.kb_lock:
            store = TaskStore(self.server.kb)
            if name is None:
                answer: Any = [row._asdict() for row in store.list()]
            else:
                try:
                    answer = asdict(store.get(name))
                except UnknownTaskError as exc:
                    raise HttpError(HTTPStatus.NOT_FOUND, str(exc), where=name) from None
        self._send_json(answer)

    # --- bodies ---------------------------------------------------------------------------------
    def _body(self) -> bytes:
        try:
            length = int(self.headers.get("Content-Length") or 0)
        except ValueError:
            raise HttpError(HTTPStatus.BAD_REQUEST, "Content-Length is not a number",
                            where="Content-Length") from None
        if length > MAX_BODY:
            raise HttpError(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, f"a body of {length} bytes "
                            f"is more than the {MAX_BODY} this server takes",
                            where="Content-Length")
        return self.rfile.read(length) if length > 0 else b""

    def _json(self) -> dict[str, Any]:
        try:
            request = json.loads(_text(self._body()) or "{}")
        except ValueError as exc:
            raise HttpError(HTTPStatus.BAD_REQUEST, f"the body is not JSON: {exc}",
                            where="body") from None
        if not isinstance(request, dict):
            raise HttpError(HTTPStatus.BAD_REQUEST, "the body is a JSON object",
                            where="body")
        return request

    def _send_json(self, value: Any) -> None:
        self._send(HTTPStatus.OK, json.dumps(value).encode(), "application/json")

    def _fail(self, status: HTTPStatus, message: str) -> None:
        self._send(status, (" ".join(message.split()) + "\n").encode(),
                   "text/plain; charset=utf-8")

    def _send(self, status: HTTPStatus, body: bytes, media: str | None) -> None:
        self.send_response(status)
        if media is not None:
            self.send_header("Content-Type", media)
        if status != HTTPStatus.NO_CONTENT:
            self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if body and self.command != "HEAD":
            self.wfile.write(body)


def _one(params: dict[str, list[str]], name: str) -> str | None:
    values = params.get(name)
    if not values:
        return None
    if len(values) > 1:
        raise HttpError(HTTPStatus.BAD_REQUEST, f"{name} is given {len(values)} times",
                        where=name)
    return values[0]


def _text(body: bytes) -> str:
    try:
        return body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise HttpError(HTTPStatus.BAD_REQUEST, f"the body is not UTF-8 ({exc.reason} at "
                        f"byte {exc.start})", where="body") from None


def _negotiate(types: dict, accept: str | None, named: str | None):
    """The format and media type to answer with: ``named`` (a format= parameter, by name or
    media type) first, else the Accept header's most preferred one we write, else the first."""
    if named:
        for fmt, media in types.items():
            if named == fmt.value or named in media:
                return fmt, media[0]
    ranked = []
    for i, part in enumerate((accept or "*/*").split(",")):
        media, *options = [p.strip() for p in part.split(";")]
        q = 1.0
        for option in options:
            key, _, value = option.partition("=")
            if key.strip() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        ranked.append((-q, i, media.lower()))
    for neg_q, _, media in sorted(ranked):
        if neg_q >= 0:
            break
        for fmt, names in types.items():
            if media in names or media == "*/*" or (
                    media.endswith("/*") and names[0].startswith(media[:-1])):
                return fmt, names[0]
    wanted = accept or named
    raise HttpError(HTTPStatus.NOT_ACCEPTABLE, f"no answer format for Accept: {wanted}; this "
                    f"query is answered as {', '.join(m[0] for m in types.values())}",
                    where="Accept")


def _page() -> bytes:
    return files("semrob.server").joinpath("page.html").read_bytes()


def serve(kb: KnowledgeBase, host: str = "127.0.0.1", port: int = 8000, *,
          read_only: bool = False) -> SemrobServer:
    """A server over ``kb`` bound to ``host:port`` (port 0: any free one), not yet serving:
    call ``serve_forever()`` on it."""
    try:
        return SemrobServer(kb, (host, port), read_only=read_only)
    except OSError as exc:
        raise ValidationError(f"cannot listen on {host}:{port}: {exc.strerror or exc}",
                              where="--port") from None
