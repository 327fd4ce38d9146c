"""Write the example workstations of examples/ (run from the repository root).

a2b1c1: NIST's example workstation (kittingInstancesInit1.xml / Goal1.xml) in kitpipe's OWL.
three_designs, large, two_robots: built by kitpipe.examples.generate.
"""

from __future__ import annotations

import sys
from pathlib import Path

from kitpipe.examples.generate import (
    build_workstation,
    large_spec,
    three_designs_spec,
    two_robots_spec,
)
from kitpipe.ontology import load_workstation, order_goal, write_workstation

# the goal file written beside each generated example
EXAMPLE_ORDERS = {
    "three_designs": {"kit_design_a2b1": 1, "kit_design_peg2gear2": 1, "kit_design_a1peg1gear1": 1},
    "large": {"kit_design_a2b1c1": 100},
    "two_robots": {"kit_design_a2b1c1": 10},
}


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
    for name, spec in (
        ("three_designs", three_designs_spec()),
        ("large", large_spec()),
        ("two_robots", two_robots_spec()),
    ):
        (out / name).mkdir(parents=True, exist_ok=True)
        ws = build_workstation(spec)
        write_workstation(ws, out / name / "init.owl")
        write_workstation(order_goal(ws, EXAMPLE_ORDERS[name]).state, out / name / "goal.owl")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "../shared/reference/nist/examples")
