"""Build kitting workstations from a compact description (for examples, tests and benchmarks).

``build_workstation(spec)`` lays out a NIST-style workstation: a changing station with one holder
per end effector (the holder of the effector on the robot empty), a work table (or a row of
them), a box of empty kit trays (or several), one box receiving the kits of each design, and
parts trays holding the parts, all on a gantry's floor.

Along X: the boxes of empty kit trays, the boxes receiving kits, the work table, the changing
station just beyond the table's edge, then the parts trays (more rows of them in front, -Y).
The robot starts above the first box of kit trays. What the robot does between two places it
must visit anyway is what costs in the Kitting Viewer's score (its way, not carrying a goal
object): the tool changes are a short step aside on the way from the table to the parts, not a
trip past the last parts tray as in NIST's example (changing station at x = 8.5 m).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from kitpipe.ontology.edit import pose_location
from kitpipe.ontology.node import Node, Value
from kitpipe.ontology.pose import IDENTITY, Pose
from kitpipe.ontology.workstation import Workstation


@dataclass(frozen=True)
class PartSpec:
    sku: str
    length: float
    width: float
    height: float
    end_effector: str
    weight: float = 0.18


@dataclass(frozen=True)
class EffectorSpec:
    name: str
    cls: str  # "VacuumEffectorSingleCup" | "GripperEffector" | ...
    description: str
    max_load: float = 0.5
    cup_diameter: float = 0.04
    length: float = 0.05
    on_robot: bool = False


@dataclass(frozen=True)
class DesignSpec:
    name: str
    parts: tuple[tuple[str, int], ...]  # (part sku, count)
    kits: int  # how many kits the supplies allow
    box_capacity: int


@dataclass(frozen=True)
class WorkstationSpec:
    name: str
    parts: tuple[PartSpec, ...]
    effectors: tuple[EffectorSpec, ...]
    designs: tuple[DesignSpec, ...]
    tray_effector: str
    parts_per_tray: int = 2
    trays_per_box: int = 12
    extra_parts: dict[str, int] = field(default_factory=dict)
    kit_box: tuple[float, float, float] = (0.9, 0.7, 0.8)  # length, width, height of the boxes
    #: X of the changing station; None: beside the work table, between it and the parts trays
    station_x: float | None = None
    #: how many robots: ``robot_1`` above the first box of kit trays, each further one at the
    #: far end of the parts trays, each with its own copy of ``effectors`` (names suffixed
    #: ``_2``, ``_3``, ...) in the one changing station; every robot reaches the whole
    #: workstation (one work volume, as gantry carriages on one bridge)
    robots: int = 1
    #: the robots' MaximumSpeed (m/s, kitpipe's own property); None: not written (the
    #: Kitting Viewer's 1 m/s)
    robot_speed: float | None = None
    #: how many work tables: ``work_table_1`` (the workstation's WorkTable), each further one
    #: (``work_table_2``, ...; an Object of class WorkTable) in a row in front of it (-Y),
    #: ``TABLE_ROW_GAP`` apart
    work_tables: int = 1


#: the work table: its place and size (length along X, width along Y, height)
TABLE_AT = (4.0, 1.0)
TABLE_SIZE = (1.6, 0.8, 0.5)
#: the gap along Y between two work tables of a row (m)
TABLE_ROW_GAP = 0.1
#: the kit tray's size (length, width, height)
KIT_TRAY_SIZE = (0.5, 0.3, 0.15)
#: the changing station stands this far beyond the table's +X edge, between the table and the
#: parts trays, so that a tool change is a short step aside on the way from table to parts
STATION_GAP = 0.2
STATION_DEPTH = 0.1  # along X; its holders are lined up along Y
HOLDER_PITCH = 0.2
#: the first parts tray begins this far beyond the changing station
PARTS_GAP = 0.2
#: how high above the rim of the first box of kit trays the robot's tool changer starts
ROBOT_HOME_ABOVE_BOX = 0.4


def _f(x: float) -> str:
    return f"{x:.6f}"


def _box_shape(
    name: str, description: str, length: float, width: float, height: float, top: bool
) -> Node:
    return Node(
        "BoxyShape",
        (
            ("Name", name),
            ("Description", description),
            ("Length", _f(length)),
            ("Width", _f(width)),
            ("Height", _f(height)),
            ("HasTop", "true" if top else "false"),
        ),
    )


def _loc(name: str, ref: str, pose: Pose, cls: str = "PoseOnlyLocation") -> tuple[str, Value]:
    return ("PrimaryLocation", pose_location(cls, f"{name}_pose", ref, pose))


def _large_container(name: str, owner: str, sku: str, serial: int) -> tuple[str, Value]:
    """The LargeContainer field of a large box: the container itself, at the box's origin."""
    node = Node(
        "LargeContainer",
        (
            ("Name", name),
            _loc(name, owner, IDENTITY),
            ("SkuName", sku),
            ("SerialNumber", str(serial)),
        ),
    )
    return ("LargeContainer", node)


