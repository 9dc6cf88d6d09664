"""The ``semrob`` command line: every subcommand calls the Python API and nothing else.

Every failure is one line on stderr (``semrob: error: WHERE: WHAT``) and a non-zero exit; a
failed command leaves the knowledge base as it was.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import click

from semrob import vocab
from semrob.errors import ValidationError
from semrob.staging import part_path
from semrob.kb.transport import DEFAULT_TIMEOUT, MAX_TIMEOUT
from semrob.cli_activity import activity, evaluate, label
from semrob.cli_task import task
from semrob.cli_behaviour import behaviour
from semrob.cli_learn import c45
from semrob.cli_server import serve
from semrob.cli_perception import datasets, perceive
from semrob.cli_common import (DEFAULT_KB, EXIT_ERROR, EXIT_USAGE, _fail_cleanly, _kb_path,
                               _open, _progress_bar, _stderr_console, check_name, counted,
                               is_remote, kb_label)


def _a_number(value: float, param: click.Parameter) -> float:
    """The value, unless it is NaN (which click's ranges let through: it fails no bound)."""
    if math.isnan(value):
        raise click.BadParameter("nan is not a number of seconds", param=param)
    return value


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--kb", "kb", envvar="SEMROB_KB", default=DEFAULT_KB, show_default=True,
              help="Knowledge-base directory, or the URL of a SPARQL 1.1 query endpoint "
                   "(or set $SEMROB_KB).")
@click.option("--update-url", envvar="SEMROB_UPDATE_URL", metavar="URL",
              help="The SPARQL update endpoint, when --kb is a URL [default: its /query made "
                   "/update, else the same URL].")
@click.option("--timeout", envvar="SEMROB_TIMEOUT", metavar="SECONDS", default=DEFAULT_TIMEOUT,
              show_default=True, type=click.FloatRange(min=0, min_open=True, max=MAX_TIMEOUT),
              callback=lambda ctx, param, value: _a_number(value, param),
              help="How long to wait for a SPARQL endpoint's answer, when --kb is a URL.")
@click.version_option(package_name="semrob")
@click.pass_context
def cli(ctx: click.Context, kb: str, update_url: str | None, timeout: float) -> None:
    """semrob: a knowledge base and semantic reasoning engine for robots that learn from people."""
    ctx.ensure_object(dict)
    ctx.obj["kb"] = kb
    ctx.obj["update_url"] = update_url
    ctx.obj["timeout"] = timeout
    if not is_remote(ctx):
        # Given on the command line for a folder, an endpoint's option is a mistake (set in
        # the environment, it may serve other commands, and is let be).
        for name in ("update_url", "timeout"):
            if ctx.get_parameter_source(name) is click.core.ParameterSource.COMMANDLINE:
                raise click.UsageError(f"--{name.replace('_', '-')} is for a SPARQL endpoint, "
                                       f"and --kb names a folder ({kb})", ctx=ctx)


@cli.command()
@click.option("--empty", is_flag=True, help="Do not load semrob's ontology.")
@click.pass_context
@_fail_cleanly
def init(ctx: click.Context, empty: bool) -> None:
    """Create a knowledge base (with semrob's ontology and KnowRob alignment)."""
    from semrob.kb.knowledge_base import MARKER
    if is_remote(ctx):
        _init_endpoint(ctx, empty)
        return
    path = _kb_path(ctx)
    if (path / MARKER).is_file():
        raise ValidationError("a knowledge base already exists here", where=str(path))
    with _open(ctx, create=True) as kb:
        if not empty:
            report = kb.load_semrob_ontology()
            click.echo(f"created {path} with {len(kb)} triples ({', '.join(report.ontologies)})")
        else:
            click.echo(f"created empty knowledge base {path}")


def _init_endpoint(ctx: click.Context, empty: bool) -> None:
    """A SPARQL endpoint needs no creating: semrob's ontology is loaded into it, once."""
    from semrob import vocab
    with _open(ctx) as kb:
        if vocab.SEMROB_ONTOLOGY in kb.ontologies():
            raise ValidationError("the endpoint already holds semrob's ontology",
                                  where=kb_label(ctx))
        if empty:
            click.echo(f"nothing to do: {kb_label(ctx)} is a SPARQL endpoint, which needs no "
                       "creating")
            return
        before = len(kb)  # the endpoint may hold other data; its files repeat some triples
        report = kb.load_semrob_ontology()
        click.echo(f"loaded semrob's ontology into {kb_label(ctx)}: {len(kb) - before} triples "
                   f"({', '.join(report.ontologies)})")


