"""kitpipe.examples: the embedded example workstations.

``a2b1c1`` (the default) is NIST's example workstation with one kit design, in kitpipe's OWL;
``three_designs`` has three kit designs and vacuum and finger grippers; ``large`` has supplies for
120 kits of one design; ``two_robots`` has two robots sharing one workstation and supplies for
10 kits.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from kitpipe.errors import UsageError

DEFAULT_EXAMPLE = "a2b1c1"
EXAMPLES = ("a2b1c1", "three_designs", "large", "two_robots")


def example_path(name: str = DEFAULT_EXAMPLE, kind: str = "init") -> Path:
    """The file of an embedded example: ``kind`` is ``init`` or ``goal``."""
    if name not in EXAMPLES:
        raise UsageError(f"unknown example {name!r} (examples: {', '.join(EXAMPLES)})")
    path = Path(str(resources.files("kitpipe.examples").joinpath(f"{name}/{kind}.owl")))
    if not path.exists():
        raise UsageError(f"example {name!r} has no {kind} file")
    return path


def resolve_workstation(argument: str | None, kind: str = "init") -> Path:
    """A workstation argument: a file path, the name of an embedded example, or a folder
    holding an ``init.owl`` (as each example's folder does: ``examples/three_designs``).
    ``kind`` ``goal`` gives an example's goal state (``goal.owl``) instead."""
    if argument is None:
        return example_path(DEFAULT_EXAMPLE, kind)
    if argument in EXAMPLES and not Path(argument).exists():
        return example_path(argument, kind)
    path = Path(argument)
    if path.is_dir() and (path / f"{kind}.owl").is_file():
        return path / f"{kind}.owl"
    return path
