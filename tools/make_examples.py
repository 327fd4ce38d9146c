"""Write the example workstations of examples/ (run from the repository root).

a2b1c1: NIST's example workstation (kittingInstancesInit1.xml / Goal1.xml) in kitpipe's OWL.
three_designs, large: built by kitpipe.examples.generate.
"""

from __future__ import annotations

import sys
from pathlib import Path

from kitpipe.examples.generate import build_workstation, large_spec, three_designs_spec
from kitpipe.ontology import load_workstation, write_workstation


def main(nist_examples: str) -> None:
    out = Path("examples")
    (out / "a2b1c1").mkdir(parents=True, exist_ok=True)
    write_workstation(
        load_workstation(Path(nist_examples) / "kittingInstancesInit1.xml"),
        out / "a2b1c1" / "init.owl",
    )
    write_workstation(
        load_workstation(Path(nist_examples) / "kittingInstancesGoal1.xml"),
        out / "a2b1c1" / "goal.owl",
    )
    for name, spec in (("three_designs", three_designs_spec()), ("large", large_spec())):
        (out / name).mkdir(parents=True, exist_ok=True)
        write_workstation(build_workstation(spec), out / name / "init.owl")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "../shared/reference/nist/examples")
