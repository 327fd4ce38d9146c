"""Plan steps + poses → a CRCL program.

Each plan action becomes a Message naming it and the robot commands that carry it out, with
poses read from the state store in the action's own transaction, in which the action's changes
are then recorded (the robot's new pose, what it grasped or released, a kit created, an emptied
PartsTrayWithParts removed). Motion follows ``geometry``: straight up out of where the robot
worked, the shortest way over what lies between, straight down onto the target. The
controlled point is the tip of the end effector (its origin, where it meets the tool changer,
plus its ``Length`` along its Z axis), or the tool changer without one.

Grasp poses are those the Kitting Viewer's CloseGripper rule attaches at: the middle of the top
of a part, the origin (middle of the bottom) of a kit tray, gripper Z axis (0,0,-1). Tool
changes put the tool changer at the end effector's origin in its holder.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from kitpipe.crcl.model import (
    CloseGripper,
    CloseToolChanger,
    Command,
    CrclProgram,
    EndCanon,
    InitCanon,
    Message,
    MoveThroughTo,
    MoveTo,
    OpenGripper,
    OpenToolChanger,
    SetEndPointTolerance,
    SetIntermediatePointTolerance,
    SetLengthUnits,
    SetRelativeAcceleration,
    SetRelativeSpeed,
)
from kitpipe.crcl.model import Pose as CrclPose
from kitpipe.errors import InterpretationError, KitpipeError
from kitpipe.interpreter.geometry import (
    BoundingBox,
    Excluding,
    ObstacleIndex,
    bounding_box,
    merge,
    safe_path,
)
from kitpipe.interpreter.rules import (
    SURFACE_KINDS,
    Candidate,
    describe_miss,
    gripped,
    located_on,
    resting_surface,
    taken,
)
from kitpipe.interpreter.settings import METERS_PER_UNIT, MotionSettings
from kitpipe.interpreter.state import StateStore, StateView
from kitpipe.ontology.goal import Goal, Rest, resting_slots
from kitpipe.ontology.node import Node
from kitpipe.ontology.pose import IDENTITY, Pose, Vec3
from kitpipe.ontology.workstation import Shape, Slot, Workstation

DOWN: Vec3 = (0.0, 0.0, -1.0)
#: the gripper's X axis at every grasp: the Kitting Viewer's CloseGripper attaches an object
#: only when the gripper's axes are Z (0,0,-1) and X (1,0,0) in the workstation
GRASP_X: Vec3 = (1.0, 0.0, 0.0)


def _snap(v: Vec3) -> Vec3:
    """Coordinates rounded to 1e-9 (no floating-point noise in the program; -0 written 0)."""
    a, b, c = (round(x, 9) + 0.0 for x in v)
    return (a, b, c)


class StepLike(Protocol):
    """What the interpreter needs of a plan step (``kitpipe.pddl.PlanStep`` has it)."""

    @property
    def action(self) -> str: ...

    @property
    def args(self) -> tuple[str, ...]: ...


@dataclass(frozen=True, slots=True)
class Interpretation:
    """The program, the warnings raised while interpreting, and a few figures."""

    program: CrclProgram
    warnings: tuple[str, ...] = ()
    actions: int = 0


@dataclass(slots=True)
class _Carry:
    name: str
    names: tuple[str, ...]  # the object and everything in it
    hang: float  # how far the lowest carried point is below the controlled point
    reach: float  # horizontal reach of the carried object around the controlled point


@dataclass(slots=True)
class _Robot:
    name: str
    effector: str | None
    tip: Vec3
    x_axis: Vec3
    carrying: _Carry | None = None


@dataclass
class _Interpreter:
    ws: Workstation
    goal: Goal | None
    store: StateStore
    settings: MotionSettings
    commands: list[Command] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        unit = self.ws.length_unit
        if unit not in METERS_PER_UNIT:
            raise InterpretationError(f"unknown length unit {unit!r}", name=self.ws.name)
        self.unit = unit
        self.per_m = 1.0 / METERS_PER_UNIT[unit]
        self.per_mm = 0.001 * self.per_m
        self.tolerance = self.settings.location_tolerance_m * self.per_m
        self._rule_shapes: dict[str, Shape | None] = {}
        self._kinds: dict[str, str] = {}
        self.clearance = self.settings.clearance_m * self.per_m
        self.side = self.settings.side_clearance_m * self.per_m
        self.shapes: dict[str, Shape] = {}
        for obj in self.ws.objects:
            shape = self.ws.shape_of(obj.name)
            if shape is not None and shape.cls == "BoxyShape" and shape.height is not None:
                self.shapes[obj.name] = shape
        self.volume = self._work_volume()
        self._boxes: dict[str, BoundingBox] | None = None
        self._poses: dict[str, Pose] = {}  # the world poses the boxes were made from
        self._index = ObstacleIndex(self._cell_size())
        # goal knowledge: each goal kit's design, tray, slot of each part and place in its box
        self.kit_design: dict[str, str] = {}
        self.kit_tray: dict[str, str] = {}
        self.part_slot: dict[tuple[str, str], str] = {}
        self.slot_part: dict[tuple[str, str], str] = {}  # (kit, slot) -> the goal's part there
        self.goal_tray: dict[str, str] = {}  # kit -> the goal's kit tray
        self.placed: dict[tuple[str, str], str] = {}  # (kit, slot) -> the part put there
        self.unmade: dict[str, tuple[str, str]] = {}  # kits created, not yet in the state
        self._resting: dict[str, dict[str, Rest]] = {}  # design -> where its parts rest
        if self.goal is not None:
            for kit in self.goal.kits:
                self.kit_design[kit.kit] = kit.design
                self.kit_tray[kit.kit] = kit.kit_tray
                self.goal_tray[kit.kit] = kit.kit_tray
                for slot, part in kit.parts:
                    self.part_slot[(kit.kit, part)] = slot
                    self.slot_part[(kit.kit, slot)] = part
        # the same, by kit: (place in part_slot, part, slot), in part_slot's order
        self.kit_parts: dict[str, list[tuple[int, str, str]]] = {}
        for place, ((kit_name, part_name), slot_name) in enumerate(self.part_slot.items()):
            self.kit_parts.setdefault(kit_name, []).append((place, part_name, slot_name))
        self.tray_kits: dict[str, dict[str, None]] = {}  # kit tray -> kits made of it
        for kit_name, tray_name in self.kit_tray.items():
            self.tray_kits.setdefault(tray_name, {})[kit_name] = None
        robot = self.ws.robot.name
        effector = self.ws.robot_end_effector

        def start(view: StateView) -> tuple[_Robot, Vec3]:
            flange = view.world_pose(robot)
            if effector is None:
                return _Robot(robot, None, flange.point, _snap(flange.x_axis)), _snap(flange.x_axis)
            frame = view.world_pose(effector)
            return _Robot(robot, effector, self._tip(frame, effector), frame.x_axis), _snap(
                flange.x_axis
            )

        self.robot, self.arm_x = self.store.transact(start)
        self.start_effector = effector

    # ---- static knowledge --------------------------------------------------------------------
    def _cell_size(self) -> float:
        """The obstacle grid's cell: 16 times the median footprint side of the obstacles.

        Larger cells mean fewer squares to visit along a way and more boxes to look at in
        each; on the workstation generated for 1,000 kits (parts 0.1 m long, parts trays
        1 m), in one series of runs, interpreting 1,000 kits took 25 s with cells of 2
        median sides, 16 s with 8, 13 s with 16, 12.6 s with 32.
        """
        sides = sorted(
            max(shape.length or 0.0, shape.width or 0.0) for shape in self.shapes.values()
        )
        sides = [side for side in sides if side > 0.0]
        return 16.0 * sides[len(sides) // 2] if sides else self.per_m

    def _set_kit_tray(self, kit: str, tray: str) -> None:
        old = self.kit_tray.get(kit)
        if old is not None:
            self.tray_kits.get(old, {}).pop(kit, None)
        self.kit_tray[kit] = tray
        self.tray_kits.setdefault(tray, {})[kit] = None

    def _tray_parts(self, tray: str) -> list[str]:
        """The goal's parts of the kits of a kit tray, in the goal's order."""
        entries = [e for kit in self.tray_kits.get(tray, ()) for e in self.kit_parts.get(kit, ())]
        entries.sort()
        return [part for _, part, _ in entries]

    def _work_volume(self) -> tuple[Vec3, Vec3] | None:
        volume = self.ws.node(self.ws.robot.name).child("WorkVolume")
        if volume is None:
            return None
        points = []
        for element in ("MinimumPoint", "MaximumPoint"):
            point = volume.child(element)
            if not isinstance(point, Node):
                return None
            try:
                points.append(tuple(float(point.text(c) or "nan") for c in ("X", "Y", "Z")))
            except ValueError:
                return None
        low, high = points
        return (low[0], low[1], low[2]), (high[0], high[1], high[2])

    def _length(self, effector: str) -> float:
        text = self.ws.node(effector).text("Length")
        try:
            return float(text) if text else 0.0
        except ValueError:
            raise InterpretationError(
                "end effector Length is not a number", name=effector
            ) from None

    def _tip(self, frame: Pose, effector: str | None) -> Vec3:
        """The controlled point of an end effector at ``frame`` (its origin)."""
        return frame.point if effector is None else frame.apply((0.0, 0.0, self._length(effector)))

    def _sku(self, name: str) -> str | None:
        return self.ws.object(name).sku if self.ws.has_object(name) else None

    def _check_handles(self, step: StepLike, obj: str, sku: str | None) -> None:
        effector = self.robot.effector
        if effector is None:
            raise InterpretationError(
                f"{step.action}: the robot holds no end effector to grasp {obj}", name=obj
            )
        if sku is None or sku not in self.ws.skus:
            raise InterpretationError(f"{step.action}: {obj} has no stock keeping unit", name=obj)
        handlers = self.ws.skus[sku].end_effectors
        if effector not in handlers:
            can = ", ".join(handlers) or "no end effector"
            raise InterpretationError(
                f"{step.action}: end effector {effector} cannot handle {obj} "
                f"(SKU {sku} is handled by {can})",
                name=obj,
            )

    # ---- reading poses -----------------------------------------------------------------------
    def _world(self, view: StateView, step: StepLike, name: str) -> Pose:
        try:
            return view.world_pose(name)
        except KitpipeError as exc:
            raise InterpretationError(
                f"{step.action}: {name} has no pose in the pose database ({exc.message})",
                name=name,
            ) from None

    def _obstacles(self, view: StateView, exclude: set[str]) -> Excluding:
        """The obstacle boxes but those of ``exclude``, as an index of where they are.

        Boxes are read from the state once and then kept up to date: only what the robot
        carries moves, and its boxes are read again when it is released.
        """
        if self._boxes is None:
            self._boxes = {}
            self._refresh_boxes(view, list(self.shapes))
        return Excluding(self._index, exclude)

    def _refresh_boxes(self, view: StateView, names: Sequence[str]) -> None:
        assert self._boxes is not None
        wanted = [n for n in names if n in self.shapes]
        try:
            poses = view.world_poses(wanted)
        except KitpipeError:
            poses = {}
            for n in wanted:
                try:
                    poses[n] = view.world_pose(n)
                except KitpipeError:
                    continue  # an object without a pose is no obstacle
        for name in wanted:
            if name in poses:
                box = bounding_box(poses[name], self.shapes[name])
                self._boxes[name] = box
                self._poses[name] = poses[name]
                self._index.put(name, box)
            else:
                self._boxes.pop(name, None)
                self._poses.pop(name, None)
                self._index.remove(name)

    def _carried_names(self) -> set[str]:
        carry = self.robot.carrying
        return set() if carry is None else set(carry.names)

    # ---- emitting ------------------------------------------------------------------------------
    def _move(
        self,
        view: StateView,
        step: StepLike,
        target: Vec3,
        *,
        x_axis: Vec3 | None = None,
        exclude: set[str] | None = None,
        stop_above: bool = False,
    ) -> None:
        """Go from the controlled point's place to ``target`` by a safe transfer.

        With ``stop_above`` the transfer ends at the approach point above ``target``.
        """
        carry = self.robot.carrying
        hang = carry.hang if carry else 0.0
        reach = (carry.reach if carry else 0.0) + self.side
        obstacles = self._obstacles(view, self._carried_names() | (exclude or set()))
        start = self.robot.tip
        points = safe_path(
            start, target, obstacles, radius=reach, hang=hang, clearance=self.clearance
        )
        if stop_above and len(points) > 1:
            points = points[:-1]
        points = [_snap(p) for p in points]
        x_old = self.robot.x_axis
        if self.robot.effector is None:
            x_new = self.arm_x  # the end of the arm cannot turn
        else:
            x_new = _snap(x_axis) if x_axis is not None else x_old
        if points and points[-1] == start:
            points = []
        if not points:
            if x_new == x_old:
                return
            points = [start]  # a turn on the spot
        # the gripper turns on the way, once it has risen from where it was (a held object
        # turns above everything, in the reach its carry keeps free whatever its heading)
        turn_at = 1 if len(points) > 2 else len(points) - 1
        poses = [CrclPose(p, DOWN, x_old if i < turn_at else x_new) for i, p in enumerate(points)]
        self._check_volume(step, points)
        if len(poses) == 1:
            self.commands.append(MoveTo(poses[0]))
        else:
            self.commands.append(MoveThroughTo(tuple(poses)))
        self.robot.tip = points[-1]
        self.robot.x_axis = x_new

    def _check_volume(self, step: StepLike, points: Sequence[Vec3]) -> None:
        if self.volume is None:
            return
        low, high = self.volume
        for p in points:
            if any(p[i] < low[i] - 1e-9 or p[i] > high[i] + 1e-9 for i in range(3)):
                self.warnings.append(
                    f"{step.action} {' '.join(step.args)}: target "
                    f"({p[0]:g}, {p[1]:g}, {p[2]:g}) is outside the robot's work volume"
                )
                return

    # ---- recording the robot's pose ----------------------------------------------------------
    def _effector_frame(self, tip: Vec3, x_axis: Vec3) -> Pose:
        """The end effector's frame (Z down) when its controlled point is at ``tip``."""
        length = self._length(self.robot.effector) if self.robot.effector else 0.0
        return Pose((tip[0], tip[1], tip[2] + length), x_axis, DOWN)

    def _record_robot(self, view: StateView, step: StepLike) -> None:
        """Move the robot in the state so that its controlled point is where it now is."""
        robot = self.robot.name
        frame = self._effector_frame(self.robot.tip, self.robot.x_axis)
        # as in the Kitting Viewer: the gantry keeps its axes and its quill ends at the end
        # effector's origin; the end effector turns about the quill
        effector = self.robot.effector
        if effector is not None:
            both = self._worlds(view, step, (robot, effector))
            world = both[robot]
        else:
            world = self._world(view, step, robot)
        new_world = Pose(frame.point, world.x_axis, world.z_axis)
        ref = self.ws.robot.ref_object or self.ws.name  # a robot stays where it is mounted
        ref_world = self._world(view, step, ref) if ref != self.ws.name else None
        local = new_world.relative_to(ref_world) if ref_world is not None else new_world
        view.move(robot, ref, local)
        if effector is not None:
            rel = self._on_quill(frame, new_world)
            if rel != both[effector].relative_to(world):
                view.move(effector, robot, rel)

    @staticmethod
    def _on_quill(frame: Pose, robot_world: Pose) -> Pose:
        """The pose relative to the robot of an end effector whose frame is ``frame``: at the
        quill's end, turned about it."""
        turned = frame.relative_to(robot_world)
        return Pose((0.0, 0.0, 0.0), _snap(turned.x_axis), _snap(turned.z_axis))

    def _attach(self, view: StateView, step: StepLike, obj: str, to: str) -> None:
        both = self._worlds(view, step, (obj, to))
        view.move(obj, to, both[obj].relative_to(both[to]))

    def _worlds(self, view: StateView, step: StepLike, names: tuple[str, ...]) -> dict[str, Pose]:
        try:
            return view.world_poses(names)
        except KitpipeError:
            return {name: self._world(view, step, name) for name in names}

    def _put(self, view: StateView, step: StepLike, obj: str, on: str, world: Pose) -> None:
        base = self._world(view, step, on)
        view.move(obj, on, world.relative_to(base))

    # ---- grasping and releasing ----------------------------------------------------------------
    def _grasp(self, view: StateView, step: StepLike, obj: str, tip: Vec3) -> None:
        """Descend onto ``obj`` with the controlled point at ``tip`` and close the gripper."""
        self._check_grasp(view, step, obj, tip)
        self._move(view, step, tip, x_axis=GRASP_X, exclude={obj})
        self.commands.append(CloseGripper())
        self._record_robot(view, step)
        effector = self.robot.effector or ""
        contents = view.contents(obj)
        names = (obj, *contents)
        if self._boxes is not None:
            boxes = [self._boxes[n] for n in names if n in self._boxes]
        else:
            shaped = [n for n in names if n in self.shapes]
            poses = view.world_poses(shaped)
            boxes = [bounding_box(poses[n], self.shapes[n]) for n in shaped]
        box = merge(boxes)
        self._attach(view, step, obj, effector)
        if box is None:
            self.robot.carrying = _Carry(obj, names, 0.0, 0.0)
            return
        reach = max(
            abs(c - t)
            for c, t in (
                (box.low[0], tip[0]),
                (box.high[0], tip[0]),
                (box.low[1], tip[1]),
                (box.high[1], tip[1]),
            )
        )
        self.robot.carrying = _Carry(obj, names, max(0.0, tip[2] - box.low[2]), reach * 2**0.5)

    def _release(
        self, view: StateView, step: StepLike, obj: str, meant: str, target: Pose, gap: float
    ) -> None:
        """Carry ``obj`` to ``gap`` above ``target`` (world), open the gripper; it rests at
        ``target`` on the surface of ``meant``, located relative to what the Kitting Viewer
        locates it relative to there. Stops if it would not rest on ``meant``."""
        effector = self.robot.effector or ""
        held = self._world(view, step, obj).relative_to(self._world(view, step, effector))
        frame = target.compose(held.inverse())  # where the end effector must be
        tip = self._tip(frame, effector)
        origin = (target.point[0], target.point[1], target.point[2] + gap)
        on = self._check_release(view, step, obj, meant, origin)
        self._move(view, step, (tip[0], tip[1], tip[2] + gap), x_axis=frame.x_axis)
        self.commands.append(OpenGripper())
        self._record_robot(view, step)
        self._put(view, step, obj, on, target)
        carried = self.robot.carrying
        self.robot.carrying = None
        if carried is not None and self._boxes is not None:
            self._refresh_boxes(view, carried.names)

    # ---- checking grasps and releases against the Kitting Viewer's rules ----------------------
    def _kind(self, name: str) -> str:
        kind = self._kinds.get(name)
        if kind is None:
            if self.ws.has_object(name):
                kind = self._kinds[name] = self.ws.kind(name)
            else:  # (not kept: a kit the plan makes)
                return "Kit" if name in self.kit_design else "Other"
        return kind

    def _rule_shape(self, name: str) -> Shape | None:
        """The shape the evaluator gives an object: a work table's own, else its SKU's."""
        if name not in self._rule_shapes:
            shape = None
            if self.ws.has_object(name):
                if self._kind(name) == "WorkTable":
                    shape = self.ws.shape_of(name)
                else:
                    sku = self.ws.object(name).sku
                    shape = self.ws.skus[sku].shape if sku in self.ws.skus else None
            self._rule_shapes[name] = (
                shape if shape is not None and shape.cls == "BoxyShape" else None
            )
        return self._rule_shapes[name]

    def _candidates(
        self, view: StateView, step: StepLike, point: Vec3, also: str | None = None
    ) -> list[Candidate]:
        """What lies at ``point`` for the rules (and ``also``), what the robot carries left out.

        Their poses are those the obstacle boxes were made from: only what the robot carries
        moves, and it is read again when it is released.
        """
        self._obstacles(view, set())  # the index is read once, then kept up to date
        reach = self.per_mm
        x, y, _ = point
        names = [
            name
            for name in self._index.names_near(point, reach, self._carried_names())
            if (box := self._index.box(name)) is not None
            and box.low[0] - reach <= x <= box.high[0] + reach
            and box.low[1] - reach <= y <= box.high[1] + reach
        ]
        if also is not None and also not in names:
            names.append(also)
        out = []
        for name in names:
            kind = self._kind(name)
            shape = self._rule_shape(name)
            if kind not in SURFACE_KINDS or shape is None:
                continue
            world = self._poses.get(name) or self._world(view, step, name)
            length, width, height = shape.length or 0.0, shape.width or 0.0, shape.height or 0.0
            out.append(Candidate(name, kind, world, length, width, height, bool(shape.has_top)))
        return out

    def _ref_of(self, view: StateView, name: str) -> tuple[str | None, str | None]:
        """An object's reference object and its kind."""
        ref = view.ref_object(name)
        return ref, self._kind(ref) if ref is not None else None

    def _check_release(
        self, view: StateView, step: StepLike, obj: str, meant: str, origin: Vec3
    ) -> str:
        """What ``obj`` will be located relative to once released with its origin at
        ``origin`` on ``meant``; an error if the Kitting Viewer would not put it there."""
        kind = self._kind(obj)
        candidates = self._candidates(view, step, origin, also=meant)
        found = resting_surface(kind, origin, candidates, self.tolerance)
        if found is not None and found[0].name == meant:
            return located_on(kind, found[0], *self._ref_of(view, meant))
        intended = next((c for c in candidates if c.name == meant), None)
        lands = f"rest on {found[0].name}" if found is not None else "stay in the air"
        why = (
            f"released {describe_miss(intended, origin, self.per_mm, self.tolerance)}"
            if intended is not None
            else f"{meant} has no upward surface"
        )
        raise InterpretationError(
            f"{step.action} {' '.join(step.args)}: {obj} would {lands}, not on {meant} "
            f"({why}; location tolerance {self.tolerance / self.per_mm:g} mm)",
            name=obj,
        )

    def _check_grasp(self, view: StateView, step: StepLike, obj: str, tip: Vec3) -> None:
        """An error unless a gripper closing with its controlled point at ``tip`` takes ``obj``."""
        under = gripped(tip, self._candidates(view, step, tip), self.tolerance, self.per_mm)
        got = taken(under, *self._ref_of(view, under.name)) if under is not None else None
        if got == obj:
            return
        raise InterpretationError(
            f"{step.action} {' '.join(step.args)}: the gripper would take "
            f"{got or 'nothing'}, not {obj} (at ({tip[0]:g}, {tip[1]:g}, {tip[2]:g}))",
            name=obj,
        )

    # ---- the actions ---------------------------------------------------------------------------
    def step(self, step: StepLike, number: int | None = None) -> None:
        """Carry out a plan step (``number``: its place in the plan, from 1) in one transaction."""
        handler = _HANDLERS.get(step.action)
        if handler is None:
            raise InterpretationError(
                f"unknown plan action {step.action!r} (known: {', '.join(_HANDLERS)})",
                name=step.action,
            )
        args = step.args
        need = _ARITY[step.action]
        if len(args) < need:
            raise InterpretationError(
                f"{step.action} takes {need} arguments, the plan gives {len(args)}",
                name=step.action,
            )
        self.commands.append(Message(f"{step.action} {' '.join(args)}".strip()))
        self.store.transact(lambda view: handler(self, view, step), action=number)

    def take_kit_tray(self, view: StateView, step: StepLike) -> None:
        tray = step.args[1]
        self._take_tray_like(view, step, tray, tray)

    def _take_tray_like(self, view: StateView, step: StepLike, obj: str, tray: str) -> None:
        self._check_handles(step, tray, self._sku(tray))
        if self.robot.carrying is not None:
            raise InterpretationError(
                f"{step.action}: the robot already holds {self.robot.carrying.name}", name=obj
            )
        origin = self._world(view, step, tray).point
        self._grasp(view, step, obj, origin)

    def place_kit_tray(self, view: StateView, step: StepLike) -> None:
        tray, table = step.args[1], step.args[2]
        self._require_holding(step, tray)
        table_world = self._world(view, step, table)
        shape = self.shapes.get(table)
        top = shape.height if shape is not None and shape.height is not None else 0.0
        x, y = self._tray_spot(view, tray, table, table_world)
        point = table_world.apply((x, y, top))
        target = Pose(point, table_world.x_axis, table_world.z_axis)
        self._release(view, step, tray, table, target, self.settings.release_gap_m * self.per_m)

    def _tray_spot(
        self, view: StateView, tray: str, table: str, table_world: Pose
    ) -> tuple[float, float]:
        """Where on the table (its frame) a kit tray goes: nearest the middle of its parts.

        The table's origin when the setting is off, when shapes or parts are unknown, or when
        something else already lies on the table.
        """
        table_shape, tray_shape = self.shapes.get(table), self.shapes.get(tray)
        if not self.settings.kit_tray_near_parts or table_shape is None or tray_shape is None:
            return (0.0, 0.0)
        if any(child != tray for child in view.children(table)):
            return (0.0, 0.0)
        parts = self._tray_parts(tray)
        try:
            worlds = view.world_poses(parts)
        except KitpipeError:
            return (0.0, 0.0)
        if not parts or len(worlds) != len(parts):
            return (0.0, 0.0)
        to_table = table_world.inverse()
        local = [to_table.apply(worlds[p].point) for p in parts]
        spot = []
        for axis, (table_size, tray_size) in enumerate(
            ((table_shape.length, tray_shape.length), (table_shape.width, tray_shape.width))
        ):
            free = max(0.0, ((table_size or 0.0) - (tray_size or 0.0)) / 2 - self.side)
            middle = sum(p[axis] for p in local) / len(local)
            spot.append(min(free, max(-free, middle)))
        return (spot[0], spot[1])

    def create_kit(self, view: StateView, step: StepLike) -> None:
        kit, tray = step.args[0], step.args[1]
        design = self.kit_design.get(kit) or self._design_for_tray(step, kit, tray)
        self.kit_design[kit] = design
        self._set_kit_tray(kit, tray)
        self._world(view, step, tray)
        # the kit comes to be, in the state as in the Kitting Viewer's world, when the first
        # part is put into its tray (or when it is taken away empty)
        self.unmade[kit] = (design, tray)

    def _make_kit(self, view: StateView, kit: str) -> None:
        """The kit in the state, if the plan has created it and it is not there yet."""
        unmade = self.unmade.pop(kit, None)
        if unmade is not None:
            view.create_kit(kit, design=unmade[0], tray=unmade[1])

    def _design_for_tray(self, step: StepLike, kit: str, tray: str) -> str:
        sku = self._sku(tray)
        designs = [d.name for d in self.ws.kit_designs.values() if d.kit_tray_sku == sku]
        if len(designs) != 1:
            raise InterpretationError(
                f"{step.action}: the goal does not name the design of {kit}, and "
                f"{len(designs)} kit designs use kit trays of SKU {sku}",
                name=kit,
            )
        return designs[0]

    def look_for_part(self, view: StateView, step: StepLike) -> None:
        part = step.args[1]
        self._check_handles(step, part, self._sku(part))
        top = self._part_top(view, step, part)
        self._move(view, step, top, x_axis=GRASP_X, exclude={part}, stop_above=True)
        self._record_robot(view, step)

    def _part_top(self, view: StateView, step: StepLike, part: str) -> Vec3:
        world = self._world(view, step, part)
        shape = self.shapes.get(part)
        height = shape.height if shape is not None and shape.height is not None else 0.0
        return world.apply((0.0, 0.0, height))

    def take_part(self, view: StateView, step: StepLike) -> None:
        part = step.args[1]
        self._check_handles(step, part, self._sku(part))
        if self.robot.carrying is not None:
            raise InterpretationError(
                f"{step.action}: the robot already holds {self.robot.carrying.name}", name=part
            )
        vessel = view.ref_object(part)
        self._grasp(view, step, part, self._part_top(view, step, part))
        if (
            vessel is not None
            and self.ws.has_object(vessel)
            and self.ws.is_a(vessel, "PartsTrayWithParts")
        ):
            left = [c for c in view.children(vessel) if self.ws.is_a(c, "Part")]
            if not left:
                view.remove_parts_tray(vessel)

    def take_part_elsewhere(self, view: StateView, step: StepLike) -> None:
        """take-part-from-table and take-part-from-kit: a part where it lies (fallen onto a
        work table, or put down off its slot in its kit), taken as look-for-part and
        take-part take one from a parts vessel."""
        part = step.args[1]
        self._check_handles(step, part, self._sku(part))
        if self.robot.carrying is not None:
            raise InterpretationError(
                f"{step.action}: the robot already holds {self.robot.carrying.name}", name=part
            )
        top = self._part_top(view, step, part)
        self._move(view, step, top, x_axis=GRASP_X, exclude={part}, stop_above=True)
        self._grasp(view, step, part, top)
        for key in [k for k, v in self.placed.items() if v == part]:
            del self.placed[key]  # (it goes into its slot again)

    def place_part(self, view: StateView, step: StepLike) -> None:
        part, kit = step.args[1], step.args[2]
        self._require_holding(step, part)
        design_name = self.kit_design.get(kit)
        tray = self.kit_tray.get(kit)
        if design_name is None or tray is None:
            raise InterpretationError(
                f"{step.action}: kit {kit} was not created by the plan", name=kit
            )
        slot = self._slot(step, kit, design_name, part)
        self._make_kit(view, kit)
        target = self._world(view, step, tray).compose(self._slot_pose(kit, design_name, slot))
        gap = self.settings.part_release_gap_m * self.per_m
        self._release(
            view, step, part, self._part_support(kit, design_name, slot, tray), target, gap
        )

    def _part_support(self, kit: str, design_name: str, slot: Slot, tray: str) -> str:
        """What the part of ``slot`` rests on: the kit tray, or the part in the slot below it
        (placed by this plan, or by an earlier one, as the goal says)."""
        support = self._rests(design_name)[slot.name].on
        if support is None:
            return tray
        below = self.placed.get((kit, support)) or self.slot_part.get((kit, support))
        return below or tray

    def _slot_pose(self, kit: str, design_name: str, slot: Slot) -> Pose:
        """Where the part of ``slot`` goes, relative to the kit tray: where the goal puts the
        part it names for the slot, else where a part of the slot rests (``resting_slots``)."""
        goal_part = self.slot_part.get((kit, slot.name))
        if goal_part is not None and self.goal is not None:
            state = self.goal.state
            tray = self.goal_tray.get(kit)
            if tray is not None and state.has_object(goal_part) and state.has_object(tray):
                part_obj, tray_obj = state.object(goal_part), state.object(tray)
                if (
                    part_obj.ref_object == tray_obj.ref_object == kit
                    and part_obj.pose is not None
                    and tray_obj.pose == IDENTITY
                ):
                    return part_obj.pose  # (as the goal writes it, with no rounding)
                return state.world_pose(goal_part).relative_to(state.world_pose(tray))
        return self._rests(design_name)[slot.name].pose

    def _rests(self, design_name: str) -> dict[str, Rest]:
        """Where the parts of a design rest in its kit tray, by slot (computed once)."""
        rest = self._resting.get(design_name)
        if rest is None:
            design = self.ws.kit_design(design_name)
            rest = self._resting[design_name] = resting_slots(self.ws, design)
        return rest

    def _slot(self, step: StepLike, kit: str, design_name: str, part: str) -> Slot:
        """The slot of the kit ``part`` goes to (recorded as filled by it)."""
        design = self.ws.kit_design(design_name)
        wanted = self.part_slot.get((kit, part))
        sku = self._sku(part)
        slots = [s for s in design.slots if (kit, s.name) not in self.placed and s.sku == sku]
        chosen = next((s for s in slots if s.name == wanted), None)
        if chosen is None:
            # the goal puts another part of the SKU there, or says nothing: first free slot
            taken = {s for _, _, s in self.kit_parts.get(kit, ())}
            free = [s for s in slots if s.name not in taken] or slots
            if not free:
                raise InterpretationError(
                    f"{step.action}: kit {kit} has no free slot for {part} (SKU {sku})",
                    name=part,
                )
            chosen = free[0]
        self.placed[(kit, chosen.name)] = part
        return chosen

    def order_picks(self, units: list[tuple[StepLike, ...]]) -> list[tuple[StepLike, ...]]:
        """Part picks into one kit, in the order that makes the robot's way shortest.

        The way is measured in the horizontal plane: from where the robot is, to each part and
        on to its slot. All orders are tried for up to 7 parts, the nearest part next for more.
        The plan's order is kept where a part rests on another or a place is unknown.
        """
        kit = units[0][-1].args[2]
        design_name, tray = self.kit_design.get(kit), self.kit_tray.get(kit)
        if design_name is None or tray is None:
            return units
        design = self.ws.kit_design(design_name)
        if any(rest.on is not None for rest in self._rests(design_name).values()):
            return units
        parts = [unit[0].args[1] for unit in units]
        wanted = {self.part_slot.get((kit, p)) for p in parts}
        slots = {s.name: s for s in design.slots}
        if None in wanted or not wanted <= set(slots) or len(wanted) != len(parts):
            return units  # slots chosen as the parts come: keep the plan's order

        def places(view: StateView) -> tuple[dict[str, Pose], Pose]:
            return view.world_poses([*parts]), view.world_pose(tray)

        try:
            worlds, tray_world = self.store.transact(places)
        except KitpipeError:
            return units
        if len(worlds) != len(parts):
            return units
        pick = {p: worlds[p].point[:2] for p in parts}
        drop = {p: tray_world.apply(slots[self.part_slot[(kit, p)]].pose.point)[:2] for p in parts}
        here = self.robot.tip[:2]

        def way(order: Sequence[str]) -> float:
            total, at = 0.0, here
            for p in order:
                total += math.dist(at, pick[p]) + math.dist(pick[p], drop[p])
                at = drop[p]
            return total

        if len(parts) <= 7:
            best = min(itertools.permutations(parts), key=way)
        else:
            best_list: list[str] = []
            at, left = here, list(parts)
            while left:
                nxt = min(left, key=lambda p: math.dist(at, pick[p]))
                best_list.append(nxt)
                left.remove(nxt)
                at = drop[nxt]
            best = tuple(best_list)
        if way(best) >= way(parts) - 1e-9:
            return units
        by_part = dict(zip(parts, units, strict=True))
        return [by_part[p] for p in best]

    def take_kit(self, view: StateView, step: StepLike) -> None:
        kit, tray = step.args[1], step.args[2]
        self._make_kit(view, kit)
        self._take_tray_like(view, step, kit, tray)

    def place_kit(self, view: StateView, step: StepLike) -> None:
        kit, box = step.args[1], step.args[2]
        self._require_holding(step, kit)
        box_world = self._world(view, step, box)
        local = self._goal_kit_pose(kit, box)
        target = box_world.compose(local)
        gap = self.settings.release_gap_m * self.per_m
        self._release(view, step, kit, self._kit_support(view, kit, box), target, gap)

    def _kit_support(self, view: StateView, kit: str, box: str) -> str:
        """What a kit rests on in its box: the kit tray the goal puts it on (kits in layers),
        else the box's large container."""
        if self.goal is not None and self.goal.state.has_object(kit):
            ref = self.goal.state.object(kit).ref_object
            if ref is not None and ref != box and self._kind(ref) == "KitTray":
                return ref
        containers = [c for c in view.children(box) if self._kind(c) == "LargeContainer"]
        return containers[0] if containers else box

    def _goal_kit_pose(self, kit: str, box: str) -> Pose:
        if self.goal is not None and self.goal.state.has_object(kit):
            obj = self.goal.state.object(kit)
            if obj.pose is not None:
                if obj.ref_object == box:
                    return obj.pose
                box_goal = self.goal.state.world_pose(box)
                return self.goal.state.world_pose(kit).relative_to(box_goal)
        return Pose((0.0, 0.0, 0.0))

    def attach_end_effector(self, view: StateView, step: StepLike) -> None:
        effector = step.args[1]
        if self.robot.effector is not None:
            raise InterpretationError(
                f"{step.action}: the robot already holds end effector {self.robot.effector}",
                name=effector,
            )
        frame = self._world(view, step, effector)
        # the bare tool changer keeps the arm's axes; the end effector is taken as it sits
        self._move(view, step, frame.point)
        self.commands.append(CloseToolChanger())
        self._record_robot(view, step)
        view.move(
            effector,
            self.robot.name,
            self._on_quill(frame, self._world(view, step, self.robot.name)),
        )
        self.robot.effector = effector
        self.robot.tip = self._tip(frame, effector)
        self.robot.x_axis = _snap(frame.x_axis)

    def detach_end_effector(self, view: StateView, step: StepLike) -> None:
        effector, holder = step.args[1], step.args[2]
        if self.robot.effector != effector:
            raise InterpretationError(
                f"{step.action}: the robot does not hold end effector {effector}", name=effector
            )
        if self.robot.carrying is not None:
            raise InterpretationError(
                f"{step.action}: the robot still holds {self.robot.carrying.name}", name=effector
            )
        holder_world = self._world(view, step, holder)
        # the end effector goes into the holder as NIST's files put it there: its X axis the
        # holder's, its Z axis down
        frame = Pose(holder_world.point, holder_world.x_axis, DOWN)
        self._move(view, step, self._tip(frame, effector), x_axis=frame.x_axis)
        self.commands.append(OpenToolChanger())
        self._record_robot(view, step)
        self.robot.effector = None
        self.robot.tip = holder_world.point
        self.robot.x_axis = self.arm_x
        self._attach(view, step, effector, holder)

    def _require_holding(self, step: StepLike, obj: str) -> None:
        held = self.robot.carrying.name if self.robot.carrying else None
        if held != obj:
            what = f"holds {held}" if held else "holds nothing"
            raise InterpretationError(f"{step.action}: the robot {what}, not {obj}", name=obj)

    # ---- the whole program ---------------------------------------------------------------------
    def ordered(self, steps: Sequence[StepLike]) -> Iterator[tuple[int, StepLike]]:
        """The plan's steps in the order they are carried out, each with its number in the
        plan (1 the first): runs of part picks into one kit in the order that makes the way
        shortest (``order_picks``), each run's order chosen when it is reached, from the state
        the steps before it left."""
        todo = list(steps)
        i = 0
        while i < len(todo):
            units, end = _pick_run(todo, i) if self.settings.order_picks else ([], i)
            if len(units) > 1:
                first: dict[int, int] = {}  # each unit's first step's number in the plan
                number = i + 1
                for unit in units:
                    first[id(unit)] = number
                    number += len(unit)
                for unit in self.order_picks(units):
                    for offset, step in enumerate(unit):
                        yield first[id(unit)] + offset, step
                i = end
                continue
            yield i + 1, todo[i]
            i += 1

    def action(self, step: StepLike, number: int | None = None) -> tuple[Command, ...]:
        """The commands of one plan action (its Message first), its changes recorded in the
        store in one transaction (as the plan's step ``number``, for a store keeping a
        history)."""
        start = len(self.commands)
        self.step(step, number)
        return tuple(self.commands[start:])

    def preamble(self) -> list[Command]:
        s = self.settings
        return [
            InitCanon(),
            SetLengthUnits(self.unit),
            SetRelativeSpeed(s.speed_percent),
            SetRelativeAcceleration(s.acceleration_percent),
            SetEndPointTolerance(s.end_point_tolerance_m * self.per_m),
            SetIntermediatePointTolerance(s.intermediate_point_tolerance_m * self.per_m),
            # the gripper's state at the start is not known (the Kitting Viewer: closed)
            *([OpenGripper()] if self.start_effector is not None else []),
        ]


