"""The test-method-2 and -3 generators (``kitpipe vary --method 2|3``): a new kit variety, and
several in one order. The same seed gives the same workstation; every one passes
``check_workstation`` and survives a file; new stations stand clear of the others and within
reach, new parts lie clear of each other in their trays and slots, every new part fits the
end effectors named for it; the program kitpipe makes places every goal object (kitting
planner, interpreter, evaluator, and the whole ``kitpipe run``); a workstation that cannot host
a new variety is refused with the reason."""

from __future__ import annotations

import json
import math
import re
from functools import cache
from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.errors import KitpipeError, UsageError
from kitpipe.examples import example_path
from kitpipe.examples.varieties import (
    FLOOR_CLEARANCE_M,
    MAX_KITS,
    Variety,
    new_variety,
    several_varieties,
)
from kitpipe.examples.vary import (
    Rect,
    Variation,
    object_rect,
    outline,
    outline_at,
    stations,
    vary_workstation,
)
from kitpipe.ontology import load_workstation, write_workstation
from kitpipe.ontology.edit import rebuild
from kitpipe.ontology.goal import order_goal, parse_order
from kitpipe.ontology.nist_xml import render_kitting_xml
from kitpipe.ontology.node import Node
from kitpipe.ontology.validate import check_workstation
from kitpipe.ontology.workstation import Workstation
from kitpipe.pipeline.run import run_job
from kitpipe.pipeline.trials import Trial, trial_workstation
from tests.pipeline.test_test_method_1 import assert_goal_met, evaluated, program_text
from tests.workstations import FAMILIES


@cache
def base(name: str) -> Workstation:
    """The embedded examples, each turned by test method 1, and some of the test families."""
    if name == "a2b1c1":
        return load_workstation(example_path("a2b1c1"))
    if name == "three_designs":
        return load_workstation(example_path("three_designs"))
    if name.startswith("varied_"):
        return vary_workstation(base(name.removeprefix("varied_")), Variation(seed=7)).workstation
    return FAMILIES[name][0]()


EXAMPLES = ("a2b1c1", "three_designs", "varied_a2b1c1", "varied_three_designs")
#: the existing designs an order of test method 3 may name, by workstation
ORDERS = {
    "a2b1c1": {"kit_design_a2b1c1": 1},
    "three_designs": {"kit_design_a2b1": 1, "kit_design_peg2gear2": 1},
    "varied_a2b1c1": {"kit_design_a2b1c1": 2},
    "varied_three_designs": {"kit_design_a1peg1gear1": 1},
}


def xml(ws: Workstation) -> str:
    return render_kitting_xml(ws.root, schema=ws.schema)


def new_stations(before: Workstation, after: Workstation) -> list[str]:
    return [s for s in stations(after) if not before.has_object(s)]


def floor_rects(ws: Workstation) -> dict[str, Rect]:
    return {
        s: rect
        for s in stations(ws)
        if (rect := outline_at(outline(ws, s), ws.world_pose(s))) is not None
    }


# --- the same seed, the same workstation -------------------------------------------------------


@pytest.mark.parametrize("name", EXAMPLES)
def test_the_same_seed_gives_the_same_workstation(name: str) -> None:
    ws = base(name)
    one, two = new_variety(ws, 5, kits=2), new_variety(ws, 5, kits=2)
    assert xml(one.workstation) == xml(two.workstation)
    assert (one.design, one.sku, one.added) == (two.design, two.sku, two.added)
    assert xml(new_variety(ws, 6, kits=2).workstation) != xml(one.workstation)
    a, b = several_varieties(ws, 5), several_varieties(ws, 5)
    assert xml(a[0]) == xml(b[0]) and list(a[1].items()) == list(b[1].items())
    assert xml(several_varieties(ws, 6)[0]) != xml(a[0])
    # the harness's trials: the same seed, the same workstation and order
    trial = Trial(0, str(example_path("a2b1c1")), (("kit_design_a2b1c1", 2),), 2, seed=3)
    first, again = trial_workstation(trial), trial_workstation(trial)
    assert xml(first[0]) == xml(again[0]) and first[1] == again[1]
    assert list(first[1].values()) == [2] and first[1] != {"kit_design_a2b1c1": 2}


