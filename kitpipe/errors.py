"""The one error root of kitpipe and the family of each stage.

Every error carries, where known, the file (``path``), the line and column, and the name of
the object it concerns, so that the CLI can print one clear line.
"""

from __future__ import annotations

from pathlib import Path


class KitpipeError(Exception):
    """Root of every error kitpipe raises on purpose."""

    def __init__(
        self,
        message: str,
        *,
        path: str | Path | None = None,
        line: int | None = None,
        column: int | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.path = str(path) if path is not None else None
        self.line = line
        self.column = column
        self.name = name

    def __str__(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path
            if self.line is not None:
                where += f":{self.line}"
                if self.column is not None:
                    where += f":{self.column}"
            where += ": "
        named = f"{self.name}: " if self.name and self.name not in self.message else ""
        return f"{where}{named}{self.message}"


class UsageError(KitpipeError):
    """A command was called with arguments that do not fit together."""


class OntologyError(KitpipeError):
    """A workstation, ontology or goal file is malformed or inconsistent."""


class GoalError(OntologyError):
    """An order or goal that the workstation cannot meet."""


class DatabaseError(KitpipeError):
    """The pose database cannot be opened, read or updated."""


class PddlError(KitpipeError):
    """A PDDL domain or problem cannot be generated or read."""


class PlannerError(KitpipeError):
    """A planner cannot be found or configured (a failed search is a status, not this)."""


class InterpretationError(KitpipeError):
    """A plan cannot be turned into robot commands."""


class CrclParseError(KitpipeError):
    """A CRCL program file cannot be read at all."""


class ScoringFileError(KitpipeError):
    """A scoring file is malformed or invalid against scoreKitting.xsd."""


class EvaluationError(KitpipeError):
    """A program cannot be evaluated (a condition under which NIST's viewer stops)."""


class ViewerError(KitpipeError):
    """The viewer cannot start or render."""


class SequencingError(KitpipeError):
    """An assembly structure or precedence graph is malformed (cycle, unknown piece)."""
