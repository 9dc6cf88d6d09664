"""What every ``semrob`` subcommand shares: the knowledge base option, one-line errors, progress."""

from __future__ import annotations

import contextlib
import functools
import io
import os
import shutil
import sys
from collections.abc import Iterable
from pathlib import Path

import click

from semrob.errors import SemrobError, ValidationError
from semrob.staging import kept_path, part_path

DEFAULT_KB = "./semrob-kb"
EXIT_ERROR = 1
EXIT_USAGE = 2


def is_remote(ctx: click.Context) -> bool:
    """Whether ``--kb`` names a SPARQL endpoint (an http:// or https:// URL), not a folder."""
    return ctx.obj["kb"].lower().startswith(("http://", "https://"))


def kb_label(ctx: click.Context) -> str:
    """``--kb`` as messages show it (an endpoint's password hidden)."""
    from semrob.kb.transport import without_password
    return without_password(ctx.obj["kb"])


def _kb_path(ctx: click.Context) -> Path:
    if is_remote(ctx):
        raise ValidationError("this command keeps files beside the knowledge base, so it needs "
                              "one on disk; --kb names a SPARQL endpoint", where=kb_label(ctx))
    return Path(ctx.obj["kb"])


def update_url(query_url: str, given: str | None) -> str:
    """The update endpoint: the one given, else the query endpoint's URL with a last
    ``/query`` made ``/update`` (as Oxigraph and Fuseki name theirs), else the same URL (as
    ``semrob serve``, Virtuoso and the SPARQL Protocol's single endpoint have it)."""
    if given:
        return given
    head, sep, tail = query_url.rpartition("/query")
    return head + "/update" + tail if sep and tail in ("", "/") else query_url


def _open(ctx: click.Context, *, create: bool = False, read_only: bool = False):
    """The knowledge base of ``--kb``: a command that only reads opens it ``read_only``, so
    that any number of them may run at once (while no command writes). A URL opens the
    endpoint there, read only through its query endpoint alone."""
    from semrob.kb.knowledge_base import KnowledgeBase
    from semrob.kb.transport import DEFAULT_TIMEOUT
    if is_remote(ctx):
        url = ctx.obj["kb"]
        return KnowledgeBase.connect(
            url, None if read_only else update_url(url, ctx.obj.get("update_url")),
            timeout=ctx.obj.get("timeout", DEFAULT_TIMEOUT))
    return KnowledgeBase.open(_kb_path(ctx), create=create, read_only=read_only)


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
        except OSError as exc:  # a path that cannot be read or written: say which, and why
            where = exc.filename if exc.filename is not None else "file system"
            click.echo(f"semrob: error: {where}: {_one_line(exc.strerror or str(exc))}",
                       err=True)
            sys.exit(EXIT_ERROR)
    return wrapper


def check_name(name: str, option: str) -> str:
    """The IRI of a name given with ``option``; a malformed name or an unknown prefix is one
    line naming the option (the name alone would not say which of several it was)."""
    from semrob import vocab
    try:
        return vocab.expand(name)
    except ValidationError as exc:
        raise type(exc)(exc.message, where=option) from None


def check_writable(path: Path) -> None:
    """Raise (one line naming ``path``) unless a file can be written there: not a folder, and
    in a folder that exists. Checked before any work, so a failure changes nothing."""
    if path.is_dir():
        raise IsADirectoryError(21, "is a directory", str(path))
    if not path.parent.is_dir():
        raise FileNotFoundError(2, "no such folder", str(path))


def check_distinct(paths: Iterable[Path]) -> None:
    """Raise (one line naming the file) if two of ``paths`` are one file, through ``..`` or
    links: written one after the other, the second would replace the first."""
    paths = list(paths)
    real = [os.path.realpath(path) for path in paths]
    if len(set(real)) != len(real):
        raise ValidationError("two outputs name the same file", where=str(next(
            p for p, r in zip(paths, real) if real.count(r) > 1)))


def check_figure(path: Path) -> None:
    """Raise (one line naming ``path``) unless its extension names a format matplotlib writes
    and a file can be written there; checked before any work, as :func:`check_writable`."""
    from matplotlib.backend_bases import FigureCanvasBase
    formats = FigureCanvasBase.get_supported_filetypes()
    # Without an extension matplotlib would write PATH.png, a file the user did not name.
    if path.suffix[1:].lower() not in formats:
        said = f"a {path.suffix} figure" if path.suffix else "a figure without an extension"
        raise ValidationError(f"cannot write {said}; the extension names the format: "
                              + ", ".join(f".{f}" for f in sorted(formats)), where=str(path))
    check_writable(path)


def figure_bytes(figure, path: Path) -> bytes:
    """A matplotlib figure drawn in the format ``path``'s extension names (see
    :func:`check_figure`), to be written with the other outputs, all or nothing."""
    buffer = io.BytesIO()
    try:
        figure.savefig(buffer, format=path.suffix[1:].lower())
    except (RuntimeError, ValueError, OSError) as exc:  # e.g. .pgf with no LaTeX installed
        raise ValidationError(f"cannot draw the figure: {exc}", where=str(path)) from None
    return buffer.getvalue()


@contextlib.contextmanager
def staged_outputs(texts: dict[Path, str | bytes]):
    """Write files all or nothing, and keep them so with the work of the block.

    Each is written to its part beside it (:mod:`semrob.staging`), then every one is moved into
    place, the file it replaces kept aside (a hard link) until the end. A file that cannot be
    written or replaced puts back those already moved; so does an error inside the block (the knowledge base
    refusing a graph), which therefore runs last, once the files are in place.
    """
    check_distinct(texts)
    for path in texts:
        check_writable(path)
    parts: dict[Path, Path] = {}
    kept: dict[Path, Path | None] = {}  # moved in → the earlier file, kept aside (None: none)
    try:
        for path, text in texts.items():
            parts[path] = part_path(path)  # before writing: cleaned if cut
            try:
                parts[path].write_bytes(text if isinstance(text, bytes)
                                        else text.encode("utf-8"))
            except OSError as exc:  # the part is ours: the user named the path
                raise OSError(exc.errno, exc.strerror, str(path)) from None
        for path, part in parts.items():
            try:
                aside = None
                if path.exists():
                    aside = kept_path(path)
                    aside.unlink(missing_ok=True)
                    try:
                        os.link(path, aside)
                    except OSError:  # a file system without hard links: a copy, then
                        shutil.copy2(path, aside)
                part.replace(path)
            except OSError as exc:
                if aside is not None:
                    aside.unlink(missing_ok=True)
                raise OSError(exc.errno, exc.strerror, str(path)) from None
            kept[path] = aside
        yield
    except BaseException:
        for path, aside in kept.items():  # best effort: each put back, or left new
            try:
                if aside is None:
                    path.unlink(missing_ok=True)
                else:
                    aside.replace(path)
            except OSError:
                pass
        for part in parts.values():
            part.unlink(missing_ok=True)
        raise
    for aside in kept.values():
        if aside is not None:
            aside.unlink(missing_ok=True)


def write_outputs(texts: dict[Path, str | bytes]) -> None:
    """Write files all or nothing (see :func:`staged_outputs`)."""
    with staged_outputs(texts):
        pass


def counted(n: int, noun: str) -> str:
    """``n`` and the noun, in the plural unless ``n`` is 1 ("1 step", "3 steps")."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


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