def _at(x: float, y: float, z: float = 0.0) -> Pose:
    return Pose((x, y, z))


def _sku(
    name: str, description: str, shape: Node, weight: float, effectors: tuple[str, ...]
) -> Node:
    return Node(
        "StockKeepingUnit",
        (
            ("Name", name),
            ("Description", description),
            ("Shape", shape),
            ("Weight", _f(weight)),
            *(("EndEffectorName", e) for e in effectors),
        ),
    )


def _effector(spec: EffectorSpec, ref: str, *, on_robot: bool = False) -> Node:
    # in a holder the effector points down; on the robot it shares the robot's frame, whose Z
    # axis points down (as in NIST's example)
    z_axis = (0.0, 0.0, 1.0) if on_robot else (0.0, 0.0, -1.0)
    fields: list[tuple[str, Value]] = [
        ("Name", spec.name),
        (
            "PrimaryLocation",
            pose_location(
                "PoseOnlyLocation",
                f"{spec.name}_pose",
                ref,
                Pose((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), z_axis),
            ),
        ),
        ("Description", spec.description),
        ("Weight", _f(0.02)),
        ("MaximumLoadWeight", _f(spec.max_load)),
    ]
    if spec.cls.startswith("VacuumEffector"):
        fields += [("CupDiameter", _f(spec.cup_diameter)), ("Length", _f(spec.length))]
        if spec.cls == "VacuumEffectorMultiCup":
            fields += [("ArrayNumber", "4"), ("ArrayRadius", _f(0.05))]
    return Node(spec.cls, tuple(fields))


def robot_effectors(spec: WorkstationSpec) -> tuple[tuple[EffectorSpec, ...], ...]:
    """The end effectors of each robot: the first robot's are ``spec.effectors``, the others'
    copies of them named with the robot's number (``part_gripper_2``)."""
    if spec.robots < 1:
        raise ValueError(f"{spec.name}: a workstation needs a robot, not {spec.robots}")
    return tuple(
        spec.effectors
        if k == 1
        else tuple(dataclasses.replace(e, name=f"{e.name}_{k}") for e in spec.effectors)
        for k in range(1, spec.robots + 1)
    )


def _copies(spec: WorkstationSpec, effector: str) -> tuple[str, ...]:
    """An end effector of the first robot and its copies for the other robots."""
    return (effector, *(f"{effector}_{k}" for k in range(2, spec.robots + 1)))


def _point(name: str, x: float, y: float, z: float) -> Node:
    return Node("Point", (("Name", name), ("X", _f(x)), ("Y", _f(y)), ("Z", _f(z))))