# --- what a new variety is ------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("name", EXAMPLES)
def test_a_new_variety_is_new_and_whole(name: str, seed: int) -> None:
    ws = base(name)
    variety = new_variety(ws, seed, kits=1 + seed % 3)
    made = variety.workstation
    check_workstation(made)
    assert variety.design not in ws.kit_designs and variety.sku not in ws.skus
    design = made.kit_design(variety.design)
    counts = design.part_counts()
    # the new SKU and one or two existing ones, on an existing kit tray SKU
    assert variety.sku in counts and len(counts) >= 2
    assert all(sku in ws.skus for sku in counts if sku != variety.sku)
    assert design.kit_tray_sku in ws.skus
    # nothing of the workstation is gone or renamed
    assert {o.name for o in ws.objects} <= {o.name for o in made.objects}
    assert set(ws.kit_designs) <= set(made.kit_designs)
    # the supplies and the boxes take the kits asked for
    goal = order_goal(made, {variety.design: variety.kits})
    assert len(goal.kits) == variety.kits
    # a parts tray of the new SKU, a box for the design's kits: new stations
    added = new_stations(ws, made)
    assert any(made.is_a(s, "PartsTrayWithParts") for s in added)
    boxes = [s for s in added if made.is_a(s, "LargeBoxWithKits")]
    assert boxes and all(made.node(b).text("KitDesignName") == variety.design for b in boxes)
    assert set(added) <= set(variety.added)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("name", EXAMPLES)
def test_several_varieties_name_new_and_old_designs(name: str, seed: int) -> None:
    ws = base(name)
    given = ORDERS[name] if seed % 2 else None
    made, order = several_varieties(ws, seed, order=given)
    check_workstation(made)
    new = [d for d in order if d not in ws.kit_designs]
    old = [d for d in order if d in ws.kit_designs]
    assert 1 <= len(new) <= 2 and old and len(order) >= 2
    assert all(1 <= order[d] <= 2 for d in new)
    if given is not None:
        assert {d: order[d] for d in old} == given
    goal = order_goal(made, order)  # supplies and box room for the whole order
    assert len(goal.kits) == sum(order.values())
    assert several_varieties(ws, seed, order=given, new=3)[1].keys() - ws.kit_designs.keys()


# --- where new things stand and lie -----------------------------------------------------------


def assert_apart(rects: list[Rect]) -> None:
    for i, a in enumerate(rects):
        for b in rects[i + 1 :]:
            assert not a.overlaps(b), (a, b)


def work_volume(ws: Workstation) -> tuple[tuple[float, ...], tuple[float, ...]]:
    volume = ws.node(ws.robot.name).child("WorkVolume")
    assert volume is not None
    points = []
    for element in ("MinimumPoint", "MaximumPoint"):
        point = volume.child(element)
        assert point is not None
        points.append(tuple(float(point.text(c) or "nan") for c in ("X", "Y", "Z")))
    return points[0], points[1]


def assert_laid_out(before: Workstation, made: Workstation) -> None:
    """New stations clear of every other by the clearance, within the stations' and the
    work volume's rectangle; the parts of every parts tray inside it and clear of each other;
    the slots of every new design inside its kit tray and clear of each other."""
    rects = floor_rects(made)
    clearance = FLOOR_CLEARANCE_M / made.meters_per_unit - 1e-6
    # within the robot's work volume, or the rectangle around it and the stations
    (x0, y0, _), (x1, y1, _) = work_volume(made)
    xs = [x for s in stations(before) for x, _ in rects[s].corners()] + [x0, x1]
    ys = [y for s in stations(before) for _, y in rects[s].corners()] + [y0, y1]
    for station in new_stations(before, made):
        mine = rects[station]
        grown = Rect(mine.x, mine.y, mine.half_l + clearance, mine.half_w + clearance, mine.angle)
        for other, rect in rects.items():
            assert other == station or not grown.overlaps(rect), (station, other)
        for x, y in mine.corners():
            assert min(xs) - 1e-6 <= x <= max(xs) + 1e-6 and min(ys) - 1e-6 <= y <= max(ys) + 1e-6
    for tray in made.of_class("PartsTray"):
        owner = tray.ref_object
        parts = [
            p.name for p in made.of_class("Part") if p.ref_object in (tray.name, owner)
        ]  # (NIST's parts are located in the PartsTrayWithParts)
        tray_rect = object_rect(made, tray.name, made.world_pose(tray.name))
        assert tray_rect is not None
        part_rects = [object_rect(made, p, made.world_pose(p)) for p in parts]
        assert all(r is not None and r.inside(tray_rect) for r in part_rects), tray.name
        assert_apart([r for r in part_rects if r is not None])
    for name in set(made.kit_designs) - set(before.kit_designs):
        design = made.kit_design(name)
        tray_shape = made.skus[design.kit_tray_sku].shape
        assert tray_shape and tray_shape.length and tray_shape.width
        floor = Rect(0.0, 0.0, tray_shape.length / 2, tray_shape.width / 2, 0.0)
        slots = []
        for slot in design.slots:
            shape = made.skus[slot.sku].shape
            assert shape and shape.length and shape.width and shape.height
            assert shape.height <= (tray_shape.height or math.inf) + 1e-9
            heading = math.atan2(slot.pose.x_axis[1], slot.pose.x_axis[0])
            x, y, _ = slot.pose.point
            slots.append(Rect(x, y, shape.length / 2, shape.width / 2, heading))
        assert all(r.inside(floor) for r in slots), name
        assert_apart(slots)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("name", EXAMPLES)