_HANDLERS = {
    "take-kit-tray": _Interpreter.take_kit_tray,
    "place-kit-tray": _Interpreter.place_kit_tray,
    "create-kit": _Interpreter.create_kit,
    "take-kit": _Interpreter.take_kit,
    "place-kit": _Interpreter.place_kit,
    "look-for-part": _Interpreter.look_for_part,
    "take-part": _Interpreter.take_part,
    "place-part": _Interpreter.place_part,
    "take-part-from-table": _Interpreter.take_part_elsewhere,
    "take-part-from-kit": _Interpreter.take_part_elsewhere,
    "attach-end-effector": _Interpreter.attach_end_effector,
    "detach-end-effector": _Interpreter.detach_end_effector,
}
#: arguments each action needs (the SOAP signatures; the interpreter reads them by position)
_ARITY = {
    "take-kit-tray": 2,  # robot, kit_tray, box, end_effector, sku
    "place-kit-tray": 3,  # robot, kit_tray, work_table
    "create-kit": 2,  # kit, kit_tray, work_table
    "take-kit": 3,  # robot, kit, kit_tray, work_table, end_effector, sku
    "place-kit": 3,  # robot, kit, box
    "look-for-part": 2,  # robot, part, vessel, end_effector, sku
    "take-part": 2,  # robot, part, vessel
    "place-part": 3,  # robot, part, kit, work_table, sku
    "take-part-from-table": 2,  # robot, part, work_table, end_effector, sku
    "take-part-from-kit": 2,  # robot, part, kit, work_table, end_effector, sku
    "attach-end-effector": 2,  # robot, end_effector, holder
    "detach-end-effector": 3,  # robot, end_effector, holder
}


