"""The planner registry: planner name -> how to make it, whether it can run here, what it takes.

Three sources fill it, lazily on first use:

- every installed unified-planning one-shot engine (``fast-downward``, ``lpg``, ``enhsp``, ...);
- kitpipe's own planners, listed in :data:`BUILTIN_PLANNERS`;
- third-party planners, declared in the entry-point group ``kitpipe.planners``
  (``name = "package.module:PlannerClass"``).

A kitpipe or third-party planner is named by a ``"module:attribute"`` target, so that the
child process a run happens in can import it. The target is a class (or any callable) that
returns an object with ``solve(request: PlanRequest) -> PlannerOutput``; it may describe
itself with the attributes ``description`` (str), ``variant`` ("classical", "numeric" or
"counted": the PDDL variant it wants), ``features`` (the unified-planning ProblemKind
feature names it accepts, or None when it checks problems itself), ``optimal`` (bool),
a static ``unavailable_reason() -> str`` ("" when it can run), ``reads_plain`` (bool: it
takes kitpipe's plain form of the PDDL, so that its process needs no unified-planning) and
``domain`` (str: the family of problems it is made for, such as ``"assembly"``; "" for any
problem its features cover). Each spec also says which version of the planner it is: the
distribution that provides it, with that distribution's version.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, replace
from functools import cache
from importlib import metadata
from importlib.metadata import entry_points
from typing import Any

from kitpipe import __version__
from kitpipe.errors import PlannerError
from kitpipe.planners.request import Planner

ENTRY_POINT_GROUP = "kitpipe.planners"
VARIANTS = ("classical", "numeric", "counted", "temporal")  # as kitpipe.pddl generates them

# kitpipe's own planners: name -> "module:attribute" (later stages add theirs here).
BUILTIN_PLANNERS: dict[str, str] = {
    "assembly-ihs": "kitpipe.planners.assembly:IhsPlanner",
    "assembly-backtracking": "kitpipe.planners.assembly:BacktrackingPlanner",
    "assembly-astar": "kitpipe.planners.assembly:AstarPlanner",
    "assembly-optimal": "kitpipe.planners.assembly:OptimalPlanner",
    "kitting": "kitpipe.planners.kitting:KittingPlanner",
}

ORIGIN_UP = "unified-planning"
ORIGIN_BUILTIN = "kitpipe"


@dataclass(frozen=True)
class PlannerSpec:
    """One registered planner."""

    name: str
    origin: str  # "unified-planning", "kitpipe", or "entry point (<distribution>)"
    target: str  # "module:attribute" for kitpipe and third-party planners, "" for engines
    description: str
    variant: str  # the PDDL variant it is given: "classical", "numeric", "temporal", ...
    features: frozenset[str] | None  # ProblemKind features it accepts; None: it decides
    optimal: bool
    available: bool
    reason: str  # why it is not available
    #: it takes the problem in kitpipe's plain form (kitpipe.pddl.plain) and its child process
    #: needs no unified-planning, unless the PDDL is outside the plain subset
    reads_plain: bool = False
    #: the family of problems it is made for ("kitting", "assembly"); "" for any problem
    domain: str = ""
    #: the distribution that provides it and its version ("up-fast-downward 0.4.1"), or ""
    version: str = ""

    def plans_for(self, domain: str) -> bool:
        """Whether it is made for problems of that family (every planner of no family is)."""
        return not self.domain or self.domain == domain

    @property
    def tags(self) -> tuple[str, ...]:
        """What it supports, in short: classical, numeric, temporal, optimal, ..."""
        from kitpipe.pipeline.up_engines import tags_of

        if self.features is None:
            return ("optimal",) if self.optimal else ()
        return tags_of(self.features, optimal=self.optimal)

    def missing(self, needed: frozenset[str]) -> tuple[str, ...]:
        """The features of a problem this planner lacks (readable names; empty if none)."""
        if self.features is None:
            return ()
        from kitpipe.pipeline.up_engines import missing_features

        return missing_features(self.features, needed)

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "available": self.available,
            "reason": self.reason,
            "origin": self.origin,
            "variant": self.variant,
            "supports": list(self.tags),
            "optimal": self.optimal,
            "domain": self.domain,
            "version": self.version,
            "description": self.description,
        }


# --- the registry ---------------------------------------------------------------------------

_extra: dict[str, str] = {}  # planners registered at run time: name -> target
_specs: dict[str, PlannerSpec] | None = None
_engines_loaded = False


def register_planner(name: str, target: str) -> None:
    """Register a planner by name and ``"module:attribute"`` target (importable in a child)."""
    global _specs
    if ":" not in target:
        raise PlannerError(f"planner target {target!r} is not 'module:attribute'", name=name)
    if name in BUILTIN_PLANNERS or name in _extra or (_specs is not None and name in _specs):
        raise PlannerError(f"a planner named {name!r} is already registered", name=name)
    _extra[name] = target
    if _specs is not None:
        _specs[name] = _spec_from_target(name, target, ORIGIN_BUILTIN)


def unregister_planner(name: str) -> None:
    """Remove a planner registered with :func:`register_planner`."""
    _extra.pop(name, None)
    if _specs is not None:
        _specs.pop(name, None)


def planners() -> tuple[PlannerSpec, ...]:
    """Every planner: unified-planning engines first, then kitpipe's, then plug-ins."""
    return tuple(_all_specs(with_engines=True).values())


