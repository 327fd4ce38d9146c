"""Plans of the counted-parts encoding, mapped back to named parts.

In the counted encoding a vessel holds *n parts of a SKU*; a kit's slots are named, and the
goal says from which vessel each slot is filled. Its plans say which SKU moves from which
vessel to which slot of which kit, never which part. The mapping replays the plan: the part
a robot locates is the part the goal puts in the slot the robot next fills; a part taken for
no slot is the vessel's first remaining part the goal does not want (else its first remaining
part), in workstation order. The steps come out in the classical actions' signatures, so that
the plan can be checked against the classical task of the same workstation and goal.
"""

from __future__ import annotations

from kitpipe.errors import PddlError
from kitpipe.pddl.problem import CountedParts
from kitpipe.pddl.steps import PlanStep

_PART_ACTIONS = ("look-for-part", "take-part", "place-part")


def _next_slot(steps: tuple[PlanStep, ...], start: int, robot: str) -> tuple[str, str] | None:
    for step in steps[start:]:
        if step.action == "place-part" and step.arg("robot") == robot:
            return step.arg("kit"), step.arg("slot")
    return None


def name_parts(steps: tuple[PlanStep, ...], counted: CountedParts) -> tuple[PlanStep, ...]:
    """The steps with named parts, in the classical signatures of the part actions."""
    signature = dict(counted.signatures)
    missing = [a for a in _PART_ACTIONS if a not in signature]
    if missing:
        raise PddlError(f"the classical domain has no action {missing[0]!r} to map the plan to")
    remaining = {(v, s): list(parts) for v, s, parts in counted.stock}
    wanted = {(k, slot): part for k, slot, part in counted.wanted}
    goal_parts = set(wanted.values())
    located: dict[str, str] = {}  # robot -> part it has located
    held: dict[str, str] = {}  # robot -> part it holds
    out: list[PlanStep] = []
    for i, step in enumerate(steps):
        if step.action not in _PART_ACTIONS:
            out.append(step)
            continue
        robot, sku = step.arg("robot"), step.arg("sku")
        if step.action == "look-for-part":
            vessel = step.arg("vessel")
            pool = remaining.get((vessel, sku), [])
            if not pool:
                raise PddlError(f"step {i + 1}: no part of {sku} left in {vessel}", name=vessel)
            target = _next_slot(steps, i + 1, robot)
            part = wanted.get(target, "") if target is not None else ""
            if part not in pool:
                unwanted = [p for p in pool if p not in goal_parts]
                part = (unwanted or pool)[0]
            located[robot] = part
        elif step.action == "take-part":
            part = located.pop(robot, "")
            pool = remaining.get((step.arg("vessel"), sku), [])
            if part not in pool:
                raise PddlError(f"step {i + 1}: take-part without look-for-part", name=robot)
            pool.remove(part)
            held[robot] = part
        else:
            part = held.pop(robot, "")
            if not part:
                raise PddlError(f"step {i + 1}: place-part without take-part", name=robot)
        values = dict(zip(step.params, step.args, strict=True))
        values["part"] = part
        params = signature[step.action]
        out.append(PlanStep(step.action, tuple(values[p] for p in params), params))
    return tuple(out)
