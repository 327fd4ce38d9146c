"""Shared fixtures: where NIST's reference files are."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "reference"
NIST_EXAMPLES = SHARED / "nist" / "examples"
NIST_KITTING = SHARED / "nist" / "kitting"


@pytest.fixture(scope="session")
def nist_init_xml() -> Path:
    return NIST_EXAMPLES / "kittingInstancesInit1.xml"


@pytest.fixture(scope="session")
def nist_goal_xml() -> Path:
    return NIST_EXAMPLES / "kittingInstancesGoal1.xml"
