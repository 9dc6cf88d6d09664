"""The one exception tree semrob raises across its seams.

Every error carries *what* failed and *where* (a file and line, an IRI, a goal), so that the CLI
can print one clear line and an API user can branch on the type.
"""

from __future__ import annotations


class SemrobError(Exception):
    """Root of every error semrob raises on purpose."""

    def __init__(self, message: str, *, where: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.where = where

    def __str__(self) -> str:
        return f"{self.where}: {self.message}" if self.where else self.message


# --- store -----------------------------------------------------------------------------------
class StoreError(SemrobError):
    """The triple store failed or refused an operation."""


class KnowledgeBasePathError(StoreError):
    """The knowledge-base path is unusable (a file, missing, or not a semrob knowledge base)."""


class StoreCorruptError(StoreError):
    """The triple store on disk is damaged (files missing or unreadable); it is never repaired."""


class KnowledgeBaseLockedError(StoreError):
    """Another process holds the knowledge base open for writing."""


class QueryError(StoreError):
    """A SPARQL query or update is malformed or failed to evaluate."""


class CapabilityError(StoreError):
    """The store backend does not offer the capability an operation needs."""


class StoreClosedError(StoreError):
    """The store was closed; open it again to use it."""


class EndpointError(StoreError):
    """A remote SPARQL endpoint could not be reached, or answered with a failure of its own;
    ``status`` is its HTTP status (None when no answer came)."""

    def __init__(self, message: str, *, where: str | None = None,
                 status: int | None = None) -> None:
        super().__init__(message, where=where)
        self.status = status


# --- parsing and loading ---------------------------------------------------------------------
class ParseError(SemrobError):
    """An RDF/OWL document (or a catalog) is malformed."""


class OntologyImportError(ParseError):
    """An owl:imports could not be followed (missing file, unresolvable IRI, cycle)."""


class UnresolvableImportError(OntologyImportError):
    """An imported IRI maps to no local file through the catalog."""


class ImportCycleError(OntologyImportError):
    """Documents import each other in a cycle."""


# --- names and validation --------------------------------------------------------------------
class ValidationError(SemrobError):
    """A value given by the user is not acceptable where it was given."""


class UnknownPrefixError(ValidationError):
    """A prefixed name uses a prefix semrob does not know."""


class InvalidNameError(ValidationError):
    """A name cannot be turned into an IRI."""


class UnknownTermError(ValidationError):
    """A name is well formed but the knowledge base has no such term."""


class NotFittedError(ValidationError):
    """A model was used before it was fitted or loaded."""


class DatasetError(ValidationError):
    """Input data (a feature file, a sensor log, a demonstration) is missing or unusable."""


# --- Prolog ----------------------------------------------------------------------------------
class PrologError(SemrobError):
    """The Prolog engine reported an error (an exception inside a goal, a failed consult)."""


class PrologUnavailableError(PrologError):
    """SWI-Prolog or pyswip is not installed or cannot start."""


class PrologSyntaxError(PrologError):
    """A goal or a file has a Prolog syntax error."""


class PrologTimeoutError(PrologError):
    """A goal ran past its time limit."""


class UnsafeGoalError(PrologError):
    """A goal calls something outside the safe set (shell, halt, file I/O...)."""


class PrologThreadError(PrologError):
    """The engine was called from a thread that does not own it."""


# --- reasoner --------------------------------------------------------------------------------
class ReasonerError(SemrobError):
    """The OWL reasoner failed."""


class JavaNotFoundError(ReasonerError):
    """No Java runtime, which HermiT needs."""


class InconsistentOntologyError(ReasonerError):
    """The ontology is inconsistent; ``explanation`` lists the facts involved."""

    def __init__(self, message: str, *, where: str | None = None,
                 explanation: list[str] | None = None) -> None:
        super().__init__(message, where=where)
        self.explanation = explanation or []


class ReasonerTimeoutError(ReasonerError):
    """The reasoner ran past its time or memory limit."""


# --- tasks -----------------------------------------------------------------------------------
class TaskError(SemrobError):
    """A task-store operation was refused."""


class UnknownTaskError(TaskError):
    """No task has that name."""


class DuplicateTaskError(TaskError):
    """A task with that name exists already."""


class UnknownRoleError(TaskError):
    """A step or binding names a role that does not exist."""


class BindingError(TaskError):
    """A binding's object does not fit the role's class."""


class PlanNotFoundError(TaskError):
    """The plan file has no plan with that IRI, or the plan has no steps."""


class OrderingCycleError(TaskError):
    """Ordering constraints between steps form a cycle."""


class ExecutionError(TaskError):
    """A simulated step failed while executing a task."""