@cli.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--catalog", type=click.Path(path_type=Path),
              help="OASIS XML catalog mapping imported IRIs to local files.")
@click.option("--graph", default=vocab.GRAPH_ASSERTED, show_default=True,
              help="Named graph to load into.")
@click.option("--replace", is_flag=True,
              help="Make --graph hold exactly what the files say: an edited file loaded again "
                   "takes the place of its earlier version there.")
@click.pass_context
@_fail_cleanly
def load(ctx: click.Context, files: tuple[Path, ...], catalog: Path | None, graph: str,
         replace: bool) -> None:
    """Load ontology files (RDF/XML, Turtle, N-Triples, OWL/XML...) with their imports."""
    graph_iri = vocab.expand(graph)
    with _open(ctx) as kb:
        update, progress = _progress_bar("loading")
        before = len(kb)
        try:
            report = kb.load(files, catalog=catalog, graph=graph_iri, replace=replace,
                             progress=update)
        finally:
            if progress.live.is_started:  # stopping a bar never drawn prints a blank line
                progress.stop()
        # Files repeat one another's triples (declarations, imports): say what was new too.
        into = ", ".join(vocab.compact(g) for g in [graph_iri] + [
            g for g in report.graphs if g != graph_iri])
        change = (f"{len(kb) - before:+d} in all" if replace
                  else f"{len(kb) - before} new")
        files = counted(len(report.documents), "file")
        click.echo(f"loaded {report.quads} triples from {files} into "
                   f"{into} ({change})")
        for path in report.documents:
            click.echo(f"  {path}")
        for iri in report.changed:
            mend = ("load it again with --replace to keep only what it says now"
                    if graph_iri != vocab.GRAPH_ASSERTED else "load an ontology you edit into "
                    "a graph of its own (--graph NAME), then again with --replace")
            click.echo(f"note: {vocab.compact(graph_iri)} held <{iri}> already, and its file "
                       "now says something more: what the earlier version said stays beside "
                       f"it; {mend}", err=True)


QUERY_FORMATS = ["table", "json", "csv", "tsv", "xml", "turtle", "ntriples", "rdfxml"]


@cli.command()
@click.argument("sparql")
@click.option("--format", "fmt", type=click.Choice(QUERY_FORMATS), default="table",
              show_default=True)
@click.pass_context
@_fail_cleanly
def query(ctx: click.Context, sparql: str, fmt: str) -> None:
    """Run a SPARQL 1.1 query (SELECT, ASK, CONSTRUCT, DESCRIBE) or update."""
    from semrob.kb.sparql import is_update
    from semrob.kb.store import RdfSyntax, ResultFormat
    with _open(ctx, read_only=not is_update(sparql)) as kb:
        if is_update(sparql):
            if fmt not in ("table", "json"):
                raise ValidationError(f"an update gives no result to write as {fmt} (use "
                                      "table or json)", where="--format")
            before, inferred = len(kb), kb.has_inferences
            kb.update(sparql)
            if inferred and not kb.has_inferences:
                click.echo("note: the update may have taken something away, so graph:inferred "
                           "was emptied with it; run `semrob reason` to infer again", err=True)
            if fmt == "json":
                click.echo(json.dumps({"update": "ok", "quads_before": before,
                                       "quads_after": len(kb)}))
            else:
                click.echo(f"ok: {before} -> {len(kb)} quads")
            return
        if fmt == "table":
            _print_table(kb.query(sparql))
            return
        target = (ResultFormat(fmt) if fmt in ("json", "csv", "tsv", "xml") else RdfSyntax(fmt))
        data = kb.query_serialized(sparql, target)
        # JSON and XML results (and a CSV/TSV or RDF/XML answer) end without a newline: the
        # shell prompt would follow on the same line.
        if data and not data.endswith(b"\n"):
            data += b"\n"
        sys.stdout.buffer.write(data)
        sys.stdout.flush()


