"""``semrob task``: record, edit, save, list, show, run, import and export tasks."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import click

from semrob import vocab
from semrob.cli_common import (_fail_cleanly, _kb_path, _open, check_name, counted, is_remote,
                               write_outputs)
from semrob.errors import TaskError, ValidationError

DRAFT_FILE = "task-draft.json"


def _pairs(items: tuple[str, ...], option: str) -> dict[str, str]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise ValidationError(f"expected ROLE=VALUE, not {item!r}", where=option)
        if key.strip() in out:  # the later would silently win
            raise ValidationError(f"role {key.strip()!r} is given twice", where=option)
        out[key.strip()] = value.strip()
    return out


# --- the draft of a recording, kept beside the knowledge base between commands ---------------
def _draft_path(ctx) -> Path:
    return _kb_path(ctx) / DRAFT_FILE


def _read_draft(ctx):
    from semrob.tasks.model import Provenance, Step, Task
    path = _draft_path(ctx)
    if not path.is_file():
        raise TaskError("no task is being recorded; start one with `semrob task start NAME`",
                        where=str(path))
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        steps = tuple(Step(s["activity"], tuple(tuple(r) for r in s["roles"]), s["hand"],
                           s["start"], s["end"]) for s in doc["steps"])
        return Task(doc["name"], steps, tuple(map(tuple, doc["before"])),
                    tuple(map(tuple, doc["together"])), Provenance(**doc["provenance"]))
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise TaskError(f"the recording draft is unreadable ({type(exc).__name__}: {exc}); "
                        "`semrob task stop --discard` throws it away", where=str(path)) from None


def _write_draft(ctx, task) -> None:
    write_outputs({_draft_path(ctx): json.dumps(asdict(task), indent=1)})


def _check_new(store, name: str, new_version: bool) -> None:
    from semrob.errors import DuplicateTaskError
    if store.exists(name) and not new_version:
        raise DuplicateTaskError(f"a task named {name!r} exists already (pass --new-version "
                                 "to save another version of it)", where=name)


@click.group()
def task() -> None:
    """Named tasks in the knowledge base: record, edit, retrieve, run (method §1, §5)."""


@task.command()
@click.argument("name")
@click.option("--new-version", is_flag=True, help="NAME exists: save the recording as its next "
              "version.")
@click.pass_context
@_fail_cleanly
def start(ctx, name, new_version) -> None:
    """Start recording a task; `task add` steps, then `task stop` saves it."""
    from semrob.tasks.model import Provenance, Task
    from semrob.tasks.store import TaskStore
    vocab.task_graph(name)
    with _open(ctx) as kb:
        _check_new(TaskStore(kb), name, new_version)
        if _draft_path(ctx).is_file():
            raise TaskError(f"task {_read_draft(ctx).name!r} is being recorded; stop it first",
                            where=name)
        _write_draft(ctx, Task(name, (), provenance=Provenance()))
    click.echo(f"recording {name}")


@task.command()
@click.argument("activity")
@click.argument("roles", nargs=-1)
@click.option("--hand", type=click.Choice(["left_hand", "right_hand"]),
              help="The hand that does the step.")
@click.pass_context
@_fail_cleanly
def add(ctx, activity, roles, hand) -> None:
    """Add a step to the task being recorded: ACTIVITY [ROLE=CLASS_OR_OBJECT...]."""
    from dataclasses import replace
    from semrob.tasks.model import Step, role_name
    draft = _read_draft(ctx)
    with _open(ctx, read_only=True) as kb:
        activity_iri = kb.require_class(activity, kind_of=vocab.ACTION)
        reaching = kb.subsumes(activity_iri, vocab.SEMROB + "Reach")
        values = {role_name(key, reaching=reaching): _role_value(kb, value)
                  for key, value in _pairs(roles, "ROLE=VALUE").items()}
    step = Step(activity_iri, tuple(sorted(values.items())), hand)
    n = len(draft.steps)
    draft = replace(draft, steps=draft.steps + (step,),
                    before=draft.before + (((n - 1, n),) if n else ()))
    _write_draft(ctx, draft)
    click.echo(f"step {n}: {_step_text(step)}")


def _role_value(kb, value: str) -> str:
    """A class IRI (an open role) or an individual IRI (a bound one)."""
    from semrob.errors import UnknownTermError
    iri = vocab.expand(value)
    if iri in kb.taxonomy or kb.taxonomy.types_of(iri):
        return iri
    raise UnknownTermError(f"{value!r} is neither a class nor an individual of the knowledge "
                           "base", where=value)


@task.command()
@click.option("--discard", is_flag=True, help="Throw the recording away instead of saving.")
@click.pass_context
@_fail_cleanly
def stop(ctx, discard) -> None:
    """Stop recording and save the task (one transaction)."""
    from semrob.tasks.store import TaskStore
    if discard:  # even a draft that no longer reads can be thrown away
        path = _draft_path(ctx)
        if not path.is_file():
            raise TaskError("no task is being recorded", where=str(path))
        try:
            name = _read_draft(ctx).name
        except TaskError:
            name = "the unreadable draft"
        path.unlink()
        click.echo(f"discarded {name}")
        return
    draft = _read_draft(ctx)
    if not draft.steps:
        raise TaskError(f"task {draft.name!r} has no steps; `task add` some, or --discard",
                        where=draft.name)
    with _open(ctx) as kb:
        saved = TaskStore(kb).save(draft)
    _draft_path(ctx).unlink()
    click.echo(f"saved {saved.name} version {saved.version} ({counted(len(saved.steps), 'step')})")


@task.command()
@click.argument("name")
@click.option("--from", "demo", type=click.Path(path_type=Path), required=True,
              help="Demonstration folder to perceive and recognise.")
@click.option("--model", "model_path", type=click.Path(path_type=Path), required=True,
              help="Activity model (from `semrob activity learn`).")
@click.option("--start", type=float, help="Start mark on the demonstration's timeline (s).")
@click.option("--end", type=float, help="End mark (s).")
@click.option("--keep-classes", is_flag=True,
              help="Keep the perceived classes (Orange) instead of the model's level.")
@click.option("--new-version", is_flag=True, help="NAME exists: save as its next version.")
@click.pass_context
@_fail_cleanly
def record(ctx, name, demo, model_path, start, end, keep_classes, new_version) -> None:
    """Perceive, recognise and record a demonstration as a task, in one go."""
    import math
    from semrob.datasets.demonstration import check_folder
    from semrob.learn.activity import ActivityRecogniser
    from semrob.tasks.store import TaskStore
    from semrob.workflows.tasks import record_demonstration
    for option, value in (("--start", start), ("--end", end)):
        if value is not None and not math.isfinite(value):
            raise ValidationError(f"{value} is not a time (seconds on the demonstration's "
                                  "timeline)", where=option)
    check_folder(demo)  # before the knowledge base is opened
    model = ActivityRecogniser.load(model_path)
    with _open(ctx) as kb:
        from semrob.workflows.activity import check_model
        check_model(kb, model, where=str(model_path))
        store = TaskStore(kb)
        _check_new(store, name, new_version)
        recorded = record_demonstration(kb, model, demo, name, start=start, end=end,
                                        generalise=not keep_classes,
                                        model_name=str(model_path.resolve()))
        saved = store.save(recorded)
    _echo_task(saved)


@task.command()
@click.argument("name", required=False)
@click.option("--delete", "deletions", type=int, multiple=True, help="Delete step K.")
@click.option("--move", "moves", multiple=True, help="K:J moves step K to position J.")
@click.option("--relabel", "relabels", multiple=True, help="K=ACTIVITY relabels step K.")
@click.pass_context
@_fail_cleanly
def edit(ctx, name, deletions, moves, relabels) -> None:
    """Edit the recording (no NAME) or a saved task (saved as its next version)."""
    from semrob.tasks.store import TaskStore
    if not (deletions or moves or relabels):
        raise ValidationError("nothing to edit: give --delete, --move or --relabel",
                              where="task edit")
    twice = sorted({k for k in deletions if deletions.count(k) > 1})
    if twice:  # the second would delete the step that moved into its place
        raise ValidationError(f"step {twice[0]} is given twice", where="--delete")
    with _open(ctx) as kb:
        store = TaskStore(kb)
        task_ = store.get(name) if name else _read_draft(ctx)
        # Applied in the order: relabel, move, delete (highest first, so numbers stay put).
        for item in relabels:
            k, sep, activity = item.partition("=")
            if not sep or not k.strip().isdigit():
                raise ValidationError(f"expected K=ACTIVITY, not {item!r}", where="--relabel")
            task_ = task_.relabelled(int(k), kb.require_class(activity, kind_of=vocab.ACTION))
        for item in moves:
            k, sep, j = item.partition(":")
            if not sep or not k.strip().isdigit() or not j.strip().isdigit():
                raise ValidationError(f"expected K:J, not {item!r}", where="--move")
            task_ = task_.moved(int(k), int(j))
        for k in sorted(deletions, reverse=True):
            task_ = task_.without(k)
        if name:
            if not task_.steps:
                raise TaskError(f"task {name!r} would have no steps; `task delete` removes a "
                                "task", where="task edit")
            task_ = store.save(task_)
    if not name:
        _write_draft(ctx, task_)
    _echo_task(task_)


def _step_text(step) -> str:
    roles = ", ".join(f"{r}={vocab.compact(v)}" for r, v in step.roles)
    hand = f" on {step.hand}" if step.hand else ""
    return f"{vocab.compact(step.activity)}({roles}){hand}"


def _echo_task(task_) -> None:
    head = f"{task_.name}" + (f" version {task_.version}" if task_.version else " (draft)")
    click.echo(head)
    for k, step in enumerate(task_.steps):
        click.echo(f"  {k}: {_step_text(step)}")
    # A step before the next on the same hand is what the list shows already: left unsaid.
    shown = [(i, j) for i, j in task_.before
             if j != i + 1 or task_.steps[i].hand != task_.steps[j].hand]
    extra = [f"{i} before {j}" for i, j in shown] + [f"{i} with {j}" for i, j in task_.together]
    if extra:
        unsaid = len(task_.before) - len(shown)
        click.echo("  constraints: " + ", ".join(extra) + (
            f" (and {unsaid} of a step before the next on one hand)" if unsaid else ""))


@task.command("list")
@click.option("--involving",
              help="Only tasks with a step whose activity, or a role's class or bound "
                   "individual, is of this class (by subsumption).")
@click.option("--recent", type=click.IntRange(min=1), help="Only the N most recently saved.")
@click.pass_context
@_fail_cleanly
def list_(ctx, involving, recent) -> None:
    """The saved tasks, one per line: name, version, steps, when saved."""
    from semrob.tasks.store import TaskStore
    if involving is not None:
        check_name(involving, "--involving")
    with _open(ctx, read_only=True) as kb:
        store = TaskStore(kb)
        rows = store.recent(recent) if recent else store.list()
        if involving:
            keep = set(store.involving(involving))
            rows = [r for r in rows if r.name in keep]
    for r in rows:
        click.echo(f"{r.name}\tv{r.version}\t{counted(r.steps, 'step')}\t{r.saved_at or ''}")


@task.command()
@click.argument("name")
@click.option("--version", type=int, help="An earlier version.")
@click.option("--format", "fmt", type=click.Choice(["text", "json", "prolog", "turtle"]),
              default="text", show_default=True)
@click.pass_context
@_fail_cleanly
def show(ctx, name, version, fmt) -> None:
    """One task: its steps, roles and constraints (json and turtle: its provenance too)."""
    from semrob.tasks.store import TaskStore
    with _open(ctx, read_only=True) as kb:
        task_ = TaskStore(kb).get(name, version=version)
        if fmt == "turtle":
            import pyoxigraph as ox
            from semrob.tasks.rdf import task_quads
            from semrob.vocab import PREFIXES
            triples = [ox.Triple(q.subject, q.predicate, q.object) for q in task_quads(task_)]
            # Without task: as a prefix: its local names hold '/', which Turtle escapes.
            prefixes = {k: v for k, v in PREFIXES.items() if k != "task"}
            click.echo(ox.serialize(triples, format=ox.RdfFormat.TURTLE,
                                    prefixes=prefixes).decode(), nl=False)
            return
    if fmt == "json":
        click.echo(json.dumps(asdict(task_), indent=2))
    elif fmt == "prolog":
        click.echo(_prolog_text(task_), nl=False)
    else:
        _echo_task(task_)


def _prolog_text(task_) -> str:
    """The task as the facts ``task/1``, ``task_step/3``, ``task_role/4`` and friends give."""
    from semrob.prolog import terms
    from semrob.tasks.rdf import HAND_CLASS
    name = terms.atom(task_.name)
    # Each predicate's clauses together, so swipl loads the file without discontiguity warnings.
    steps = [f"task_step({name}, {k}, {terms.atom(step.activity)})."
             for k, step in enumerate(task_.steps)]
    roles = [f"task_role({name}, {k}, {role}, {terms.atom(value)})."
             for k, step in enumerate(task_.steps)
             for role, value in (*step.roles,
                                 *((("hand", HAND_CLASS[step.hand]),) if step.hand else ()))]
    lines = [f"task({name}).", *steps, *roles,
             *(f"task_before({name}, {i}, {j})." for i, j in task_.before),
             *(f"task_together({name}, {i}, {j})." for i, j in task_.together)]
    return "\n".join(lines) + "\n"


@task.command()
@click.argument("old")
@click.argument("new")
@click.pass_context
@_fail_cleanly
def rename(ctx, old, new) -> None:
    """Give a task, with all its versions, another name."""
    from semrob.tasks.store import TaskStore
    try:
        recording = (_read_draft(ctx).name if not is_remote(ctx) and _draft_path(ctx).is_file()
                     else None)  # an endpoint has no draft beside it
    except TaskError:
        recording = None  # a draft that no longer reads names nothing
    if recording == new:
        raise TaskError(f"task {new!r} is being recorded; stop or discard that recording "
                        "first", where=new)
    with _open(ctx) as kb:
        TaskStore(kb).rename(old, new)
    click.echo(f"renamed {old} to {new}")


@task.command()
@click.argument("name")
@click.pass_context
@_fail_cleanly
def delete(ctx, name) -> None:
    """Delete a task and its earlier versions."""
    from semrob.tasks.store import TaskStore
    with _open(ctx) as kb:
        TaskStore(kb).delete(name)
    click.echo(f"deleted {name}")


@task.command()
@click.argument("name")
@click.option("--bind", "bindings", multiple=True,
              help="ROLE=OBJECT, e.g. something=orange_1 or somewhere=semrob:Box.")
@click.option("--scene", type=click.Path(path_type=Path),
              help="A demonstration folder whose objects form the perceived scene.")
@click.option("--fail", "failures", type=int, multiple=True,
              help="Simulate a failure of step K's primitive.")
@click.pass_context
@_fail_cleanly
def run(ctx, name, bindings, scene, failures) -> None:
    """Instantiate a task and run it on the simulated robot; print the execution log."""
    from semrob.errors import ExecutionError
    from semrob.tasks.execution import SimulatedExecutor, instantiate
    from semrob.tasks.store import TaskStore
    from semrob.workflows.tasks import scene_of
    with _open(ctx, read_only=True) as kb:
        task_ = TaskStore(kb).get(name)
        objects = scene_of(kb, scene) if scene else {}
        plan = instantiate(kb, task_, _pairs(bindings, "--bind"), scene=objects)
    for k in failures:
        if not 0 <= k < len(task_.steps):
            raise ValidationError(f"task {name!r} has no step {k} (steps 0-"
                                  f"{len(task_.steps) - 1})", where="--fail")
    for action in plan.actions:
        click.echo(f"step {action.step}: {action.text()}")
    log = SimulatedExecutor(fail=failures).run(plan)
    for event in log.events:
        click.echo(event.text())
    if not log.ok:
        raise ExecutionError(f"step {log.failed[0]} failed; {len(log.skipped)} step(s) "
                             "depending on it were skipped", where=name)


@task.command("import-plan")
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--plan", "plan_iri", required=True, help="The plan class, e.g. "
              "'http://knowrob.org/kb/pancake-making.owl#MakingPancakes'.")
@click.option("--catalog", type=click.Path(path_type=Path), help="OASIS catalog for imports.")
@click.option("--name", help="Task name (default: the plan's local name).")
@click.option("--new-version", is_flag=True, help="The name exists: save as its next version.")
@click.pass_context
@_fail_cleanly
def import_plan(ctx, files, plan_iri, catalog, name, new_version) -> None:
    """Import a KnowRob plan class (subAction steps, orderings) as a task."""
    from semrob.tasks.store import TaskStore
    from semrob.workflows.tasks import import_plan as read
    if name is not None and not name.strip():  # '' would quietly fall back to the plan's name
        raise ValidationError("an empty name cannot name a task", where="--name")
    task_, total = read(files, plan_iri, catalog=catalog, name=name)
    with _open(ctx) as kb:
        store = TaskStore(kb)
        _check_new(store, task_.name, new_version)
        saved = store.save(task_)
    _echo_task(saved)
    click.echo(f"order: {'total' if total else 'partial'}")


@task.command("export-plan")
@click.argument("name")
@click.option("--out", type=click.Path(path_type=Path), required=True,
              help="RDF/XML file to write the plan class to.")
@click.pass_context
@_fail_cleanly
def export_plan(ctx, name, out) -> None:
    """Write a task as a KnowRob-style plan class in RDF/XML."""
    from semrob.tasks.store import TaskStore
    from semrob.workflows.tasks import export_plan as to_plan
    with _open(ctx, read_only=True) as kb:
        data = to_plan(TaskStore(kb).get(name))
    write_outputs({out: data})
    click.echo(str(out))