def available_planners() -> tuple[PlannerSpec, ...]:
    return tuple(s for s in planners() if s.available)


def get_planner(name: str) -> PlannerSpec:
    """The planner of that name; PlannerError naming the closest ones if there is none."""
    specs = _all_specs(with_engines=False)
    if name not in specs:
        specs = _all_specs(with_engines=True)
    if name in specs:
        return specs[name]
    close = difflib.get_close_matches(name, list(specs), n=3, cutoff=0.5)
    hint = f"; did you mean {', '.join(close)}?" if close else "; see `kitpipe planners`"
    raise PlannerError(f"no planner named {name!r}{hint}", name=name)


def capable_planners(needed: frozenset[str], *, exclude: str = "") -> tuple[str, ...]:
    """The available planners whose declared features cover a problem's needs."""
    return tuple(
        s.name
        for s in available_planners()
        if s.name != exclude and s.features is not None and not s.missing(needed)
    )


def load_planner(target: str) -> Planner:
    """An instance of the kitpipe or third-party planner a ``"module:attribute"`` names."""
    return _load_target(target)()


# --- filling it ---------------------------------------------------------------------------


def _all_specs(*, with_engines: bool) -> dict[str, PlannerSpec]:
    global _specs, _engines_loaded
    if _specs is None:
        _specs = {}
        for name, target in {**BUILTIN_PLANNERS, **_extra}.items():
            _specs[name] = _spec_from_target(name, target, ORIGIN_BUILTIN)
        for name, target, dist, version in _entry_points():
            if name in _specs:
                continue  # kitpipe's own planners keep their names
            spec = _spec_from_target(name, target, f"entry point ({dist})")
            _specs[name] = replace(spec, version=f"{dist} {version}".strip())
    if with_engines and not _engines_loaded:
        _engines_loaded = True
        engines = {s.name: s for s in _engine_specs()}
        others: dict[str, PlannerSpec] = {}
        for name, spec in _specs.items():
            if name in engines:  # the engine keeps its name; the other is listed, unusable
                label = f"{name} ({spec.origin})"
                reason = "its name is taken by a unified-planning engine"
                others[label] = _unavailable(label, spec.origin, spec.target, reason)
            else:
                others[name] = spec
        _specs = {**engines, **others}
    return _specs


