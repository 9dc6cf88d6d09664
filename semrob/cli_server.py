"""``semrob serve``: the knowledge base over HTTP (SPARQL, JSON Prolog, tasks, a web page)."""

from __future__ import annotations

import signal

import click

from semrob.cli_common import _fail_cleanly, _open, kb_label

# How long a request in progress may take to finish once the server is told to stop.
STOP_GRACE_SECONDS = 30.0


@click.command()
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to listen on (127.0.0.1: this machine only).")
@click.option("--port", type=click.IntRange(min=0, max=65535), default=8000, show_default=True,
              help="Port to listen on (0: any free one, printed).")
@click.option("--read-only", is_flag=True,
              help="Refuse SPARQL updates, and open the knowledge base read-only, so other "
                   "commands that only read may run beside the server.")
@click.pass_context
@_fail_cleanly
def serve(ctx: click.Context, host: str, port: int, read_only: bool) -> None:
    """Serve the knowledge base over HTTP until interrupted: /sparql, /prolog/..., /tasks, /."""
    from semrob.prolog.engine import get_engine
    from semrob.server.app import serve as make_server

    # Requests run on threads: the Prolog engine gets a thread of its own before anything
    # asks it (an engine started inline answers only the thread that started it).
    engine = get_engine(threaded=True)
    # SIGTERM (a service manager, a test) stops it as Ctrl-C does.
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        with _open(ctx, read_only=read_only) as kb:
            server = make_server(kb, host, port, read_only=read_only)
            try:
                click.echo(f"serving {kb_label(ctx)} on {server.url} "
                           f"(SPARQL at {server.url}/sparql)", err=True)
                click.echo(server.url)
                server.serve_forever(poll_interval=0.2)
            except KeyboardInterrupt:
                pass
            finally:
                server.server_close()
                # A request still at work on the knowledge base finishes before it is closed.
                if server.kb_lock.acquire(timeout=STOP_GRACE_SECONDS):
                    server.kb_lock.release()
    except KeyboardInterrupt:  # before the server was up: nothing to stop but the engine
        pass
    finally:
        engine.close()


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt
