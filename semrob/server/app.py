"""The HTTP server: one knowledge base behind the SPARQL 1.1 Protocol, JSON Prolog and tasks.

Routes:

- ``GET /`` — the web page (``page.html``): SPARQL, Prolog and the task store in a browser.
- ``GET|POST /sparql`` — the SPARQL 1.1 Protocol: a query as ``query=`` (URL or form) or as an
  ``application/sparql-query`` body, an update as ``update=`` (form) or as an
  ``application/sparql-update`` body; ``default-graph-uri`` and ``named-graph-uri`` name a
  query's dataset. Results in the format the ``Accept`` header prefers (JSON, XML, CSV, TSV for
  SELECT and ASK; Turtle, N-Triples, RDF/XML, N-Quads, TriG for CONSTRUCT and DESCRIBE), so
  SPARQLWrapper and rdflib's SPARQLStore work unchanged.
- ``POST /prolog/query``, ``/prolog/next_solution``, ``/prolog/finish`` — rosprolog's
  json_prolog services as JSON bodies (:mod:`semrob.server.prolog_sessions`); every goal passes
  SWI-Prolog's sandbox.
- ``GET /tasks`` and ``GET /tasks/NAME`` — the task store's list and one task, as JSON.

Errors answer with a status (400 for a malformed request or query, 403 for a refused one, 404,
405 with the resource's ``Allow``, 406 for an ``Accept`` no format meets, 411, 413, 414, 415,
431, 500, 501 for a method HTTP does not know) and one line of text naming what is wrong, and
close the connection. ``OPTIONS`` answers a resource's ``Allow``, or the server's for ``*``. Requests are served on threads: SPARQL queries read
the store at once (Oxigraph reads from snapshots); updates, Prolog and tasks take the
knowledge base one at a time, under a lock, as its Prolog engine and caches are one process's.

The server listens on 127.0.0.1 and has no accounts. Being local is not enough against a web
page in the user's own browser, so it answers only requests whose ``Host`` is its own address
(against DNS rebinding) and that no other site sent (``Origin``, ``Sec-Fetch-Site``), takes
JSON Prolog requests as ``application/json`` only (which a cross-site page cannot send without
asking first), and refuses SPARQL ``LOAD``, which would fetch from the network.
"""

from __future__ import annotations

import errno
import json
import re
import socket
import sys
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
from semrob.kb.sparql import query_form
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
_LOAD = re.compile(r"(?:^|[;}\s])LOAD\s", re.IGNORECASE)
_LOCAL_NAMES = ("127.0.0.1", "localhost", "[::1]")


class HttpError(SemrobError):
    """A request the server answers with an error status."""

    def __init__(self, status: HTTPStatus, message: str, *, where: str = "request",
                 allow: str | None = None) -> None:
        super().__init__(message, where=where)
        self.status = status
        self.allow = allow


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

    def hosts(self) -> set[str] | None:
        """The ``Host`` values that name this server when it listens on this machine only
        (None, any, when it listens on a network)."""
        host, port = self.server_address[:2]
        if host not in ("127.0.0.1", "::1"):
            return None
        return {f"{name}:{port}" for name in _LOCAL_NAMES}

    def _ask(self, goal: str, limit: int):
        with self.kb_lock:
            return self.kb.ask(goal, limit=limit, time_limit=PROLOG_TIME_LIMIT, safe=True)


