"""Imports done once in the fork server that planner child processes are forked from.

Importing unified-planning and its engine packages takes seconds; forked from a server that
has done it, each planner process starts in milliseconds, and still shares nothing with
the process that asked for the run.
"""

from __future__ import annotations

import kitpipe.pddl  # noqa: F401  (reads the PDDL in the child)
from kitpipe.pipeline import child  # noqa: F401
from kitpipe.pipeline.up_engines import _environment

_environment()
