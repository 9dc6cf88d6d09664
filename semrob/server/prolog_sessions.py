"""Prolog query sessions shaped like rosprolog's json_prolog services.

A client opens a query under an id of its choosing (``query``), takes its solutions one at a
time (``next_solution``, a status and one binding as JSON text) and closes it (``finish``; the
id ``*`` closes every one), so that KnowRob-era clients change only their transport. pyswip
allows one open query per process, so a session's solutions are found when it opens, up to
``limit``, and handed out from memory; the goal passes SWI-Prolog's sandbox first.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from typing import Any

from semrob.errors import PrologError

# json_prolog_msgs/PrologNextSolution's status values.
NO_SOLUTION, WRONG_ID, QUERY_FAILED, OK = 0, 1, 2, 3
INCREMENTAL, ALL = 0, 1
MAX_SESSIONS = 1000


class PrologSessions:
    """Open queries by id; ``ask(goal, limit)`` answers a goal (the knowledge base's, sandboxed)."""

    def __init__(self, ask: Callable[[str, int], Any], *, limit: int = 10_000) -> None:
        self._ask = ask
        self._limit = limit
        self._open: dict[str, dict[str, Any]] = {}
        self._lock = threading.Lock()

    def query(self, query_id: str, goal: str, mode: int = INCREMENTAL) -> dict[str, Any]:
        """Open a session: ``{"ok": true}``, or ``ok`` false and why (an id in use, too many
        sessions, a goal that does not parse or is not safe)."""
        if not isinstance(query_id, str) or not query_id or query_id == "*":
            return {"ok": False, "message": "a query needs an id of its own (text, not '*')"}
        if not isinstance(goal, str) or not goal.strip():
            return {"ok": False, "message": "the query is empty"}
        if mode not in (INCREMENTAL, ALL):
            return {"ok": False, "message": f"mode must be {INCREMENTAL} (incremental) or "
                                            f"{ALL} (all), not {mode!r}"}
        with self._lock:
            if query_id in self._open:
                return {"ok": False, "message": f"a query with id {query_id!r} is open already"}
            if len(self._open) >= MAX_SESSIONS:
                return {"ok": False, "message": f"{MAX_SESSIONS} queries are open: finish some"}
            self._open[query_id] = {"solutions": [], "error": None, "next": 0}
        text = goal.strip()
        if text.endswith(".") and not text.endswith(".."):
            text = text[:-1]  # rosprolog clients send goals as clauses end, with a full stop
        try:
            answers = self._ask(text, self._limit)
        except PrologError as exc:
            with self._lock:
                del self._open[query_id]
            return {"ok": False, "message": str(exc)}
        with self._lock:
            if query_id in self._open:  # not finished meanwhile
                self._open[query_id]["solutions"] = list(answers.solutions)
        return {"ok": True, "message": ""}

    def next_solution(self, query_id: str) -> dict[str, Any]:
        """The session's next solution: status OK and the bindings as JSON text, NO_SOLUTION
        once they are all taken, WRONG_ID for a session that is not open."""
        with self._lock:
            session = self._open.get(query_id)
            if session is None:
                return {"status": WRONG_ID, "solution": ""}
            if session["error"] is not None:
                return {"status": QUERY_FAILED, "solution": session["error"]}
            i = session["next"]
            if i >= len(session["solutions"]):
                return {"status": NO_SOLUTION, "solution": ""}
            session["next"] = i + 1
            return {"status": OK, "solution": json.dumps(session["solutions"][i])}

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
