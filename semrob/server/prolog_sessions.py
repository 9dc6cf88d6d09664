"""Prolog query sessions shaped like rosprolog's json_prolog services.

A client opens a query under an id of its choosing (``query``), takes its solutions one at a
time (``next_solution``, a status and one binding as JSON text) and closes it (``finish``; the
id ``*`` closes every one), so that KnowRob-era clients change only their transport. pyswip
allows one open query per process, so a session's solutions are found when it opens, up to
``limit``, and handed out from memory (as JSON text, within ``max_bytes`` for one session and
for all together); the goal passes SWI-Prolog's sandbox first. Sessions a client never
finishes are closed after ``idle_seconds``, or the least recently used first when too many are
open, so that none can lock the others out.
"""

from __future__ import annotations

import json
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from semrob.errors import SemrobError

# json_prolog_msgs/PrologNextSolution's status values.
NO_SOLUTION, WRONG_ID, QUERY_FAILED, OK = 0, 1, 2, 3
INCREMENTAL, ALL = 0, 1


class _Session:
    def __init__(self) -> None:
        self.solutions: list[str] = []
        self.next = 0
        self.size = 0
        self.used = time.monotonic()


class PrologSessions:
    """Open queries by id; ``ask(goal, limit)`` answers a goal (the knowledge base's, sandboxed)."""

    def __init__(self, ask: Callable[[str, int], Any], *, limit: int = 10_000,
                 max_sessions: int = 1000, max_bytes: int = 64 * 1024 * 1024,
                 idle_seconds: float = 600.0) -> None:
        self._ask = ask
        self._limit = limit
        self._max_sessions = max_sessions
        self._max_bytes = max_bytes
        self._idle = idle_seconds
        self._open: OrderedDict[str, _Session] = OrderedDict()  # least recently used first
        self._lock = threading.Lock()

    def query(self, query_id: str, goal: str, mode: int = INCREMENTAL) -> dict[str, Any]:
        """Open a session: ``{"ok": true}``, or ``ok`` false and why (an id in use, a goal that
        does not parse, is not safe or answers more than a session holds)."""
        if not isinstance(query_id, str) or not query_id or query_id == "*":
            return {"ok": False, "message": "a query needs an id of its own (text, not '*')"}
        if not isinstance(goal, str) or not goal.strip():
            return {"ok": False, "message": "the query is empty (a goal, as text)"}
        if mode not in (INCREMENTAL, ALL):
            return {"ok": False, "message": f"mode must be {INCREMENTAL} (incremental) or "
                                            f"{ALL} (all), not {mode!r}"}
        with self._lock:
            self._close_idle()
            if query_id in self._open:
                return {"ok": False, "message": f"a query with id {query_id!r} is open already"}
            session = self._open[query_id] = _Session()
        text = goal.strip()
        if text.endswith(".") and not text.endswith(".."):
            text = text[:-1]  # rosprolog clients send goals as clauses end, with a full stop
        try:
            answers = self._ask(text, self._limit)
            solutions = [json.dumps(s) for s in answers.solutions]
        except Exception as exc:  # a Prolog error, or text Prolog cannot take (a lone surrogate)
            with self._lock:
                self._open.pop(query_id, None)
            said = str(exc) if isinstance(exc, SemrobError) else f"{type(exc).__name__}: {exc}"
            return {"ok": False, "message": said}
        size = sum(map(len, solutions))
        with self._lock:
            if self._open.get(query_id) is not session:  # finished meanwhile
                return {"ok": True, "message": ""}
            if size > self._max_bytes:
                del self._open[query_id]
                return {"ok": False, "message": f"the solutions take {size} bytes, more than "
                                                f"a session holds ({self._max_bytes}): narrow "
                                                "the goal"}
            session.solutions, session.size = solutions, size
            self._make_room(keep=query_id)
        return {"ok": True, "message": ""}

    def next_solution(self, query_id: str) -> dict[str, Any]:
        """The session's next solution: status OK and the bindings as JSON text, NO_SOLUTION
        once they are all taken, WRONG_ID for a session that is not open."""
        with self._lock:
            session = self._open.get(query_id)
            if session is None:
                return {"status": WRONG_ID, "solution": ""}
            session.used = time.monotonic()
            self._open.move_to_end(query_id)
            if session.next >= len(session.solutions):
                return {"status": NO_SOLUTION, "solution": ""}
            session.next += 1
            return {"status": OK, "solution": session.solutions[session.next - 1]}

    def finish(self, query_id: str) -> dict[str, Any]:
        """Close a session (``*``: every one)."""
        with self._lock:
            if query_id == "*":
                self._open.clear()
            else:
                self._open.pop(query_id, None)
        return {}

    def __len__(self) -> int:
        return len(self._open)

    def _close_idle(self) -> None:
        now = time.monotonic()
        for query_id in [k for k, s in self._open.items() if now - s.used > self._idle]:
            del self._open[query_id]

    def _make_room(self, *, keep: str) -> None:
        # The least recently used sessions go first, until the count and the bytes fit.
        total = sum(s.size for s in self._open.values())
        for query_id in list(self._open):
            if len(self._open) <= self._max_sessions and total <= self._max_bytes:
                break
            if query_id != keep:
                total -= self._open.pop(query_id).size