def test_new_things_stand_and_lie_clear_of_the_others(name: str, seed: int) -> None:
    ws = base(name)
    assert_laid_out(ws, new_variety(ws, seed, kits=1 + seed).workstation)
    assert_laid_out(ws, several_varieties(ws, seed)[0])


@pytest.mark.parametrize("seed", range(2))
@pytest.mark.parametrize("name", ["two_tables", "tower", "nist2", "two_designs"])
def test_on_other_workstations_too(tmp_path: Path, name: str, seed: int) -> None:
    # several work tables (Objects of class WorkTable), a stacked design, two designs
    ws = base(name)
    assert_laid_out(ws, new_variety(ws, seed, kits=2).workstation)
    made, _ = several_varieties(ws, seed)
    assert_laid_out(ws, made)
    for suffix in (".xml", ".owl"):
        write_workstation(made, tmp_path / f"several{suffix}")
        again = check_workstation(load_workstation(tmp_path / f"several{suffix}"))
        assert {o.name for o in again.objects} == {o.name for o in made.objects}


def grips(ws: Workstation, effector: str, sku: str) -> bool:
    """Whether ``effector`` grips and lifts a part of ``sku`` as the generator promises."""
    node = ws.node(effector)
    shape = ws.skus[sku].shape
    assert shape is not None and shape.length and shape.width
    narrow = min(shape.length, shape.width)
    weight = ws.skus[sku].weight or 0.0
    if weight >= float(node.text("MaximumLoadWeight") or 0):
        return False
    if ws.schema.is_a(node.cls, "VacuumEffectorMultiCup"):
        cup = float(node.text("CupDiameter") or 0) + 2 * float(node.text("ArrayRadius") or 0)
        return narrow >= cup - 1e-9
    if ws.schema.is_a(node.cls, "VacuumEffector"):
        return narrow >= float(node.text("CupDiameter") or 0) - 1e-9
    # fingers: within the widths of the parts they grip already
    held = {p.sku for p in ws.of_class("Part")}
    widths = [
        min(spec.shape.length, spec.shape.width)
        for other, spec in ws.skus.items()
        if other != sku and other in held and effector in spec.end_effectors
        and spec.shape and spec.shape.length and spec.shape.width
    ]  # fmt: skip
    return bool(widths) and min(widths) - 1e-9 <= narrow <= max(widths) + 1e-9


@pytest.mark.parametrize("seed", range(20))
def test_new_parts_fit_their_end_effectors(seed: int) -> None:
    for name in ("a2b1c1", "three_designs"):
        variety = new_variety(base(name), seed)
        made = variety.workstation
        named = made.skus[variety.sku].end_effectors
        assert named and all(grips(made, e, variety.sku) for e in named)
        robot = made.node(made.robot.name)
        for effector in named:
            lifted = (made.skus[variety.sku].weight or 0.0) + float(
                made.node(effector).text("Weight") or 0
            )
            assert lifted < float(robot.text("MaximumLoadWeight") or math.inf)
    # three_designs has a vacuum cup and fingers: both are drawn for
    kinds = set()
    for seed in range(20):
        variety = new_variety(base("three_designs"), seed)
        made = variety.workstation
        kinds |= {made.node(e).cls for e in made.skus[variety.sku].end_effectors}
    assert "GripperEffector" in kinds and any("Vacuum" in k for k in kinds)


# --- the pipeline builds them ---------------------------------------------------------------------


CASES_2 = [(EXAMPLES[s % 4], s) for s in range(24)]
CASES_3 = [(EXAMPLES[s % 4], s) for s in range(24)]
MORE = [(n, s) for n in ("tower", "nist2", "two_designs", "stacked") for s in range(3)]


@pytest.mark.parametrize(("name", "seed"), CASES_2, ids=[f"{n}-{s}" for n, s in CASES_2])
def test_method_2_every_goal_object_placed(name: str, seed: int) -> None:
    variety = new_variety(base(name), seed, kits=1 + seed % 3)
    goal = order_goal(variety.workstation, {variety.design: variety.kits})
    text = program_text(variety.workstation, goal)
    assert_goal_met(evaluated(variety.workstation, goal, text), goal)


