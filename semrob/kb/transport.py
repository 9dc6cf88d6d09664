"""The one seam through which semrob talks HTTP to a remote SPARQL endpoint.

As in httpx, a transport takes a request and gives back a response, and nothing else in the
remote store touches sockets: a user who needs a proxy, TLS client certificates or a recorded
session passes a transport of their own. The default keeps one persistent connection per
endpoint host (HTTP/1.1 keep-alive), which matters here: a taxonomy refresh is three queries,
a task edit one update, and a new TCP connection for each would cost more than the query.
"""

from __future__ import annotations

import http.client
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
                body: bytes | None = None) -> Response:
        """Send ``method`` to ``url`` and read the whole answer."""

    def close(self) -> None:
        """Release any open connection."""


# An idle keep-alive connection the server has closed fails on reuse with one of these before
# any answer arrives: the request never reached the server, so it is sent again, once.
_STALE = (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError)


class HTTPTransport:
    """HTTP/1.1 over ``http.client`` with one keep-alive connection per host, thread-safe."""

    def __init__(self, *, timeout: float = 60.0) -> None:
        """``timeout``: seconds to wait for a connection, and then for each read."""
        if not timeout > 0:
            raise ValidationError(f"a time limit is a positive number of seconds, not "
                                  f"{timeout!r}", where="timeout")
        self.timeout = timeout
        self._connections: dict[tuple[str, str, int], http.client.HTTPConnection] = {}
        self._lock = threading.Lock()

    def request(self, method: str, url: str, *, headers: Mapping[str, str],
                body: bytes | None = None) -> Response:
        """Send one request on the host's connection (opened on first use)."""
        parts = urlsplit(url)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValidationError(f"an endpoint is an http:// or https:// URL, not {url!r}",
                                  where="endpoint")
        key = (parts.scheme, parts.hostname, parts.port or (443 if parts.scheme == "https"
                                                            else 80))
        target = parts.path or "/"
        if parts.query:
            target += "?" + parts.query
        with self._lock:
            for attempt in (1, 2):
                connection = self._connections.get(key)
                reused = connection is not None
                if connection is None:
                    connection = self._connections[key] = self._connect(key)
                try:
                    connection.request(method, target, body=body, headers=dict(headers))
                    answer = connection.getresponse()
                    data = answer.read()
                except _STALE as exc:
                    self._drop(key)
                    if reused and attempt == 1:
                        continue
                    raise EndpointError(f"the connection broke: {exc or type(exc).__name__}",
                                        where=url) from exc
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
    """``url`` with the password of its user part (if any) hidden, for messages."""
    if not isinstance(url, str):
        return url
    parts = urlsplit(url)
    if parts.password is None:
        return url
    return urlunsplit(parts._replace(netloc=f"{parts.username}:***@"
                                     + parts.netloc.rpartition("@")[2]))