def _robot(
    name: str,
    ws: str,
    home: tuple[float, float, float],
    effectors: tuple[EffectorSpec, ...],
    spots: list[tuple[float, float]],
    speed: float | None,
    number: int,
) -> Node:
    """A gantry robot at ``home``, holding its effector marked ``on_robot``, its work volume
    the floor around every station (``spots``) 1.5 m beyond, 2.5 m high."""
    on_robot = [e for e in effectors if e.on_robot]
    suffix = "" if number == 1 else f"_{number}"  # the first robot's names as they always were
    fields: list[tuple[str, Value]] = [
        ("Name", name),
        _loc("robot" + suffix, ws, Pose(home, (1.0, 0.0, 0.0), (0.0, 0.0, -1.0))),
        ("Description", "gantry robot"),
    ]
    if on_robot:
        fields.append(("EndEffector", _effector(on_robot[0], name, on_robot=True)))
    high = _point(
        "point_max" + suffix,
        max(x for x, _ in spots) + 1.5,
        max(y for _, y in spots) + 1.5,
        2.5,
    )
    low = _point(
        "point_min" + suffix,
        min(0.0, min(x for x, _ in spots) - 1.5),
        min(y for _, y in spots) - 1.5,
        0.0,
    )
    fields += [
        ("MaximumLoadWeight", _f(7.0)),
        (
            "WorkVolume",
            Node(
                "BoxVolume",
                (("Name", f"box_volume_{number}"), ("MaximumPoint", high), ("MinimumPoint", low)),
            ),
        ),
    ]
    if speed is not None:
        fields.append(("MaximumSpeed", _f(speed)))
    return Node("Robot", tuple(fields))


