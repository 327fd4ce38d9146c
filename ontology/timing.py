"""Fixed times of a robot's actions that do not come from its travel, in seconds.

They are the evaluator's (``viewer/simulation.py``), kept here, in the first stage, so that
the stages before the viewer (the temporal PDDL variant's action durations) use the same
numbers without importing it; a test checks that the two stay equal.
"""

from __future__ import annotations

#: opening or closing the gripper, or the tool changer (the evaluator's GRIPPER_ACTION_TIME)
GRIPPER_ACTION_TIME_S = 0.2