def _print_table(result) -> None:
    from semrob.kb.oxigraph_store import serialize_triples
    from semrob.kb.store import RdfSyntax
    if result.kind == "ask":
        click.echo("true" if result.boolean else "false")
        return
    if result.kind == "graph":
        sys.stdout.buffer.write(serialize_triples(result.triples, RdfSyntax.TURTLE))
        return
    rows = [[_show(t) for t in row] for row in result.rows]
    widths = [max([len(v)] + [len(r[i]) for r in rows]) for i, v in enumerate(result.variables)]
    click.echo("  ".join(v.ljust(w) for v, w in zip(result.variables, widths)).rstrip())
    for r in rows:
        click.echo("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
    click.echo(f"({counted(len(rows), 'row')})", err=True)


def _show(term) -> str:
    import pyoxigraph as ox
    if term is None:
        return ""
    if isinstance(term, ox.NamedNode):
        return vocab.compact(term.value)
    if isinstance(term, ox.Literal):
        return term.value
    return str(term)


@cli.command(short_help="Ask a Prolog goal over the knowledge base.")
@click.argument("goal")
@click.option("--limit", type=click.IntRange(min=0), default=100, show_default=True,
              help="At most this many solutions.")
@click.option("--time-limit", type=click.FloatRange(min=0), default=10.0, show_default=True,
              help="Seconds before the goal is stopped (0: no limit).")
@click.option("--safe", is_flag=True, help="Refuse goals outside the sandbox (no I/O, no shell).")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
              show_default=True)
@click.pass_context
@_fail_cleanly
def ask(ctx: click.Context, goal: str, limit: int, time_limit: float, safe: bool,
        fmt: str) -> None:
    """Ask a Prolog goal over the knowledge base (e.g. "subclass_of(semrob:'Bread', C)")."""
    with _open(ctx, read_only=True) as kb:
        answers = kb.ask(goal, limit=limit, time_limit=time_limit or None, safe=safe)
    if fmt == "json":
        click.echo(json.dumps({"answers": answers.solutions, "truncated": answers.truncated}))
        return
    if not answers:
        click.echo("false")
    for solution in answers:
        click.echo(", ".join(f"{k} = {_show_json(v)}" for k, v in solution.items()) or "true")
    if answers.truncated:
        click.echo(f"(stopped after {limit} solutions)", err=True)


def _show_json(value) -> str:
    if isinstance(value, str):
        return vocab.compact(value)
    if isinstance(value, dict) and "functor" in value:
        return f"{value['functor']}({', '.join(_show_json(a) for a in value['args'])})"
    if isinstance(value, dict) and "var" in value:
        return "_"
    if isinstance(value, list):
        return "[" + ", ".join(_show_json(v) for v in value) + "]"
    return json.dumps(value)


@cli.command()
@click.argument("names", nargs=-1, metavar="[SUB SUPER]")
@click.option("--pairs", type=click.Path(path_type=Path),
              help="Tab-separated sub<TAB>super lines (a header line allowed); '-' for stdin.")
@click.pass_context
@_fail_cleanly
def subsumes(ctx: click.Context, names: tuple[str, ...], pairs: Path | None) -> None:
    """Print true when SUB is SUPER or a subclass of it, else false.

    With --pairs instead of SUB SUPER: one such line per pair, in order.
    """
    if pairs is None:
        if len(names) != 2:
            raise ValidationError("give SUB and SUPER, or --pairs FILE", where="subsumes")
        sub, sup = check_name(names[0], "SUB"), check_name(names[1], "SUPER")
        with _open(ctx, read_only=True) as kb:
            for name, iri in zip(names, (sub, sup)):
                if iri not in kb.taxonomy:
                    click.echo(f"semrob: note: {name} is not a class in the knowledge base",
                               err=True)
            click.echo("true" if kb.subsumes(sub, sup) else "false")
        return
    if names:
        raise ValidationError("give either SUB SUPER or --pairs, not both", where="subsumes")
    rows, numbers = _read_pairs(pairs)
    with _open(ctx, read_only=True) as kb:
        answers = kb.subsumes_pairs(rows)
        _note_unknown_classes(kb, rows, numbers, pairs)
    out = sys.stdout
    out.write("".join("true\n" if a else "false\n" for a in answers))
    out.flush()


# Beyond this many, the names the knowledge base does not know are counted, not listed.
_NOTES_LISTED = 10