class _Handler(BaseHTTPRequestHandler):
    server: SemrobServer
    server_version = "semrob"
    protocol_version = "HTTP/1.1"
    # Headers and body go out as two writes: with Nagle's algorithm the body then waits for
    # the client's delayed ACK, 40 ms a request on a kept-alive connection.
    disable_nagle_algorithm = True

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 (the stdlib's name)
        pass  # no line per request on the server's terminal

    # --- dispatch -----------------------------------------------------------------------------
    def do_GET(self) -> None:
        self._dispatch("GET")

    def do_HEAD(self) -> None:
        self._dispatch("HEAD")  # answered as GET is; _send leaves the body out

    def do_POST(self) -> None:
        self._dispatch("POST")

    def do_OPTIONS(self) -> None:
        self._dispatch("OPTIONS")

    # Methods no resource here takes: refused by the resource (405, with what it allows), not
    # as methods the server has never heard of (the standard library's 501).
    def do_PUT(self) -> None:
        self._dispatch("PUT")

    def do_DELETE(self) -> None:
        self._dispatch("DELETE")

    def do_PATCH(self) -> None:
        self._dispatch("PATCH")

    def send_error(self, code: int, message: str | None = None,
                   explain: str | None = None) -> None:
        """The standard library's own refusals (a method it does not know, a malformed request
        line, headers past its limits) as one line of text, as every other error here."""
        self._body_read = False  # the request was not read as one: the connection ends
        status = HTTPStatus(code)
        self._fail(status, message or status.phrase)

    def _dispatch(self, method: str) -> None:
        url = urlsplit(self.path)
        path = url.path.rstrip("/") or "/"
        # A body this server will not read (a GET's, a chunked one) ends the connection.
        self._body_read = method != "POST" and self.headers.get("Content-Length") in (
            None, "0") and not self.headers.get("Transfer-Encoding")
        try:
            self._check_origin()
            if method == "OPTIONS" and self.path == "*":  # a question about the server itself
                self._send(HTTPStatus.NO_CONTENT, b"", None, {"Allow": "GET, HEAD, POST"})
                return
            allowed = _allowed(path)
            if allowed is None:
                raise HttpError(HTTPStatus.NOT_FOUND, f"no such resource: {url.path}",
                                where=url.path)
            if method == "OPTIONS":
                self._send(HTTPStatus.NO_CONTENT, b"", None, {"Allow": ", ".join(allowed)})
            elif method not in allowed:
                use = (f"{', '.join(allowed[:-1])} or {allowed[-1]}" if len(allowed) > 1
                       else allowed[0])
                raise HttpError(HTTPStatus.METHOD_NOT_ALLOWED, f"{method} is not allowed "
                                f"here; use {use}", where=url.path, allow=", ".join(allowed))
            elif path == "/":
                self._send(HTTPStatus.OK, _page(), "text/html; charset=utf-8")
            elif path == "/sparql":
                self._sparql("GET" if method == "HEAD" else method,
                             parse_qs(url.query, keep_blank_values=True))
            elif path.startswith("/prolog/"):
                self._prolog(path.removeprefix("/prolog/"))
            elif path == "/tasks":
                self._tasks(None)
            else:
                self._tasks(unquote(path.removeprefix("/tasks/")))
        except HttpError as exc:
            self._fail(exc.status, str(exc), allow=exc.allow)
        except (QueryError, ValidationError, PrologError) as exc:
            self._fail(HTTPStatus.BAD_REQUEST, str(exc))
        except CapabilityError as exc:
            self._fail(HTTPStatus.FORBIDDEN, str(exc))
        except SemrobError as exc:
            self._fail(HTTPStatus.INTERNAL_SERVER_ERROR, str(exc))
        except Exception as exc:  # a defect: the client still gets an answer, the log a line
            print(f"semrob serve: {self.command} {url.path}: {type(exc).__name__}: {exc}",
                  file=sys.stderr)
            self._fail(HTTPStatus.INTERNAL_SERVER_ERROR,
                       f"{url.path}: the server failed ({type(exc).__name__})")

    def _check_origin(self) -> None:
        host, local = self.headers.get("Host"), self.server.hosts()
        if local is not None and host not in local:  # a name rebound to 127.0.0.1
            raise HttpError(HTTPStatus.FORBIDDEN, f"this server answers to "
                            f"{', '.join(sorted(local))}, not Host: {host}", where="Host")
        origin = self.headers.get("Origin")
        if origin is not None and urlsplit(origin).netloc != host:
            raise HttpError(HTTPStatus.FORBIDDEN, f"requests from {origin} are refused: "
                            "only this server's own page may call it from a browser",
                            where="Origin")
        if self.headers.get("Sec-Fetch-Site") == "cross-site":
            raise HttpError(HTTPStatus.FORBIDDEN, "cross-site requests are refused",
                            where="Sec-Fetch-Site")

    # --- SPARQL 1.1 Protocol ------------------------------------------------------------------
    def _sparql(self, method: str, params: dict[str, list[str]]) -> None:
        kind = self.headers.get_content_type() if method == "POST" else ""
        body = self._body() if method == "POST" else b""
        if kind == "application/x-www-form-urlencoded":
            params = {**params, **parse_qs(_text(body), keep_blank_values=True)}
        elif kind not in ("", "application/sparql-query", "application/sparql-update"):
            raise HttpError(HTTPStatus.UNSUPPORTED_MEDIA_TYPE,
                            f"a SPARQL request is a form or an application/sparql-query or "
                            f"-update body, not {kind}", where="Content-Type")
        query = _one(params, "query")
        update = _one(params, "update")
        if kind == "application/sparql-query":
            query = _text(body)
        elif kind == "application/sparql-update":
            update = _text(body)
        if (query is None) == (update is None):
            raise HttpError(HTTPStatus.BAD_REQUEST, "give one query or one update",
                            where="/sparql")
        if query is not None:
            self._query(query, params)
        else:
            if method != "POST":  # an update never comes by GET (the Protocol, 2.2)
                raise HttpError(HTTPStatus.METHOD_NOT_ALLOWED, "an update comes by POST",
                                where="update", allow=", ".join(_allowed("/sparql")))
            self._update(update, params)

    def _query(self, query: str, params: dict[str, list[str]]) -> None:
        form = query_form(query)
        if form is None:
            raise HttpError(HTTPStatus.BAD_REQUEST, "not a SPARQL query (SELECT, ASK, "
                            "CONSTRUCT or DESCRIBE); updates go by POST as update=",
                            where="query")
        types = GRAPH_TYPES if form in ("construct", "describe") else RESULT_TYPES
        fmt, media = _negotiate(types, self.headers.get("Accept"), _one(params, "format")
                                or _one(params, "output"))
        defaults, named = params.get("default-graph-uri"), params.get("named-graph-uri")
        answer = self.server.kb.query_serialized(query, fmt, default_graphs=defaults,
                                                 named_graphs=named)
        self._send(HTTPStatus.OK, answer, f"{media}; charset=utf-8")

    def _update(self, update: str, params: dict[str, list[str]]) -> None:
        given = [p for p in ("using-graph-uri", "using-named-graph-uri", "default-graph-uri",
                             "named-graph-uri") if p in params]
        if given:
            raise HttpError(HTTPStatus.BAD_REQUEST, f"this endpoint takes no {given[0]} with "
                            "an update; name the graphs in it (WITH, USING, GRAPH)",
                            where=given[0])
        if self.server.read_only:
            raise HttpError(HTTPStatus.FORBIDDEN, "the server is read-only: it takes no "
                            "updates", where="update")
        if _LOAD.search(update):
            raise HttpError(HTTPStatus.FORBIDDEN, "LOAD would fetch from the network, which "
                            "semrob never does; load files with `semrob load`", where="update")
        with self.server.kb_lock:
            self.server.kb.update(update)
        self._send(HTTPStatus.NO_CONTENT, b"", None)

    # --- JSON Prolog ----------------------------------------------------------------------------
    def _prolog(self, service: str) -> None:
        request = self._json()
        sessions = self.server.prolog
        query_id = request.get("id")
        if not isinstance(query_id, str):
            raise HttpError(HTTPStatus.BAD_REQUEST, f"id must be text, not "
                            f"{type(query_id).__name__}", where="id")
        if service == "query":
            answer = sessions.query(query_id, request.get("query"), request.get("mode", 0))
        elif service == "next_solution":
            answer = sessions.next_solution(query_id)
        elif service == "finish":
            answer = sessions.finish(query_id)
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
                    # The message names the task already.
                    raise HttpError(HTTPStatus.NOT_FOUND, exc.message, where="") from None
        self._send_json(answer)

    # --- bodies ---------------------------------------------------------------------------------
    def _body(self) -> bytes:
        if self.headers.get("Transfer-Encoding"):
            raise HttpError(HTTPStatus.LENGTH_REQUIRED, "send the body with a Content-Length "
                            "(this server takes no chunked bodies)", where="Transfer-Encoding")
        length = self.headers.get("Content-Length")
        if length is None:
            raise HttpError(HTTPStatus.LENGTH_REQUIRED, "a POST needs a Content-Length",
                            where="Content-Length")
        try:
            size = int(length)
        except ValueError:
            raise HttpError(HTTPStatus.BAD_REQUEST, "Content-Length is not a number",
                            where="Content-Length") from None
        if not 0 <= size <= MAX_BODY:
            raise HttpError(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, f"a body of {size} bytes "
                            f"is not one this server takes (at most {MAX_BODY})",
                            where="Content-Length")
        body = self.rfile.read(size)
        self._body_read = len(body) == size
        return body

    def _json(self) -> dict[str, Any]:
        kind = self.headers.get_content_type()
        if kind != "application/json":
            raise HttpError(HTTPStatus.UNSUPPORTED_MEDIA_TYPE, f"a Prolog request is an "
                            f"application/json body, not {kind}", where="Content-Type")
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

    def _fail(self, status: HTTPStatus, message: str, *, allow: str | None = None) -> None:
        # After an error the request's body may be unread, or read in part: the connection
        # ends, so that no byte of it is taken for the next request.
        self.close_connection = True
        headers = {"Connection": "close"}
        if allow:
            headers["Allow"] = allow
        self._send(status, (" ".join(message.split()) + "\n").encode(),
                   "text/plain; charset=utf-8", headers)

    def _send(self, status: HTTPStatus, body: bytes, media: str | None,
              headers: dict[str, str] | None = None) -> None:
        headers = dict(headers or {})
        if not self._body_read:  # a body left unread ends the connection, and says so
            self.close_connection = True
            headers.setdefault("Connection", "close")
        self.send_response(status)
        if media is not None:
            self.send_header("Content-Type", media)
        if status != HTTPStatus.NO_CONTENT:
            self.send_header("Content-Length", str(len(body)))
        for name, value in headers.items():
            self.send_header(name, value)
        self.end_headers()
        if body and self.command != "HEAD":
            self.wfile.write(body)


def _allowed(path: str) -> tuple[str, ...] | None:
    """The methods a resource answers (HEAD is answered as GET), or None for no such resource."""
    if path == "/sparql":
        return ("GET", "HEAD", "POST")
    if path.startswith("/prolog/"):
        return ("POST",)
    if path in ("/", "/tasks") or path.startswith("/tasks/"):
        return ("GET", "HEAD")
    return None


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
    media type) first, else the Accept header's most preferred one we write (a type given
    q=0 is refused, under a wildcard too), else 406."""
    if named:
        for fmt, media in types.items():
            if named == fmt.value or named in media:
                return fmt, media[0]
    ranked, refused = [], set()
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
        if q > 0:
            ranked.append((-q, i, media.lower()))
        else:
            refused.add(media.lower())
    for _, _, media in sorted(ranked):
        for fmt, names in types.items():
            if refused & set(names):
                continue
            if media in names or media == "*/*" or (
                    media.endswith("/*") and names[0].startswith(media[:-1])):
                return fmt, names[0]
    raise HttpError(HTTPStatus.NOT_ACCEPTABLE, f"no answer format for Accept: {accept}; this "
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
        # A name that does not resolve, or an address not of this machine, is the host's
        # fault; a port in use or reserved, the port's.
        host_at_fault = (isinstance(exc, socket.gaierror)
                         or exc.errno in (errno.EADDRNOTAVAIL, errno.EAFNOSUPPORT))
        raise ValidationError(f"cannot listen on {host}:{port}: {exc.strerror or exc}",
                              where="--host" if host_at_fault else "--port") from None