def build_workstation(spec: WorkstationSpec) -> Workstation:
    """A complete, consistent workstation for the given description."""
    ws = spec.name
    sets = robot_effectors(spec)
    kit_tray_sku = "stock_keeping_unit_kit_tray"
    parts_tray_sku = "stock_keeping_unit_parts_tray"
    box_sku = "stock_keeping_unit_kit_box"
    serial = iter(range(1, 10**9))

    # SKUs
    skus = [
        _sku(
            p.sku,
            f"SKU for {p.sku}",
            _box_shape(f"shape_{p.sku}", f"Shape of {p.sku}", p.length, p.width, p.height, True),
            p.weight,
            _copies(spec, p.end_effector),
        )
        for p in spec.parts
    ]
    tray_rows = 2 if spec.parts_per_tray <= 4 else 4
    tray_cols = max(1, math.ceil(spec.parts_per_tray / tray_rows))
    pitch_x = max(p.length for p in spec.parts) + 0.05
    pitch_y = max(p.width for p in spec.parts) + 0.05
    tray_l = max(0.6, tray_cols * pitch_x + 0.05)
    tray_w = max(0.3, tray_rows * pitch_y + 0.05)
    skus += [
        _sku(
            kit_tray_sku,
            "SKU for KitTrays",
            _box_shape("shape_kit_tray", "Shape of KitTrays", *KIT_TRAY_SIZE, False),
            0.2,
            _copies(spec, spec.tray_effector),
        ),
        _sku(
            box_sku,
            "SKU for Boxes for Kits and KitTrays",
            _box_shape(
                "shape_kit_box", "Shape of boxes to hold kits and kit trays", *spec.kit_box, False
            ),
            1.2,
            (),
        ),
        _sku(
            parts_tray_sku,
            "SKU for PartsTrays",
            _box_shape("shape_parts_tray", "Shape of PartsTrays", tray_l, tray_w, 0.2, False),
            0.2,
            _copies(spec, spec.tray_effector),
        ),
    ]

    # kit designs: slots in a 2-row grid on the kit tray
    designs = []
    for d in spec.designs:
        slots = [s for s, n in d.parts for _ in range(n)]
        cols = max(1, math.ceil(len(slots) / 2))
        refs = []
        counters: dict[str, int] = {}
        for i, sku in enumerate(slots):
            row, col = divmod(i, cols)
            x = (col - (cols - 1) / 2) * (0.5 / cols)
            y = 0.07 if row == 0 else -0.07
            counters[sku] = counters.get(sku, 0) + 1
            short = sku.removeprefix("stock_keeping_unit_")
            name = f"part_ref_and_pose_{d.name.removeprefix('kit_design_')}_{short}_{counters[sku]}"
            loc = pose_location("PartRefAndPose", name, sku, _at(x, y))
            refs.append(
                (
                    "PartRefAndPose",
                    Node("PartRefAndPose", (("Name", name), ("SkuName", sku), *loc.fields[2:])),
                )
            )
        designs.append(
            (
                "KitDesign",
                Node("KitDesign", (("Name", d.name), ("KitTraySkuName", kit_tray_sku), *refs)),
            )
        )

    # changing station: a holder for every effector; the one of the effector on the robot is
    # empty (so that the robot can put its effector down and take another). It stands beside
    # the table's +X edge, its holders in a row along Y.
    holders: list[tuple[str, Value]] = []
    spare = [e for effectors in sets for e in effectors]
    table_edge = TABLE_AT[0] + TABLE_SIZE[0] / 2
    beside = spec.station_x is None
    station_x = (
        spec.station_x
        if spec.station_x is not None
        else table_edge + STATION_GAP + STATION_DEPTH / 2
    )
    station_y = TABLE_AT[1]
    for i, e in enumerate(spare):
        hname = f"{e.name}_holder"
        y = (i - (len(spare) - 1) / 2) * HOLDER_PITCH
        held: tuple[tuple[str, Value], ...] = (
            () if e.on_robot else (("EndEffector", _effector(e, hname)),)
        )
        holders.append(
            (
                "EndEffectorHolders",
                Node(
                    "EndEffectorHolder",
                    (
                        ("Name", hname),
                        _loc(hname, "changing_station_1", _at(0.0, y, 0.49991)),
                        (
                            "InternalShape",
                            _box_shape(
                                f"shape_{hname}", f"Shape of {hname}", 0.08, 0.08, 0.001, True
                            ),
                        ),
                        *held,
                    ),
                ),
            )
        )
    station = Node(
        "EndEffectorChangingStation",
        (
            ("Name", "changing_station_1"),
            _loc("changing_station", ws, _at(station_x, station_y)),
            (
                "Base",
                Node(
                    "MechanicalComponent",
                    (
                        ("Name", "changing_station_base"),
                        _loc("changing_station_base", "changing_station_1", IDENTITY),
                        (
                            "InternalShape",
                            _box_shape(
                                "shape_changing_station_base",
                                "Shape of base of changing station",
                                STATION_DEPTH,
                                max(0.42, HOLDER_PITCH * len(spare) + 0.1),
                                0.5,
                                True,
                            ),
                        ),
                    ),
                ),
            ),
            *holders,
        ),
    )

    objects: list[tuple[str, Value]] = []
    spots: list[tuple[float, float]] = [TABLE_AT, (station_x, station_y)]
    finished: list[str] = []

    # more work tables, in a row in front of the first (-Y)
    for t in range(2, spec.work_tables + 1):
        tname = f"work_table_{t}"
        table_at = (TABLE_AT[0], TABLE_AT[1] - (t - 1) * (TABLE_SIZE[1] + TABLE_ROW_GAP))
        spots.append(table_at)
        objects.append(
            (
                "Object",
                Node(
                    "WorkTable",
                    (
                        ("Name", tname),
                        _loc(tname, ws, _at(*table_at)),
                        (
                            "InternalShape",
                            _box_shape(f"shape_{tname}", f"Shape of {tname}", *TABLE_SIZE, True),
                        ),
                    ),
                ),
            )
        )

    def spot(x: float, y: float) -> float:
        """Note where a station goes (for the robot's work volume); return its y."""
        spots.append((x, y))
        return y

    # boxes of empty kit trays
    total_kits = sum(d.kits for d in spec.designs)
    n_boxes = max(1, math.ceil(total_kits / spec.trays_per_box))
    # the empty kit trays lie in a grid of cells the size of a kit tray on the box floor, in
    # layers; the stack must fit in the box
    box_l, box_w, box_h = spec.kit_box
    cols = max(1, math.floor(box_l / KIT_TRAY_SIZE[0] + 1e-9))
    rows = max(1, math.floor(box_w / KIT_TRAY_SIZE[1] + 1e-9))
    per_layer = cols * rows
    layers = math.ceil(min(spec.trays_per_box, total_kits) / per_layer)
    if layers * KIT_TRAY_SIZE[2] > box_h + 1e-9:
        raise ValueError(
            f"{spec.name}: {layers} layers of kit trays do not fit in a box {box_h} m high"
        )
    tray_index = 0
    home = (1.5, 1.0, box_h + ROBOT_HOME_ABOVE_BOX)
    for b in range(n_boxes):
        name = "empty_kit_tray_supply" if n_boxes == 1 else f"empty_kit_tray_supply_{b + 1}"
        box_name = "empty_kit_tray_box" if n_boxes == 1 else f"empty_kit_tray_box_{b + 1}"
        trays = []
        for k in range(spec.trays_per_box):
            if tray_index >= total_kits:
                break
            tray_index += 1
            layer, cell = divmod(k, per_layer)
            row, col = divmod(cell, cols)
            x = 0.0 if spec.trays_per_box == 1 else (col - (cols - 1) / 2) * box_l / cols
            y = 0.0 if spec.trays_per_box == 1 else (row - (rows - 1) / 2) * box_w / rows
            tname = f"kit_tray_{tray_index}"
            trays.append(
                (
                    "KitTrays",
                    Node(
                        "KitTray",
                        (
                            ("Name", tname),
                            _loc(
                                tname,
                                box_name,
                                _at(x, y, 0.0001 + layer * KIT_TRAY_SIZE[2]),
                            ),
                            ("SkuName", kit_tray_sku),
                            ("SerialNumber", str(next(serial))),
                        ),
                    ),
                )
            )
        if total_kits == 1:
            trays = [
                (
                    "KitTrays",
                    Node(
                        "KitTray",
                        (
                            ("Name", "kit_tray_1"),
                            _loc("kit_tray_1", box_name, _at(0.0, 0.0, 0.0001)),
                            ("SkuName", kit_tray_sku),
                            ("SerialNumber", str(next(serial))),
                        ),
                    ),
                )
            ]
        box_at = (1.5 - (box_l - 0.9), spot(1.5, 1.0 - b * (box_w + 0.3)))
        if b == 0:
            # the robot waits above the first box of kit trays, where its work begins
            home = (box_at[0], box_at[1], box_h + ROBOT_HOME_ABOVE_BOX)
        objects.append(
            (
                "Object",
                Node(
                    "LargeBoxWithEmptyKitTrays",
                    (
                        ("Name", name),
                        _loc(name, ws, _at(*box_at)),
                        _large_container(box_name, name, box_sku, next(serial)),
                        *trays,
                    ),
                ),
            )
        )
    # boxes receiving finished kits, one row per design
    for d in spec.designs:
        short = d.name.removeprefix("kit_design_")
        n = max(1, math.ceil(d.kits / d.box_capacity))
        for b in range(n):
            finished.append(f"{short}_{b + 1}")
            name = (
                "finished_kit_receiver"
                if len(spec.designs) == 1 and n == 1
                else f"finished_kit_receiver_{short}_{b + 1}"
            )
            box_name = (
                "finished_kit_box"
                if len(spec.designs) == 1 and n == 1
                else f"finished_kit_box_{short}_{b + 1}"
            )
            objects.append(
                (
                    "Object",
                    Node(
                        "LargeBoxWithKits",
                        (
                            ("Name", name),
                            _loc(
                                name,
                                ws,
                                _at(
                                    2.5,
                                    spot(2.5, 1.0 - (len(finished) - 1) * (spec.kit_box[1] + 0.3)),
                                ),
                            ),
                            _large_container(box_name, name, box_sku, next(serial)),
                            ("KitDesignName", d.name),
                            ("Capacity", str(d.box_capacity)),
                        ),
                    ),
                )
            )
    # parts trays with parts
    need: dict[str, int] = {}
    for d in spec.designs:
        for sku, count in d.parts:
            need[sku] = need.get(sku, 0) + count * d.kits
    for sku, extra in spec.extra_parts.items():
        need[sku] = need.get(sku, 0) + extra
    tray_no = 0
    # the first tray's middle: beyond the changing station when it stands beside the table
    first_edge = station_x + STATION_DEPTH / 2 if beside else table_edge + STATION_GAP
    parts_x = first_edge + PARTS_GAP + tray_l / 2
    for p in spec.parts:
        count = need.get(p.sku, 0)
        short = p.sku.removeprefix("stock_keeping_unit_").removeprefix("part_")
        made = 0
        t = 0
        while made < count:
            t += 1
            tray_no += 1
            sname = (
                f"part_{short}_supply"
                if count <= spec.parts_per_tray
                else f"part_{short}_supply_{t}"
            )
            tname = (
                f"part_{short}_tray" if count <= spec.parts_per_tray else f"part_{short}_tray_{t}"
            )
            parts = []
            for k in range(min(spec.parts_per_tray, count - made)):
                made += 1
                row, col = k % tray_rows, k // tray_rows
                x = (col - (tray_cols - 1) / 2) * pitch_x
                y = (row - (tray_rows - 1) / 2) * pitch_y
                pname = f"part_{short}_{made}"
                parts.append(
                    (
                        "Part",
                        Node(
                            "Part",
                            (
                                ("Name", pname),
                                _loc(pname, sname, _at(x, y, 0.0001), "PoseLocationIn"),
                                ("SkuName", p.sku),
                                ("SerialNumber", f"{short}{made}"),
                            ),
                        ),
                    )
                )
            # a row of parts trays beyond the changing station, more rows in front
            per_row = max(1, math.floor((2.4 - tray_l / 2) / (tray_l + 0.2)) + 1)
            column, row_no = (tray_no - 1) % per_row, (tray_no - 1) // per_row
            px = parts_x + column * (tray_l + 0.2)
            py = 1.0 - row_no * (tray_w + 0.3)
            if row_no > 0:
                py -= 0.6  # clear of the work table's row
            objects.append(
                (
                    "Object",
                    Node(
                        "PartsTrayWithParts",
                        (
                            ("Name", sname),
                            _loc(sname, ws, _at(px, spot(px, py))),
                            (
                                "PartsTray",
                                Node(
                                    "PartsTray",
                                    (
                                        ("Name", tname),
                                        _loc(tname, sname, IDENTITY),
                                        ("SkuName", parts_tray_sku),
                                        ("SerialNumber", str(next(serial))),
                                    ),
                                ),
                            ),
                            *parts,
                        ),
                    ),
                )
            )

    # the first robot waits above the first box of kit trays, the others at the far end of
    # the parts trays, a meter apart along -Y
    far_x = max(x for x, _ in spots)
    robots = []
    for k, effectors in enumerate(sets, start=1):
        rname = f"robot_{k}"
        at = home if k == 1 else (far_x, TABLE_AT[1] - (k - 2) * 1.0, home[2])
        robots.append(("Robot", _robot(rname, ws, at, effectors, spots, spec.robot_speed, k)))
    root = Node(
        "KittingWorkstation",
        (
            ("Name", ws),
            (
                "PrimaryLocation",
                Node(
                    "RelativeLocationIn",
                    (
                        ("Name", "relative_location_in_1"),
                        ("RefObject", ws),
                        ("Description", f"{ws} is in {ws}"),
                    ),
                ),
            ),
            ("AngleUnit", "degree"),
            ("ChangingStation", station),
            *designs,
            ("LengthUnit", "meter"),
            *objects,
            *robots,
            *(("Sku", s) for s in skus),
            ("WeightUnit", "kilogram"),
            (
                "WorkTable",
                Node(
                    "WorkTable",
                    (
                        ("Name", "work_table_1"),
                        _loc("work_table", ws, _at(*TABLE_AT)),
                        (
                            "InternalShape",
                            _box_shape(
                                "shape_work_table", "Shape of the work table", *TABLE_SIZE, True
                            ),
                        ),
                    ),
                ),
            ),
        ),
    )
    return Workstation(root)


