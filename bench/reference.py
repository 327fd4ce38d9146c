"""Where the benchmarks find the reference files: the folder shared/reference beside the
repository, or the folder KITPIPE_REFERENCE names (as the tests do)."""

from __future__ import annotations

import os
from pathlib import Path

REFERENCE = Path(
    os.environ.get("KITPIPE_REFERENCE")
    or Path(__file__).resolve().parents[2] / "shared" / "reference"
)
NIST_EXAMPLES = REFERENCE / "nist" / "examples"
NIST_INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"
SALBP = REFERENCE / "assembly" / "salbp"
