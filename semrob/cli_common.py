"""What every ``semrob`` subcommand shares: the knowledge base option, one-line errors, progress."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import click

from semrob.errors import SemrobError

DEFAULT_KB = "./semrob-kb"
EXIT_ERROR = 1
EXIT_USAGE = 2


def _kb_path(ctx: click.Context) -> Path:
    return Path(ctx.obj["kb"])


def _open(ctx: click.Context, *, create: bool = False):
    from semrob.kb.knowledge_base import KnowledgeBase
    return KnowledgeBase.open(_kb_path(ctx), create=create)


def _fail_cleanly(fn):
    """Turn semrob's errors into one line and exit status 1."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except SemrobError as exc:
            click.echo(f"semrob: error: {_one_line(str(exc))}", err=True)
            sys.exit(EXIT_ERROR)
        except BrokenPipeError:
            sys.exit(EXIT_ERROR)
    return wrapper


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _progress_bar(label: str):
    """A (callback, context) pair drawing a progress bar on stderr for long loads."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    progress = Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                        transient=True, console=_stderr_console())
    task = progress.add_task(label, total=None)

    def update(done: int, total: int) -> None:
        if total >= 100_000:  # small loads finish before a bar would be readable
            if not progress.live.is_started:
                progress.start()
            progress.update(task, completed=done, total=total)

    return update, progress


def _stderr_console():
    from rich.console import Console
    return Console(stderr=True)