PART_A = PartSpec("stock_keeping_unit_part_a", 0.10, 0.08, 0.15, "part_gripper")
PART_B = PartSpec("stock_keeping_unit_part_b", 0.12, 0.08, 0.15, "part_gripper")
PART_C = PartSpec("stock_keeping_unit_part_c", 0.15, 0.08, 0.15, "part_gripper")
SMALL_VACUUM = EffectorSpec(
    "part_gripper", "VacuumEffectorSingleCup", "small single cup vacuum effector", 0.4, 0.04, 0.025
)
LARGE_VACUUM = EffectorSpec(
    "tray_gripper",
    "VacuumEffectorSingleCup",
    "large single cup vacuum effector",
    0.5,
    0.08,
    0.1,
    on_robot=True,
)


def three_designs_spec() -> WorkstationSpec:
    """Three kit designs; parts handled by a vacuum cup or by a two-finger gripper."""
    peg = PartSpec("stock_keeping_unit_part_peg", 0.04, 0.04, 0.12, "finger_gripper", 0.05)
    gear = PartSpec("stock_keeping_unit_part_gear", 0.09, 0.09, 0.03, "part_gripper", 0.12)
    return WorkstationSpec(
        name="kitting_workstation_3",
        parts=(PART_A, PART_B, peg, gear),
        effectors=(
            SMALL_VACUUM,
            EffectorSpec("finger_gripper", "GripperEffector", "two-finger parallel gripper", 0.6),
            LARGE_VACUUM,
        ),
        designs=(
            DesignSpec(
                "kit_design_a2b1",
                (("stock_keeping_unit_part_a", 2), ("stock_keeping_unit_part_b", 1)),
                2,
                6,
            ),
            DesignSpec(
                "kit_design_peg2gear2",
                (("stock_keeping_unit_part_peg", 2), ("stock_keeping_unit_part_gear", 2)),
                2,
                6,
            ),
            DesignSpec(
                "kit_design_a1peg1gear1",
                (
                    ("stock_keeping_unit_part_a", 1),
                    ("stock_keeping_unit_part_peg", 1),
                    ("stock_keeping_unit_part_gear", 1),
                ),
                2,
                6,
            ),
        ),
        tray_effector="tray_gripper",
        parts_per_tray=4,
    )


