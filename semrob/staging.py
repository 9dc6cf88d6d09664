"""Where a file being replaced whole is staged: beside it, hidden, under this process's own name.

A new file is written in full beside its target and renamed into place, so a reader never sees
half of it; the file it replaces may be kept aside until the work it goes with is done. Both
names carry the process id and a leading dot, so neither ever lands on a file of the user's
(``NAME.part`` of their own), nor on another semrob's staging of the same target.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

_STAGED = re.compile(r"\.(?P<name>.+)\.\d+\.(?:part|kept)")


def part_path(path: Path) -> Path:
    """Where ``path``'s new content is written before it is renamed into place."""
    return path.with_name(f".{path.name}.{os.getpid()}.part")


def kept_path(path: Path) -> Path:
    """Where the file ``path`` replaces is kept aside until the change is done or undone."""
    return path.with_name(f".{path.name}.{os.getpid()}.kept")


def staged_for(name: str) -> str | None:
    """The file name that a staged file's ``name`` stands for, or None if it is no staged file."""
    match = _STAGED.fullmatch(name)
    return match["name"] if match else None


def write_whole(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` all or nothing: a reader sees the old file or the new one."""
    part = part_path(path)
    try:
        part.write_bytes(data)
        part.replace(path)
    except OSError as exc:  # named by the file the caller gave, not by its hidden part
        raise type(exc)(exc.errno, exc.strerror, str(path)) from None
    finally:
        part.unlink(missing_ok=True)
