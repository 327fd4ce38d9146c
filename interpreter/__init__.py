"""kitpipe.interpreter: plan steps + poses from the pose database → a CRCL program.

program = interpret(steps, store, workstation=ws, goal=goal)     # CrclProgram
result = interpret_plan(steps, store, workstation=ws, goal=goal)  # program + warnings

``store`` is a ``StateStore``: ``MemoryStore(ws)`` keeps the state in memory,
``DatabaseStore`` (``kitpipe.interpreter.db_store``) reads and updates kitpipe's pose database,
one transaction per plan action.
"""

from __future__ import annotations

from kitpipe.interpreter.interpret import (
    ActionInterpreter,
    Interpretation,
    interpret,
    interpret_plan,
)
from kitpipe.interpreter.settings import MotionSettings
from kitpipe.interpreter.state import MemoryStore, StateStore, StateView

__all__ = [
    "ActionInterpreter",
    "Interpretation",
    "MemoryStore",
    "MotionSettings",
    "StateStore",
    "StateView",
    "interpret",
    "interpret_plan",
]
