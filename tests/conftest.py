"""Shared fixtures: where the reference files are (NIST's, the SALBP instances)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the reference files (NIST's examples and manuals, the SALBP instances): the folder
#: shared/reference beside the repository, or the folder KITPIPE_REFERENCE names
SHARED = Path(os.environ.get("KITPIPE_REFERENCE") or ROOT.parent / "shared" / "reference")
NIST = SHARED / "nist"
NIST_EXAMPLES = NIST / "examples"
NIST_KITTING = NIST / "kitting"
SALBP = SHARED / "assembly" / "salbp"


@pytest.fixture(scope="session")
def nist_init_xml() -> Path:
    return NIST_EXAMPLES / "kittingInstancesInit1.xml"


@pytest.fixture(scope="session")
def nist_goal_xml() -> Path:
    return NIST_EXAMPLES / "kittingInstancesGoal1.xml"


def pytest_sessionstart(session: pytest.Session) -> None:
    if not NIST_EXAMPLES.is_dir():
        pytest.exit(
            f"the reference files are not in {SHARED}: put the folder shared/reference beside "
            "the repository, or name it in KITPIPE_REFERENCE",
            returncode=4,
        )