def _note_unknown_classes(kb, rows: list[tuple[str, str]], numbers: list[int],
                          path: Path) -> None:
    """A note on stderr for each name of the pairs that is no class (answered false), at the
    first line giving it."""
    names = {name for pair in rows for name in pair}
    unknown = {name for name in names if name not in kb.taxonomy}
    if not unknown:
        return
    first: dict[str, int] = {}
    for pair, number in zip(rows, numbers):
        for name in pair:
            if name in unknown:
                first.setdefault(name, number)
    ordered = sorted(first, key=first.get)
    for name in ordered[:_NOTES_LISTED]:
        click.echo(f"semrob: note: {path}:{first[name]}: {vocab.compact(name)} is not a class "
                   "in the knowledge base", err=True)
    if len(ordered) > _NOTES_LISTED:
        click.echo(f"semrob: note: {path}: {len(ordered) - _NOTES_LISTED} more names are not "
                   "classes in the knowledge base", err=True)


def _read_pairs(path: Path) -> tuple[list[tuple[str, str]], list[int]]:
    """The (sub, super) IRIs of a pairs file, and the line of each."""
    try:
        text = (sys.stdin.buffer.read() if str(path) == "-" else path.read_bytes()
                ).decode("utf-8")
    except OSError as exc:
        raise ValidationError(f"cannot read pairs: {exc.strerror}", where=str(path)) from exc
    except UnicodeDecodeError as exc:
        raise ValidationError(f"the pairs are not UTF-8 text (byte {exc.start})",
                              where=str(path)) from None
    rows: list[tuple[str, str]] = []
    numbers: list[int] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.startswith("#"):
            continue
        fields = line.rstrip("\r").split("\t")
        if number == 1 and fields[0].strip().lower() in ("sub", "subclass", "child"):
            continue  # header
        if len(fields) < 2 or not fields[0].strip() or not fields[1].strip():
            raise ValidationError("expected sub<TAB>super", where=f"{path}:{number}")
        try:
            rows.append((vocab.expand(fields[0]), vocab.expand(fields[1])))
        except ValidationError as exc:
            raise ValidationError(exc.message, where=f"{path}:{number}") from exc
        numbers.append(number)
    return rows, numbers


@cli.command()
@click.option("--under", "under", required=True, help="List the classes below this one.")
@click.option("--full-iri", is_flag=True, help="Print full IRIs instead of prefixed names.")
@click.pass_context
@_fail_cleanly
def classes(ctx: click.Context, under: str, full_iri: bool) -> None:
    """List every class below a class (its subclasses at any depth)."""
    check_name(under, "--under")
    with _open(ctx, read_only=True) as kb:
        for iri in kb.descendants(under):
            click.echo(iri if full_iri else vocab.compact(iri))


# What `export` writes when no --format is given: what `load` reads from that extension (and
# for .pl, the Prolog facts, which only Prolog reads).
EXPORT_EXTENSIONS = {".ttl": "turtle", ".owl": "rdfxml", ".rdf": "rdfxml", ".xml": "rdfxml",
                     ".nt": "ntriples", ".nq": "nquads", ".trig": "trig", ".pl": "prolog"}


@cli.command()
@click.argument("out", type=click.Path(allow_dash=True))
@click.option("--format", "fmt", type=click.Choice(["turtle", "rdfxml", "ntriples", "nquads",
                                                    "trig", "prolog"]),
              help="Default: from OUT's extension (.ttl .owl .rdf .nt .nq .trig .pl), else "
                   "turtle. prolog: the semrob_kb fact module (closure, typings, triples) that "
                   "an exported rules module reads in a plain swipl.")
