"""The one seam through which semrob talks HTTP to a remote SPARQL endpoint.

As in httpx, a transport takes a request and gives back a response, and nothing else in the
remote store touches sockets: a user who needs a proxy, TLS client certificates or a recorded
session passes a transport of their own. The default keeps one persistent connection per
endpoint host (HTTP/1.1 keep-alive), which matters here: a taxonomy refresh is three queries,
a task edit one update, and a new TCP connection for each would cost more than the query.
A connection the server closed while idle is seen before reuse and opened again; one that
breaks after a request went out is sent again only when the request is replayable (a query),
never an update, which the server may have applied before the connection broke.
"""

from __future__ import annotations

import http.client
import select
import socket
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable
from urllib.parse import urlsplit, urlunsplit

from semrob.errors import EndpointError, ValidationError


@dataclass(frozen=True)
class Response:
    """An HTTP answer: status, headers (names in lower case) and the whole body."""

    status: int
    headers: Mapping[str, str]
    body: bytes

    @property
    def media_type(self) -> str:
        """The Content-Type without its parameters, in lower case."""
        return self.headers.get("content-type", "").split(";")[0].strip().lower()


@runtime_checkable
class Transport(Protocol):
    """Sends one request and returns its response, or raises ``EndpointError`` when no answer
    came (the host is unreachable, the connection broke, the time limit passed)."""

    def request(self, method: str, url: str, *, headers: Mapping[str, str],
                body: bytes | None = None, replayable: bool = False) -> Response:
        """Send ``method`` to ``url`` and read the whole answer; ``replayable``: sending the
        request twice does no harm (a query), so it may be sent again when the connection
        breaks before an answer comes."""

    def close(self) -> None:
        """Release any open connection."""


# A connection that breaks before its answer arrives fails with one of these. Whether the server
# read the request first cannot be told, so only a replayable one is sent again.
_BROKEN = (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError)


def _dropped(connection: http.client.HTTPConnection) -> bool:
    """Whether an idle kept-alive connection was closed by its server: its socket reads as
    ready (the end of the stream) while no answer is due, as urllib3 checks it."""
    sock = connection.sock
    if sock is None:
        return True
    try:
        return bool(select.select([sock], [], [], 0)[0])
    except (OSError, ValueError):
        return True


# Seconds to wait for an endpoint: by default, and at most (a socket's time limit must fit
# the platform's time_t; a day is far past any answer worth waiting for).
DEFAULT_TIMEOUT = 60.0
MAX_TIMEOUT = 86400.0


class HTTPTransport:
    """HTTP/1.1 over ``http.client`` with one keep-alive connection per host, thread-safe."""

    def __init__(self, *, timeout: float = DEFAULT_TIMEOUT) -> None:
        """``timeout``: seconds to wait for a connection, and then for each read."""
        if not 0 < timeout <= MAX_TIMEOUT:  # NaN fails both
            raise ValidationError(f"a time limit is a positive number of seconds up to "
                                  f"{MAX_TIMEOUT:g}, not {timeout!r}", where="timeout")
        self.timeout = timeout
        self._connections: dict[tuple[str, str, int], http.client.HTTPConnection] = {}
        self._lock = threading.Lock()

    def request(self, method: str, url: str, *, headers: Mapping[str, str],
                body: bytes | None = None, replayable: bool = False) -> Response:
        """Send one request on the host's connection (opened on first use, and again when
        the server has closed it while idle)."""
        try:
            parts = urlsplit(url)
            port = parts.port
        except ValueError:
            parts, port = None, None
        if parts is None or parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValidationError(f"an endpoint is an http:// or https:// URL, not "
                                  f"{without_password(url)!r}", where="endpoint")
        key = (parts.scheme, parts.hostname, port or (443 if parts.scheme == "https" else 80))
        target = parts.path or "/"
        if parts.query:
            target += "?" + parts.query
        with self._lock:
            connection = self._connections.get(key)
            if connection is not None and _dropped(connection):
                self._drop(key)
                connection = None
            for attempt in (1, 2):
                if connection is None:
                    connection = self._connections[key] = self._connect(key)
                try:
                    connection.request(method, target, body=body, headers=dict(headers))
                    answer = connection.getresponse()
                    data = answer.read()
                except _BROKEN as exc:
                    self._drop(key)
                    connection = None
                    if replayable and attempt == 1:
                        continue
                    said = f"the connection broke: {exc or type(exc).__name__}"
                    if not replayable:
                        said += "; the request may or may not have been carried out"
                    raise EndpointError(said, where=url) from exc
                except socket.timeout as exc:
                    self._drop(key)
                    raise EndpointError(f"no answer within {self.timeout:g} s",
                                        where=url) from exc
                except OSError as exc:
                    self._drop(key)
                    reason = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
                    raise EndpointError(f"cannot reach the endpoint: {reason}",
                                        where=url) from exc
                except http.client.HTTPException as exc:
                    self._drop(key)
                    raise EndpointError(f"not an HTTP answer: {exc or type(exc).__name__}",
                                        where=url) from exc
                if answer.will_close:
                    self._drop(key)
                return Response(answer.status,
                                {k.lower(): v for k, v in answer.getheaders()}, data)
        raise AssertionError("unreachable")  # the loop returns or raises

    def _connect(self, key: tuple[str, str, int]) -> http.client.HTTPConnection:
        scheme, host, port = key
        kind = http.client.HTTPSConnection if scheme == "https" else http.client.HTTPConnection
        connection = kind(host, port, timeout=self.timeout)
        connection.auto_open = True
        return connection

    def _drop(self, key: tuple[str, str, int]) -> None:
        connection = self._connections.pop(key, None)
        if connection is not None:
            connection.close()

    def close(self) -> None:
        """Close every open connection; a later request opens a new one."""
        with self._lock:
            for key in list(self._connections):
                self._drop(key)


def without_password(url: object) -> object:
    """``url`` with its user part (if any) hidden, for messages: a token may stand there as
    the user name, with no password."""
    if not isinstance(url, str) or "@" not in url:
        return url
    try:
        parts = urlsplit(url)
    except ValueError:
        return "(a URL that does not parse)"
    if "@" not in parts.netloc:
        return url
    return urlunsplit(parts._replace(netloc="***@" + parts.netloc.rpartition("@")[2]))