def _entry_points() -> Iterable[tuple[str, str, str, str]]:
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist.name if ep.dist is not None else "unknown distribution"
        yield ep.name, ep.value, dist, ep.dist.version if ep.dist is not None else ""


@cache
def _module_distributions() -> Mapping[str, list[str]]:
    return metadata.packages_distributions()


def distribution_version(name: str) -> str:
    """``"DIST VERSION"`` of the installed distribution of that name, or of the one that
    provides the top-level module of that name; "" when neither is installed."""
    candidates = [name, *_module_distributions().get(name.split(".")[0], [])]
    for dist in candidates:
        try:
            return f"{dist} {metadata.version(dist)}"
        except metadata.PackageNotFoundError:
            continue
    return ""


def _target_version(target: str) -> str:
    """The version of the planner a ``"module:attribute"`` names: kitpipe's for kitpipe's own
    modules, else that of the distribution providing the module ("" if none does)."""
    module = target.partition(":")[0]
    if module == "kitpipe" or module.startswith("kitpipe."):
        return f"kitpipe {__version__}"
    return distribution_version(module.split(".")[0])


def _engine_specs() -> list[PlannerSpec]:
    from kitpipe.pipeline.up_engines import NUMERIC_FIRST, TEMPORAL_FIRST, discover_engines

    return [
        PlannerSpec(
            name=info.name,
            origin=ORIGIN_UP,
            target="",
            description=info.description or f"unified-planning engine from {info.package}",
            variant="numeric"
            if info.name in NUMERIC_FIRST
            else "temporal"
            if info.name in TEMPORAL_FIRST
            else "classical",
            features=info.features,
            optimal=info.optimal,
            available=info.available,
            reason=info.reason,
            version=distribution_version(info.package),
        )
        for info in discover_engines()
    ]


def _load_target(target: str) -> Callable[[], Any]:
    module_name, _, attribute = target.partition(":")
    try:
        module = importlib.import_module(module_name)
        obj = module
        for part in attribute.split("."):
            obj = getattr(obj, part)
    except Exception as exc:  # any import failure of a plug-in is its own problem
        raise PlannerError(f"cannot load planner {target!r}: {type(exc).__name__}: {exc}") from exc
    if not callable(obj):
        raise PlannerError(f"planner {target!r} is not a class or a function")
    return obj


def _unavailable(name: str, origin: str, target: str, reason: str) -> PlannerSpec:
    return PlannerSpec(name, origin, target, "", "classical", None, False, False, reason)


def _spec_from_target(name: str, target: str, origin: str) -> PlannerSpec:
    """A spec from a planner class's own description of itself (without instantiating it)."""
    try:
        obj = _load_target(target)
    except PlannerError as exc:
        return _unavailable(name, origin, target, exc.message)
    variant = str(getattr(obj, "variant", "classical"))
    if variant not in VARIANTS:
        return _unavailable(name, origin, target, f"unknown PDDL variant {variant!r}")
    features = getattr(obj, "features", None)
    reason = ""
    check = getattr(obj, "unavailable_reason", None)
    if callable(check):
        try:
            reason = str(check() or "")
        except Exception as exc:  # a plug-in's own check failing makes it unavailable
            reason = f"its availability check failed: {type(exc).__name__}: {exc}"
    doc = str(getattr(obj, "description", "") or (obj.__doc__ or "").strip().split("\n")[0])
    return PlannerSpec(
        name=name,
        origin=origin,
        target=target,
        description=doc,
        variant=variant,
        features=frozenset(features) if features is not None else None,
        optimal=bool(getattr(obj, "optimal", False)),
        available=not reason,
        reason=reason,
        reads_plain=bool(getattr(obj, "reads_plain", False)),
        domain=str(getattr(obj, "domain", "") or ""),
        version=_target_version(target),
    )


def _reset() -> None:
    """Forget what was discovered (for tests that install a plug-in)."""
    global _specs, _engines_loaded
    _specs = None
    _engines_loaded = False