@pytest.mark.parametrize(
    ("name", "seed"), CASES_3 + MORE, ids=[f"{n}-{s}" for n, s in CASES_3 + MORE]
)
def test_method_3_every_goal_object_placed(name: str, seed: int) -> None:
    given = ORDERS.get(name, FAMILIES[name][1] if name in FAMILIES else None)
    made, order = several_varieties(base(name), seed, order=given if seed % 2 else None)
    goal = order_goal(made, order)
    assert_goal_met(evaluated(made, goal, program_text(made, goal)), goal)


@pytest.mark.parametrize(("method", "seed"), [(2, 0), (3, 1)])
def test_kitpipe_vary_then_kitpipe_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], method: int, seed: int
) -> None:
    # the command writes the workstation and says the order; kitpipe's whole job builds it
    path = tmp_path / ("variety.owl" if method == 2 else "variety.xml")
    code = main(["vary", "three_designs", "--method", str(method), "--seed", str(seed),
                 "--out", str(path)])  # fmt: skip
    assert code == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith(f"kitpipe run {path} --order ")
    order = parse_order(re.findall(r"--order (\S+)", line))
    report = run_job(str(path), order=order, out_dir=tmp_path / "out")
    assert report.status == "ok", report.message
    assert report.evaluation is not None and not report.not_located
    assert main(["vary", "--method", str(method), "--seed", str(seed), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["method"] == method and data["new_designs"] and data["added"]


# --- what cannot host one -------------------------------------------------------------------------


def edited(ws: Workstation, name: str, element: str, value: str | None) -> Workstation:
    """The workstation with one field of an object (or of its WorkVolume's MaximumPoint:
    ``Z``) set, or removed (None)."""
    node = ws.node(name)

    def change(n: Node) -> Node:
        fields = [(e, v) for e, v in n.fields if e != element]
        if value is not None:
            fields.append((element, value))
        return n.with_fields(tuple(fields))

    if element == "Z":
        volume = node.child("WorkVolume")
        assert volume is not None
        high = volume.child("MaximumPoint")
        assert high is not None
        volume = volume.with_fields(
            tuple((e, change(v) if v is high else v) for e, v in volume.fields)
        )
        node = node.with_fields(
            tuple((e, volume if e == "WorkVolume" else v) for e, v in node.fields)
        )
    else:
        node = change(node)
    root = rebuild(ws.root, replace={name: node}, schema=ws.schema)
    return Workstation(root, schema=ws.schema, source=None)


def test_what_cannot_host_a_new_variety_is_refused() -> None:
    ws = base("a2b1c1")
    for kits in (0, MAX_KITS + 1):
        with pytest.raises(UsageError, match="1 to 50 kits"):
            new_variety(ws, 0, kits=kits)
    with pytest.raises(UsageError, match="1 to 8 new kit designs"):
        several_varieties(ws, 0, new=0)
    with pytest.raises(KitpipeError, match="unknown kit design 'kit_design_x'"):
        several_varieties(ws, 0, order={"kit_design_x": 1})
    # no end effector says what it lifts: no new part can be drawn for one
    weightless = ws
    for effector in ws.of_class("EndEffector"):
        weightless = edited(weightless, effector.name, "MaximumLoadWeight", None)
    with pytest.raises(UsageError, match="no end effector handles parts"):
        new_variety(weightless, 0)
    # a work volume lower than any box: nothing new stands within the robot's reach
    low = edited(ws, ws.robot.name, "Z", "0.010000")
    with pytest.raises(UsageError, match="rises above the robot's work volume"):
        new_variety(low, 0)
    with pytest.raises(UsageError, match="rises above the robot's work volume"):
        several_varieties(low, 0)


def test_the_command_refuses_options_of_another_method(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["vary", "--method", "2", "--turn", "quarter"]) == 2
    assert "--turn is an option of --method 1" in capsys.readouterr().err
    assert main(["vary", "--kits", "2"]) == 2
    assert "--kits is an option of --method 2" in capsys.readouterr().err
    assert main(["vary", "--method", "2", "--order", "kit_design_a2b1c1=1"]) == 2
    assert main(["vary", "--method", "2", "--kits", "0"]) == 2


def test_a_written_variety_reads_back_the_same(tmp_path: Path) -> None:
    variety: Variety = new_variety(base("three_designs"), 4, kits=2)
    for suffix in (".xml", ".owl"):
        path = tmp_path / f"variety{suffix}"
        write_workstation(variety.workstation, path)
        again = check_workstation(load_workstation(path))
        assert again.kit_design(variety.design) == variety.workstation.kit_design(variety.design)
        assert {o.name for o in again.objects} == {o.name for o in variety.workstation.objects}