def large_spec(kits: int = 120) -> WorkstationSpec:
    """One design of four parts (a2b1c1) and supplies for ``kits`` kits."""
    return WorkstationSpec(
        name="kitting_workstation_large",
        parts=(PART_A, PART_B, PART_C),
        effectors=(SMALL_VACUUM, LARGE_VACUUM),
        designs=(
            DesignSpec(
                "kit_design_a2b1c1",
                (
                    ("stock_keeping_unit_part_a", 2),
                    ("stock_keeping_unit_part_b", 1),
                    ("stock_keeping_unit_part_c", 1),
                ),
                kits,
                6,
            ),
        ),
        tray_effector="tray_gripper",
        parts_per_tray=20,
        trays_per_box=10,
        kit_box=(1.1, 1.0, 0.8),  # six kit trays side by side on its floor
    )


def two_robots_spec(kits: int = 10) -> WorkstationSpec:
    """Two gantry robots sharing one workstation: the changing station (each robot's own
    vacuum grippers in it), the supplies for ``kits`` kits of a2b1c1, the work table and the
    boxes of finished kits. ``robot_1`` starts above the box of kit trays, ``robot_2`` above
    the far end of the parts trays; both reach the whole workstation."""
    return dataclasses.replace(
        large_spec(kits),
        name="kitting_workstation_two_robots",
        parts_per_tray=10,
        trays_per_box=12,
        robots=2,
        robot_speed=1.0,
        work_tables=2,
    )
