from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.ontology import Workstation, load_workstation
from kitpipe.ontology.goal import Goal, load_goal
from tests.conftest import NIST_EXAMPLES

NIST = NIST_EXAMPLES
DATA = Path(__file__).resolve().parents[1] / "data" / "pddl"


@pytest.fixture(scope="session")
def nist_init() -> Workstation:
    return load_workstation(NIST / "kittingInstancesInit1.xml")


@pytest.fixture(scope="session")
def nist_goal(nist_init: Workstation) -> Goal:
    return load_goal(NIST / "kittingInstancesGoal1.xml", init=nist_init)


@pytest.fixture(scope="session")
def five_kit_ws() -> Workstation:
    """NIST's a2b1c1 workstation with supplies for five kits (bench/pddl_encodings.py)."""
    return load_workstation(DATA / "a2b1c1_x5.xml")