def _pick_unit(steps: Sequence[StepLike], i: int) -> tuple[StepLike, ...] | None:
    """The steps that pick and place one part from ``i`` ([look-for-part,] take, place)."""
    start = i
    if steps[i].action == "look-for-part":
        i += 1
    if (
        i + 1 >= len(steps)
        or steps[i].action != "take-part"
        or steps[i + 1].action != ("place-part")
    ):
        return None
    unit = tuple(steps[start : i + 2])
    if any(len(s.args) < _ARITY[s.action] for s in unit):
        return None
    part, robot = unit[0].args[1], unit[0].args[0]
    if any(s.args[1] != part or s.args[0] != robot for s in unit):
        return None
    return unit


def _pick_run(steps: Sequence[StepLike], i: int) -> tuple[list[tuple[StepLike, ...]], int]:
    """The part picks from ``i`` on, one after the other, by one robot into one kit."""
    units: list[tuple[StepLike, ...]] = []
    while i < len(steps):
        unit = _pick_unit(steps, i)
        if unit is None or (units and unit[-1].args[2] != units[0][-1].args[2]):
            break
        if units and unit[0].args[0] != units[0][0].args[0]:
            break
        units.append(unit)
        i += len(unit)
    return units, i


#: plan actions → CRCL commands one action at a time, on a state store (the closed loop's
#: interpreter): ``preamble()``, ``ordered(steps)``, ``action(step)``, ``warnings``
ActionInterpreter = _Interpreter


def interpret_plan(
    steps: Sequence[StepLike],
    poses: StateStore,
    *,
    workstation: Workstation,
    goal: Goal | None = None,
    settings: MotionSettings | None = None,
) -> Interpretation:
    """The CRCL program of a plan, with the warnings met on the way."""
    state = _Interpreter(workstation, goal, poses, settings or MotionSettings())
    for number, step in state.ordered(steps):
        state.step(step, number)
    commands = [*state.preamble(), *state.commands, EndCanon(0)]
    program = CrclProgram(tuple(commands), source=None, format="text")
    return Interpretation(program, tuple(state.warnings), len(steps))


def interpret(
    steps: Sequence[StepLike],
    poses: StateStore,
    *,
    workstation: Workstation,
    goal: Goal | None = None,
    settings: MotionSettings | None = None,
) -> CrclProgram:
    """The CRCL program of a plan: poses read from, and changes recorded in, ``poses``."""
    return interpret_plan(
        steps, poses, workstation=workstation, goal=goal, settings=settings
    ).program
