"""The one-way rule of the architecture (see README's layout): a stage imports the shared
modules and earlier stages, never a later stage, never the command line, never the embedded
examples.

Every module of the package is read with ``ast`` (nothing is imported), and every
``kitpipe.*`` import in it is collected, at the top of the module and inside functions alike.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: folder of each package of kitpipe (pyproject.toml's package-dir)
FOLDERS = {
    "kitpipe": "kitpipe",
    "kitpipe.ontology": "ontology",
    "kitpipe.db": "db",
    "kitpipe.pddl": "pddl",
    "kitpipe.pipeline": "pipeline",
    "kitpipe.interpreter": "interpreter",
    "kitpipe.crcl": "crcl",
    "kitpipe.viewer": "viewer",
    "kitpipe.assembly": "assembly",
    "kitpipe.planners": "planners",
    "kitpipe.examples": "examples",
}

#: the stages, each one allowed to import only those before it. The data flows ontology → db
#: → pddl → planners → interpreter → crcl → viewer. The assembly sequencers are planner
#: backends. The planners stage is the plug-in interface every planner implements (the
#: request and result types) and kitpipe's built-in planners (``kitting``, the assembly
#: sequencers), which use the ontology, PDDL and assembly stages and never the pipeline that
#: runs them. The CRCL stage is the program model and its readers and writers, which the
#: interpreter writes with and the viewer reads with: both import it, it imports neither. The
#: pipeline is last: it is the one place that calls several stages (the planner registry, the
#: main job, the closed loop, the comparisons and trials), and no stage calls it.
STAGES = (
    "ontology",
    "db",
    "pddl",
    "assembly",
    "planners",
    "crcl",
    "interpreter",
    "viewer",
    "pipeline",
)

#: the command line: the package kitpipe.cli (its dispatcher, one module per command, the
#: helpers they share) and ``python -m kitpipe``; they may import anything, no stage module and
#: no shared module may import them
CLI = ("kitpipe.cli", "kitpipe.__main__")

#: the embedded example workstations and their generators, for the command line and the tests
EXAMPLES = "kitpipe.examples"

#: imports that break the rule today, each with its reason: (importing module, imported)
EXCEPTIONS = {
    # the compiled Feed of numbered lines, which the text reader uses when it is built, lives
    # in the evaluator's one C kernel (viewer/_kernel.c), whose simulation reads its buffer
    ("kitpipe.crcl.text", "kitpipe.viewer._kernel"),
    # the main job takes an embedded example's name for its workstation
    ("kitpipe.pipeline.run", "kitpipe.examples"),
    # the trials (NIST's test methods 1 to 3) vary the workstation with the examples' generators
    ("kitpipe.pipeline.trials", "kitpipe.examples.vary"),
    ("kitpipe.pipeline.trials", "kitpipe.examples.varieties"),
}


def modules() -> dict[str, Path]:
    """Every module of the package, by its dotted name."""
    found: dict[str, Path] = {}
    for package, folder in FOLDERS.items():
        base = ROOT / folder
        for path in sorted([*base.rglob("*.py"), *base.rglob("_*.c")]):
            parts = path.relative_to(base).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join((package, *parts))] = path
    return found


def kitpipe_imports(name: str, source: str, *, package: bool = False) -> set[str]:
    """The ``kitpipe.*`` modules (or names in them) that the module ``name`` (a package's
    ``__init__`` when ``package``) imports, anywhere in its ``source``."""
    here = name.split(".") if package else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:  # relative: from the package ``level - 1`` above this one
                base = here[: len(here) - (node.level - 1)]
                module = ".".join([*base, *([module] if module else [])])
            # ``from kitpipe import files``, ``from kitpipe.viewer import _kernel``: modules
            # imported by their names; ``resolved`` cuts the other names off
            found.update(module if a.name == "*" else f"{module}.{a.name}" for a in node.names)
    return {m for m in found if m == "kitpipe" or m.startswith("kitpipe.")}


def resolved(imported: set[str], known: set[str]) -> set[str]:
    """The modules of ``imported``: each dotted name cut to the longest known module it is in
    (``kitpipe.crcl.model.MoveTo`` is ``kitpipe.crcl.model``)."""
    found = set()
    for name in imported:
        parts = name.split(".")
        while len(parts) > 1 and ".".join(parts) not in known:
            parts.pop()
        found.add(".".join(parts) if ".".join(parts) in known else name)
    return found


def is_cli(module: str) -> bool:
    return any(module == c or module.startswith(c + ".") for c in CLI)


def stage_of(module: str) -> str | None:
    parts = module.split(".")
    if len(parts) > 1 and parts[1] in STAGES:
        return parts[1]
    return None


def is_examples(module: str) -> bool:
    return module == EXAMPLES or module.startswith(EXAMPLES + ".")


def breaches(sources: dict[str, tuple[str, bool]]) -> list[str]:
    """Each import of ``sources`` (module name → its text, whether it is a package's
    ``__init__``) that breaks the rule, except the listed ones."""
    found = []
    known = set(sources)
    for name, (source, package) in sorted(sources.items()):
        stage = stage_of(name)
        if is_cli(name) or is_examples(name):
            continue  # the command line and the examples may use every stage
        for imported in sorted(resolved(kitpipe_imports(name, source, package=package), known)):
            if (name, imported) in EXCEPTIONS:
                continue
            if is_cli(imported):
                found.append(f"{name} imports the command line's {imported}")
            elif is_examples(imported):
                found.append(f"{name} imports the examples' {imported}")
            elif stage is None:
                # the shared modules (kitpipe.errors, kitpipe.files, ...) import no stage
                if stage_of(imported) is not None:
                    found.append(f"the shared {name} imports the stage {imported}")
            else:
                other = stage_of(imported)
                if other is not None and STAGES.index(other) > STAGES.index(stage):
                    found.append(f"{name} ({stage}) imports the later stage {imported}")
    return found


def package_sources() -> dict[str, tuple[str, bool]]:
    return {
        name: (
            path.read_text(encoding="utf-8") if path.suffix == ".py" else "",
            path.name == "__init__.py",
        )
        for name, path in modules().items()
    }


def test_every_stage_folder_is_read() -> None:
    sources = package_sources()
    for stage in STAGES:
        assert f"kitpipe.{stage}" in sources
    assert "kitpipe.crcl.model" in sources and "kitpipe.viewer.simulation" in sources
    # the rule sees imports inside functions too
    imported = kitpipe_imports("kitpipe.pipeline.faults", sources["kitpipe.pipeline.faults"][0])
    assert "kitpipe.crcl.model" in resolved(imported, set(sources))


def test_no_stage_imports_a_later_stage_the_command_line_or_the_examples() -> None:
    assert breaches(package_sources()) == []


def test_every_exception_is_still_needed() -> None:
    sources = package_sources()
    for importer, imported in sorted(EXCEPTIONS):
        source, package = sources[importer]
        modules = resolved(kitpipe_imports(importer, source, package=package), set(sources))
        assert imported in modules, (importer, imported)


@pytest.mark.parametrize(
    ("name", "line", "kind"),
    [
        ("kitpipe.interpreter.interpret", "from kitpipe.viewer import simulation", "later stage"),
        ("kitpipe.crcl.model", "    from kitpipe.viewer.playback import Playback", "later stage"),
        ("kitpipe.ontology.workstation", "import kitpipe.pddl", "later stage"),
        ("kitpipe.viewer.scene", "from kitpipe.cli import print_json", "command line"),
        ("kitpipe.db.store", "from kitpipe.cli.common import integer", "command line"),
        ("kitpipe.viewer.world", "    from kitpipe.cli.run import run", "command line"),
        ("kitpipe.pipeline.run", "import kitpipe.cli.common", "command line"),
        ("kitpipe.files", "from kitpipe.cli import main", "command line"),
        (
            "kitpipe.interpreter.state",
            "from kitpipe.examples import resolve_workstation",
            "examples",
        ),
        ("kitpipe.errors", "from kitpipe.crcl import CrclProgram", "shared"),
        ("kitpipe.crcl.text", "from ..viewer.simulation import Simulator", "later stage"),
        (
            "kitpipe.planners.kitting",
            "    from kitpipe.pipeline.up_engines import validate_steps",
            "later stage",
        ),
    ],
)
def test_a_breach_is_found(name: str, line: str, kind: str) -> None:
    sources = package_sources()
    source, package = sources[name]
    body = f"def f() -> None:\n{line}\n" if line.startswith(" ") else line + "\n"
    found = breaches({**sources, name: (source + "\n" + body, package)})
    assert len(found) == 1 and kind in found[0], found


def test_the_command_line_and_the_allowed_imports_are_no_breach() -> None:
    sources = package_sources()
    extra = {
        "kitpipe.viewer.simulation": "from kitpipe.crcl.model import MoveTo\n",
        "kitpipe.pipeline.run": "from kitpipe.viewer.evaluate import evaluate\n",
        "kitpipe.cli.evaluate": "from kitpipe.examples import resolve_workstation\n",
        "kitpipe.cli": "import kitpipe.pipeline.run\n",
        "kitpipe.cli.common": "from kitpipe.viewer.playback import Playback\n",
    }
    for name, line in extra.items():
        source, package = sources[name]
        assert breaches({**sources, name: (source + line, package)}) == []


def test_each_command_is_the_module_of_its_name_in_the_command_line_package() -> None:
    from kitpipe.cli import COMMANDS

    sources = package_sources()
    commands = {n.rpartition(".")[2] for n in sources if n.startswith("kitpipe.cli.")}
    # beside the commands: what they share, the progress lines, ``python -m kitpipe.cli``
    assert commands - set(COMMANDS) == {"common", "progress", "__main__"}
    assert set(COMMANDS) <= commands
    # and no command module is left in a stage's folder
    assert not [n for n in sources if n.rpartition(".")[2].endswith(("commands", "_command"))]