@click.option("--graph", help="Export only this named graph.")
@click.pass_context
@_fail_cleanly
def export(ctx: click.Context, out: str, fmt: str | None, graph: str | None) -> None:
    """Write the knowledge base (or one graph) to OUT ('-' for stdout)."""
    if out.endswith(("/", os.sep)):  # Path would drop the slash and write a file of that name
        raise ValidationError("names a folder; give the file to write", where=out)
    out = Path(out)
    fmt = fmt or EXPORT_EXTENSIONS.get(out.suffix.lower(), "turtle")
    if fmt == "prolog" and graph is not None:
        raise ValidationError("the Prolog facts are of the whole knowledge base; drop --graph",
                              where="--graph")
    with _open(ctx, read_only=True) as kb:
        if str(out) == "-":
            if fmt == "prolog":
                kb.write_prolog_facts(sys.stdout)
            else:
                _write_rdf(kb, sys.stdout.buffer, fmt, graph)
            sys.stdout.flush()
            return
        tmp = part_path(out)
        try:
            if fmt == "prolog":
                with tmp.open("w", encoding="utf-8") as text:
                    kb.write_prolog_facts(text)
            else:
                with tmp.open("wb") as fh:
                    _write_rdf(kb, fh, fmt, graph)
            tmp.replace(out)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise ValidationError(f"cannot write: {exc.strerror}", where=str(out)) from exc
        finally:
            tmp.unlink(missing_ok=True)
        click.echo(f"wrote {out}")


def _write_rdf(kb, fh, fmt: str, graph: str | None) -> None:
    from semrob.kb.store import RdfSyntax
    kb.export(fh, RdfSyntax(fmt), graph=graph)


@cli.command()
@click.option("--timeout", type=click.FloatRange(min=0.1), default=300.0, show_default=True,
              help="Seconds before the reasoner is stopped.")
@click.option("--memory-mb", type=click.IntRange(min=64), default=2000, show_default=True,
              help="Java heap limit for HermiT.")
@click.option("--property-values", is_flag=True,
              help="Infer the property assertions between individuals too (transitive "
                   "properties, property chains), which holds/3 then reads.")
@click.pass_context
@_fail_cleanly
def reason(ctx: click.Context, timeout: float, memory_mb: int, property_values: bool) -> None:
    """Classify with HermiT; what it infers goes into the inferred graph only."""
    with _open(ctx) as kb:
        with _stderr_console().status("HermiT is classifying..."):
            report = kb.reason(timeout=timeout, memory_mb=memory_mb,
                               property_values=property_values)
    click.echo(f"consistent: {len(report.triples)} inferred triples in "
               f"{vocab.compact(vocab.GRAPH_INFERRED)} ({report.seconds:.1f} s)")
    for iri in report.unsatisfiable:
        click.echo(f"unsatisfiable: {vocab.compact(iri)}")


@cli.command()
def doctor() -> None:
    """Print the versions of what semrob runs on, and how to install what is missing."""
    from semrob.doctor import checks
    missing = 0
    for check in checks():
        if check.version:
            click.echo(f"{check.name:<12} {check.version}")
        else:
            missing += check.required
            click.echo(f"{check.name:<12} MISSING  fix: {check.fix}")
    sys.exit(EXIT_ERROR if missing else 0)


@cli.command()
@click.option("--out", "--keep", "out", type=click.Path(path_type=Path),
              default=Path("semrob-demo"), show_default=True,
              help="Folder for the knowledge base, demonstrations, model, rules and figures.")
@_fail_cleanly
def demo(out: Path) -> None:
    """Run the main job end to end on a fresh knowledge base and print what it finds."""
    from semrob import demo as demo_module
    demo_module.prepare(out)
    demo_module.run(out, click.echo)


cli.add_command(behaviour)
cli.add_command(perceive)
cli.add_command(datasets)
cli.add_command(c45)
cli.add_command(activity)
cli.add_command(label)
cli.add_command(evaluate)
cli.add_command(task)
cli.add_command(serve)


# click 8.2 raises this for a bare group; click 8.1 prints the help itself.
_NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())


def main() -> None:
    """Entry point of the ``semrob`` console script."""
    try:
        code = cli.main(prog_name="semrob", standalone_mode=False)
    except _NO_ARGS_IS_HELP as exc:  # a bare group: its help, as asked
        click.echo(exc.ctx.get_help())
        sys.exit(0)
    except click.UsageError as exc:  # a bad option or argument: one line, as every error
        where = exc.ctx.command_path if exc.ctx is not None else "semrob"
        click.echo(f"semrob: error: {where}: {' '.join(exc.format_message().split())} "
                   "(--help lists the options)", err=True)
        sys.exit(EXIT_USAGE)
    except click.ClickException as exc:
        click.echo(f"semrob: error: {' '.join(exc.format_message().split())}", err=True)
        sys.exit(exc.exit_code)
    except (KeyboardInterrupt, click.Abort):
        click.echo("semrob: interrupted", err=True)
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
