"""Plan steps + poses → a CRCL program.

Each plan action becomes a Message naming it and the robot commands that carry it out, with
poses read from the state store in the action's own transaction, in which the action's changes
are then recorded (the robot's new pose, what it grasped or released, a kit created, an emptied
PartsTrayWithParts removed). The steps are read by the names of their actions' parameters in
soap.owl (``kitpipe.pddl.soap_step``). Motion follows ``motion``: straight up out of where the
robot worked, the shortest way over what lies between, straight down onto the target. The
controlled point is the tip of the end effector (its origin, where it meets the tool changer,
plus its ``Length`` along its Z axis), or the tool changer without one. What the goal says of
each kit is indexed once (``goal_index``); runs of part picks into one kit are carried out in
the order that makes the way shortest (``picks``).

Grasp poses are those the Kitting Viewer's CloseGripper rule attaches at: the middle of the top
of a part, the origin (middle of the bottom) of a kit tray, gripper Z axis (0,0,-1). Tool
changes put the tool changer at the end effector's origin in its holder.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

from kitpipe.crcl.model import (
    CloseGripper,
    CloseToolChanger,
    Command,
    CrclProgram,
    EndCanon,
    InitCanon,
    Message,
    OpenGripper,
    OpenToolChanger,
    SetEndPointTolerance,
    SetIntermediatePointTolerance,
    SetLengthUnits,
    SetRelativeAcceleration,
    SetRelativeSpeed,
)
from kitpipe.errors import InterpretationError, KitpipeError
from kitpipe.interpreter import motion, picks
from kitpipe.interpreter.geometry import (
    BoundingBox,
    Excluding,
    ObstacleIndex,
    bounding_box,
    merge,
)
from kitpipe.interpreter.goal_index import GoalIndex
from kitpipe.interpreter.motion import DOWN, GRASP_X, Units, snap
from kitpipe.interpreter.rules import (
    SURFACE_KINDS,
    Candidate,
    describe_miss,
    gripped,
    located_on,
    resting_surface,
    taken,
)
from kitpipe.interpreter.settings import MotionSettings
from kitpipe.interpreter.state import StateStore, StateView
from kitpipe.ontology.goal import Goal, Rest, resting_slots
from kitpipe.ontology.pose import IDENTITY, Pose, Vec3
from kitpipe.ontology.workstation import Shape, Slot, Workstation
from kitpipe.pddl.steps import PlanStep, StepLike, soap_plan, soap_step

__all__ = ["ActionInterpreter", "Interpretation", "interpret", "interpret_plan"]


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
    """A robot as the plan goes: what it holds, where its controlled point is, and the
    commands written for it; what is fixed: the axes of the end of its arm (``arm_x``), the end
    effector it starts with and its work volume."""

    name: str
    effector: str | None
    tip: Vec3
    x_axis: Vec3
    arm_x: Vec3
    start_effector: str | None
    volume: tuple[Vec3, Vec3] | None
    commands: list[Command] = field(default_factory=list)
    carrying: _Carry | None = None


@dataclass(slots=True)
class _Kits:
    """The kits of the plan as it goes: their designs and kit trays (the goal's, and those of
    kits the plan creates), the parts placed, the kits created but not yet in the state."""

    design: dict[str, str]  # kit -> its design
    tray: dict[str, str]  # kit -> its kit tray
    tray_kits: dict[str, dict[str, None]]  # kit tray -> kits made of it
    placed: dict[tuple[str, str], str] = field(default_factory=dict)  # (kit, slot) -> part
    unmade: dict[str, tuple[str, str]] = field(default_factory=dict)  # kit -> (design, tray)

    @classmethod
    def of(cls, goal: GoalIndex) -> _Kits:
        tray_kits: dict[str, dict[str, None]] = {}
        for kit_name, tray_name in goal.tray.items():
            tray_kits.setdefault(tray_name, {})[kit_name] = None
        return cls(dict(goal.design), dict(goal.tray), tray_kits)

    def set_tray(self, kit: str, tray: str) -> None:
        old = self.tray.get(kit)
        if old is not None:
            self.tray_kits.get(old, {}).pop(kit, None)
        self.tray[kit] = tray
        self.tray_kits.setdefault(tray, {})[kit] = None


@dataclass(slots=True)
class _Obstacles:
    """The obstacle boxes, read from the state once (``boxes`` None until then) and then kept
    up to date, with the world poses they were made from, and their index."""

    index: ObstacleIndex
    boxes: dict[str, BoundingBox] | None = None
    poses: dict[str, Pose] = field(default_factory=dict)


class _Interpreter:
    """Plan steps → commands, one step at a time, on a state store.

    What it knows before the first step is fixed: the workstation's ``shapes`` and the
    robot's work ``volume``, the goal's kits (``goal_index``), the ``units``. What the steps
    change is the ``robot``, the ``kits``, the ``obstacles`` (what the robot carries moves),
    the ``commands`` and ``warnings`` written; ``_kinds``, ``_rule_shapes`` and ``_resting``
    keep what is looked up in the workstation.
    """

    def __init__(
        self, ws: Workstation, goal: Goal | None, store: StateStore, settings: MotionSettings
    ) -> None:
        self.ws = ws
        self.goal = goal
        self.store = store
        self.settings = settings
        self.units = Units.of(ws, settings)
        self.shapes: dict[str, Shape] = {}
        for obj in ws.objects:
            shape = ws.shape_of(obj.name)
            if shape is not None and shape.cls == "BoxyShape" and shape.height is not None:
                self.shapes[obj.name] = shape
        self.goal_index = GoalIndex.of(goal)
        self.kits = _Kits.of(self.goal_index)
        self.obstacles = _Obstacles(ObstacleIndex(self._cell_size()))
        self.warnings: list[str] = []
        self._kinds: dict[str, str] = {}
        self._rule_shapes: dict[str, Shape | None] = {}
        self._resting: dict[str, dict[str, Rest]] = {}  # design -> where its parts rest
        self._reaches: dict[str | None, float] = {}  # end effector -> its cup's reach

        def start(view: StateView) -> dict[str, _Robot]:
            robots: dict[str, _Robot] = {}
            for obj in ws.robots:
                name = obj.name
                effector = ws.end_effector_of(name)
                flange = view.world_pose(name)
                arm_x = snap(flange.x_axis)
                if effector is None:
                    tip, x_axis = flange.point, arm_x
                else:
                    frame = view.world_pose(effector)
                    tip, x_axis = self._tip(frame, effector), frame.x_axis
                volume = motion.work_volume(ws, name)
                robots[name] = _Robot(name, effector, tip, x_axis, arm_x, effector, volume)
            return robots

        #: every robot of the workstation, by name; ``robot`` is the one the current step
        #: names (the first robot until a step names another)
        self.robots = store.transact(start)
        self.robot = self.robots[ws.robot.name]

    @property
    def commands(self) -> list[Command]:
        """The commands written so far for the current robot."""
        return self.robot.commands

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
        return 16.0 * sides[len(sides) // 2] if sides else self.units.per_m

    def _tray_parts(self, tray: str) -> list[str]:
        """The goal's parts of the kits of a kit tray, in the goal's order."""
        kit_parts = self.goal_index.kit_parts
        entries = [e for kit in self.kits.tray_kits.get(tray, ()) for e in kit_parts.get(kit, ())]
        entries.sort()
        return [part for _, part, _ in entries]

    def _tip(self, frame: Pose, effector: str | None) -> Vec3:
        """The controlled point of an end effector at ``frame`` (its origin)."""
        length = None if effector is None else motion.effector_length(self.ws, effector)
        return motion.tip_at(frame, length)

    def _sku(self, name: str) -> str | None:
        return self.ws.object(name).sku if self.ws.has_object(name) else None

    def _check_handles(self, step: PlanStep, obj: str, sku: str | None) -> None:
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
    def _world(self, view: StateView, step: PlanStep, name: str) -> Pose:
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
        if self.obstacles.boxes is None:
            self.obstacles.boxes = {}
            self._refresh_boxes(view, list(self.shapes))
        return Excluding(self.obstacles.index, exclude)

    def _refresh_boxes(self, view: StateView, names: Sequence[str]) -> None:
        cache = self.obstacles
        assert cache.boxes is not None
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
                cache.boxes[name] = box
                cache.poses[name] = poses[name]
                cache.index.put(name, box)
            else:
                cache.boxes.pop(name, None)
                cache.poses.pop(name, None)
                cache.index.remove(name)

    def _reach(self, effector: str | None) -> float:
        reach = self._reaches.get(effector)
        if reach is None:
            reach = self._reaches[effector] = motion.effector_reach(self.ws, effector)
        return reach

    def _carried_names(self) -> set[str]:
        carry = self.robot.carrying
        return set() if carry is None else set(carry.names)

    # ---- emitting ------------------------------------------------------------------------------
    def _move(
        self,
        view: StateView,
        step: PlanStep,
        target: Vec3,
        *,
        x_axis: Vec3 | None = None,
        exclude: set[str] | None = None,
        stop_above: bool = False,
    ) -> None:
        """Go from the controlled point's place to ``target`` by a safe transfer.

        With ``stop_above`` the transfer ends at the approach point above ``target``.
        """
        robot = self.robot
        carry = robot.carrying
        if robot.effector is None:
            x_new = robot.arm_x  # the end of the arm cannot turn
        else:
            x_new = snap(x_axis) if x_axis is not None else robot.x_axis
        moved = motion.transfer(
            robot.tip,
            target,
            self._obstacles(view, self._carried_names() | (exclude or set())),
            x_old=robot.x_axis,
            x_new=x_new,
            # what is carried and the cup itself keep the side clearance from what they pass
            radius=max(carry.reach if carry else 0.0, self._reach(robot.effector))
            + self.units.side,
            hang=carry.hang if carry else 0.0,
            clearance=self.units.clearance,
            stop_above=stop_above,
        )
        if moved is None:
            return
        move, points = moved
        self._check_volume(step, points)
        self.commands.append(move)
        robot.tip = points[-1]
        robot.x_axis = x_new

    def _check_volume(self, step: PlanStep, points: Sequence[Vec3]) -> None:
        volume = self.robot.volume
        if volume is None:
            return
        p = motion.outside(points, volume)
        if p is not None:
            self.warnings.append(
                f"{step.action} {' '.join(step.args)}: target "
                f"({p[0]:g}, {p[1]:g}, {p[2]:g}) is outside the robot's work volume"
            )

    # ---- recording the robot's pose ----------------------------------------------------------
    def _effector_frame(self, tip: Vec3, x_axis: Vec3) -> Pose:
        """The end effector's frame (Z down) when its controlled point is at ``tip``."""
        effector = self.robot.effector
        length = motion.effector_length(self.ws, effector) if effector else 0.0
        return motion.effector_frame(tip, x_axis, length)

    def _record_robot(self, view: StateView, step: PlanStep) -> None:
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
        # a robot stays where it is mounted
        ref = self.ws.object(robot).ref_object or self.ws.name
        ref_world = self._world(view, step, ref) if ref != self.ws.name else None
        local = new_world.relative_to(ref_world) if ref_world is not None else new_world
        view.move(robot, ref, local)
        if effector is not None:
            rel = motion.on_quill(frame, new_world)
            if rel != both[effector].relative_to(world):
                view.move(effector, robot, rel)

    def _attach(self, view: StateView, step: PlanStep, obj: str, to: str) -> None:
        both = self._worlds(view, step, (obj, to))
        view.move(obj, to, both[obj].relative_to(both[to]))

    def _worlds(self, view: StateView, step: PlanStep, names: tuple[str, ...]) -> dict[str, Pose]:
        try:
            return view.world_poses(names)
        except KitpipeError:
            return {name: self._world(view, step, name) for name in names}

    def _put(self, view: StateView, step: PlanStep, obj: str, on: str, world: Pose) -> None:
        base = self._world(view, step, on)
        view.move(obj, on, world.relative_to(base))

    # ---- grasping and releasing ----------------------------------------------------------------
    def _grasp(self, view: StateView, step: PlanStep, obj: str, tip: Vec3) -> None:
        """Descend onto ``obj`` with the controlled point at ``tip`` and close the gripper."""
        self._check_grasp(view, step, obj, tip)
        self._move(view, step, tip, x_axis=GRASP_X, exclude={obj})
        self.commands.append(CloseGripper())
        self._record_robot(view, step)
        effector = self.robot.effector or ""
        contents = view.contents(obj)
        names = (obj, *contents)
        if self.obstacles.boxes is not None:
            boxes = [self.obstacles.boxes[n] for n in names if n in self.obstacles.boxes]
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
        self, view: StateView, step: PlanStep, obj: str, meant: str, target: Pose, gap: float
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
        if carried is not None and self.obstacles.boxes is not None:
            self._refresh_boxes(view, carried.names)

    # ---- checking grasps and releases against the Kitting Viewer's rules ----------------------
    def _kind(self, name: str) -> str:
        kind = self._kinds.get(name)
        if kind is None:
            if self.ws.has_object(name):
                kind = self._kinds[name] = self.ws.kind(name)
            else:  # (not kept: a kit the plan makes)
                return "Kit" if name in self.kits.design else "Other"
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
        self, view: StateView, step: PlanStep, point: Vec3, also: str | None = None
    ) -> list[Candidate]:
        """What lies at ``point`` for the rules (and ``also``), what any robot carries left out
        (another robot holding something there moves it away first: the synchroniser keeps
        the robots apart).

        Their poses are those the obstacle boxes were made from: only what the robots carry
        moves, and it is read again when it is released.
        """
        self._obstacles(view, set())  # the index is read once, then kept up to date
        reach = self.units.per_mm
        x, y, _ = point
        carried = {n for r in self.robots.values() if r.carrying for n in r.carrying.names}
        names = [
            name
            for name in self.obstacles.index.names_near(point, reach, carried)
            if (box := self.obstacles.index.box(name)) is not None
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
            world = self.obstacles.poses.get(name) or self._world(view, step, name)
            length, width, height = shape.length or 0.0, shape.width or 0.0, shape.height or 0.0
            out.append(Candidate(name, kind, world, length, width, height, bool(shape.has_top)))
        return out

    def _ref_of(self, view: StateView, name: str) -> tuple[str | None, str | None]:
        """An object's reference object and its kind."""
        ref = view.ref_object(name)
        return ref, self._kind(ref) if ref is not None else None

    def _check_release(
        self, view: StateView, step: PlanStep, obj: str, meant: str, origin: Vec3
    ) -> str:
        """What ``obj`` will be located relative to once released with its origin at
        ``origin`` on ``meant``; an error if the Kitting Viewer would not put it there."""
        kind = self._kind(obj)
        candidates = self._candidates(view, step, origin, also=meant)
        found = resting_surface(kind, origin, candidates, self.units.tolerance)
        if found is not None and found[0].name == meant:
            return located_on(kind, found[0], *self._ref_of(view, meant))
        intended = next((c for c in candidates if c.name == meant), None)
        lands = f"rest on {found[0].name}" if found is not None else "stay in the air"
        why = (
            f"released {describe_miss(intended, origin, self.units.per_mm, self.units.tolerance)}"
            if intended is not None
            else f"{meant} has no upward surface"
        )
        raise InterpretationError(
            f"{step.action} {' '.join(step.args)}: {obj} would {lands}, not on {meant} "
            f"({why}; location tolerance {self.units.tolerance / self.units.per_mm:g} mm)",
            name=obj,
        )

    def _check_grasp(self, view: StateView, step: PlanStep, obj: str, tip: Vec3) -> None:
        """An error unless a gripper closing with its controlled point at ``tip`` takes ``obj``."""
        under = gripped(
            tip, self._candidates(view, step, tip), self.units.tolerance, self.units.per_mm
        )
        got = taken(under, *self._ref_of(view, under.name)) if under is not None else None
        if got == obj:
            return
        raise InterpretationError(
            f"{step.action} {' '.join(step.args)}: the gripper would take "
            f"{got or 'nothing'}, not {obj} (at ({tip[0]:g}, {tip[1]:g}, {tip[2]:g}))",
            name=obj,
        )

    # ---- the actions ---------------------------------------------------------------------------
    def step(self, step: StepLike, number: int | None = None) -> tuple[Command, ...]:
        """Carry out a plan step (``number``: its place in the plan, from 1) in one transaction;
        its commands (written for the robot it names).

        The step's arguments are read by the names of its action's parameters in soap.owl: an
        action soap.owl does not define, or another number of arguments, is a PddlError.
        """
        named = soap_step(step, number)
        handler = _HANDLERS.get(named.action)
        if handler is None:
            raise InterpretationError(
                f"the interpreter cannot carry out {named.action} "
                f"(it knows: {', '.join(_HANDLERS)})",
                name=named.action,
            )
        if "robot" in named.params and named.arg("robot") != self.robot.name:
            robot = self.robots.get(named.arg("robot"))
            if robot is None:
                where = f"step {number}: " if number is not None else ""
                raise InterpretationError(
                    f"{where}{named} is for {named.arg('robot')}, which is not a robot of the "
                    f"workstation ({', '.join(self.robots)})",
                    name=named.arg("robot"),
                )
            self.robot = robot
        start = len(self.commands)
        self.commands.append(Message(f"{named.action} {' '.join(named.args)}".strip()))
        self.store.transact(lambda view: handler(self, view, named), action=number)
        return tuple(self.commands[start:])

    def take_kit_tray(self, view: StateView, step: PlanStep) -> None:
        tray = step.arg("kit_tray")
        self._take_tray_like(view, step, tray, tray)

    def _take_tray_like(self, view: StateView, step: PlanStep, obj: str, tray: str) -> None:
        self._check_handles(step, tray, self._sku(tray))
        if self.robot.carrying is not None:
            raise InterpretationError(
                f"{step.action}: the robot already holds {self.robot.carrying.name}", name=obj
            )
        origin = self._world(view, step, tray).point
        self._grasp(view, step, obj, origin)

    def place_kit_tray(self, view: StateView, step: PlanStep) -> None:
        tray, table = step.arg("kit_tray"), step.arg("work_table")
        self._require_holding(step, tray)
        table_world = self._world(view, step, table)
        shape = self.shapes.get(table)
        top = shape.height if shape is not None and shape.height is not None else 0.0
        x, y = self._tray_spot(view, tray, table, table_world)
        point = table_world.apply((x, y, top))
        target = Pose(point, table_world.x_axis, table_world.z_axis)
        self._release(
            view, step, tray, table, target, self.settings.release_gap_m * self.units.per_m
        )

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
            free = max(0.0, ((table_size or 0.0) - (tray_size or 0.0)) / 2 - self.units.side)
            middle = sum(p[axis] for p in local) / len(local)
            spot.append(min(free, max(-free, middle)))
        return (spot[0], spot[1])

    def create_kit(self, view: StateView, step: PlanStep) -> None:
        kit, tray = step.arg("kit"), step.arg("kit_tray")
        design = self.kits.design.get(kit) or self._design_for_tray(step, kit, tray)
        self.kits.design[kit] = design
        self.kits.set_tray(kit, tray)
        self._world(view, step, tray)
        # the kit comes to be, in the state as in the Kitting Viewer's world, when the first
        # part is put into its tray (or when it is taken away empty)
        self.kits.unmade[kit] = (design, tray)

    def _make_kit(self, view: StateView, kit: str) -> None:
        """The kit in the state, if the plan has created it and it is not there yet."""
        unmade = self.kits.unmade.pop(kit, None)
        if unmade is not None:
            view.create_kit(kit, design=unmade[0], tray=unmade[1])

    def _design_for_tray(self, step: PlanStep, kit: str, tray: str) -> str:
        sku = self._sku(tray)
        designs = [d.name for d in self.ws.kit_designs.values() if d.kit_tray_sku == sku]
        if len(designs) != 1:
            raise InterpretationError(
                f"{step.action}: the goal does not name the design of {kit}, and "
                f"{len(designs)} kit designs use kit trays of SKU {sku}",
                name=kit,
            )
        return designs[0]

    def look_for_part(self, view: StateView, step: PlanStep) -> None:
        part = step.arg("part")
        self._check_handles(step, part, self._sku(part))
        top = self._part_top(view, step, part)
        self._move(view, step, top, x_axis=GRASP_X, exclude={part}, stop_above=True)
        self._record_robot(view, step)

    def _part_top(self, view: StateView, step: PlanStep, part: str) -> Vec3:
        world = self._world(view, step, part)
        shape = self.shapes.get(part)
        height = shape.height if shape is not None and shape.height is not None else 0.0
        return world.apply((0.0, 0.0, height))

    def take_part(self, view: StateView, step: PlanStep) -> None:
        part = step.arg("part")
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

    def take_part_elsewhere(self, view: StateView, step: PlanStep) -> None:
        """take-part-from-table and take-part-from-kit: a part where it lies (fallen onto a
        work table, or put down off its slot in its kit), taken as look-for-part and
        take-part take one from a parts vessel."""
        part = step.arg("part")
        self._check_handles(step, part, self._sku(part))
        if self.robot.carrying is not None:
            raise InterpretationError(
                f"{step.action}: the robot already holds {self.robot.carrying.name}", name=part
            )
        top = self._part_top(view, step, part)
        self._move(view, step, top, x_axis=GRASP_X, exclude={part}, stop_above=True)
        self._grasp(view, step, part, top)
        for key in [k for k, v in self.kits.placed.items() if v == part]:
            del self.kits.placed[key]  # (it goes into its slot again)

    def place_part(self, view: StateView, step: PlanStep) -> None:
        part, kit = step.arg("part"), step.arg("kit")
        self._require_holding(step, part)
        design_name = self.kits.design.get(kit)
        tray = self.kits.tray.get(kit)
        if design_name is None or tray is None:
            raise InterpretationError(
                f"{step.action}: kit {kit} was not created by the plan", name=kit
            )
        slot = self._slot(step, kit, design_name, part)
        self._make_kit(view, kit)
        target = self._world(view, step, tray).compose(self._slot_pose(kit, design_name, slot))
        gap = self.settings.part_release_gap_m * self.units.per_m
        self._release(
            view, step, part, self._part_support(kit, design_name, slot, tray), target, gap
        )

    def _part_support(self, kit: str, design_name: str, slot: Slot, tray: str) -> str:
        """What the part of ``slot`` rests on: the kit tray, or the part in the slot below it
        (placed by this plan, or by an earlier one, as the goal says)."""
        support = self._rests(design_name)[slot.name].on
        if support is None:
            return tray
        below = self.kits.placed.get((kit, support)) or self.goal_index.slot_part.get(
            (kit, support)
        )
        return below or tray

    def _slot_pose(self, kit: str, design_name: str, slot: Slot) -> Pose:
        """Where the part of ``slot`` goes, relative to the kit tray: where the goal puts the
        part it names for the slot, else where a part of the slot rests (``resting_slots``)."""
        goal_part = self.goal_index.slot_part.get((kit, slot.name))
        if goal_part is not None and self.goal is not None:
            state = self.goal.state
            tray = self.goal_index.tray.get(kit)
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

    def _slot(self, step: PlanStep, kit: str, design_name: str, part: str) -> Slot:
        """The slot of the kit ``part`` goes to (recorded as filled by it)."""
        design = self.ws.kit_design(design_name)
        wanted = self.goal_index.part_slot.get((kit, part))
        sku = self._sku(part)
        slots = [s for s in design.slots if (kit, s.name) not in self.kits.placed and s.sku == sku]
        chosen = next((s for s in slots if s.name == wanted), None)
        if chosen is None:
            # the goal puts another part of the SKU there, or says nothing: first free slot
            taken = {s for _, _, s in self.goal_index.kit_parts.get(kit, ())}
            free = [s for s in slots if s.name not in taken] or slots
            if not free:
                raise InterpretationError(
                    f"{step.action}: kit {kit} has no free slot for {part} (SKU {sku})",
                    name=part,
                )
            chosen = free[0]
        self.kits.placed[(kit, chosen.name)] = part
        return chosen

    def order_picks(self, units: list[picks.Unit]) -> list[picks.Unit]:
        """Part picks into one kit, in the order that makes the robot's way shortest.

        The way is measured in the horizontal plane: from where the robot is, to each part and
        on to its slot (``picks.shortest_order``). The plan's order is kept where a part rests
        on another or a place is unknown.
        """
        kit = units[0][-1].arg("kit")
        design_name, tray = self.kits.design.get(kit), self.kits.tray.get(kit)
        if design_name is None or tray is None:
            return units
        design = self.ws.kit_design(design_name)
        if any(rest.on is not None for rest in self._rests(design_name).values()):
            return units
        part_slot = self.goal_index.part_slot
        parts = [unit[0].arg("part") for unit in units]
        wanted = {part_slot.get((kit, p)) for p in parts}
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
        drop = {p: tray_world.apply(slots[part_slot[(kit, p)]].pose.point)[:2] for p in parts}
        best = picks.shortest_order(parts, pick, drop, self.robot.tip[:2])
        if best is None:
            return units
        by_part = dict(zip(parts, units, strict=True))
        return [by_part[p] for p in best]

    def take_kit(self, view: StateView, step: PlanStep) -> None:
        kit, tray = step.arg("kit"), step.arg("kit_tray")
        self._make_kit(view, kit)
        self._take_tray_like(view, step, kit, tray)

    def place_kit(self, view: StateView, step: PlanStep) -> None:
        kit, box = step.arg("kit"), step.arg("box")
        self._require_holding(step, kit)
        box_world = self._world(view, step, box)
        local = self._goal_kit_pose(kit, box)
        target = box_world.compose(local)
        gap = self.settings.release_gap_m * self.units.per_m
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

    def attach_end_effector(self, view: StateView, step: PlanStep) -> None:
        effector = step.arg("end_effector")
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
            motion.on_quill(frame, self._world(view, step, self.robot.name)),
        )
        self.robot.effector = effector
        self.robot.tip = self._tip(frame, effector)
        self.robot.x_axis = snap(frame.x_axis)

    def detach_end_effector(self, view: StateView, step: PlanStep) -> None:
        effector, holder = step.arg("end_effector"), step.arg("holder")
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
        self.robot.x_axis = self.robot.arm_x
        self._attach(view, step, effector, holder)

    def move_robot(self, name: str, tip: Vec3) -> None:
        """Record that robot ``name``'s controlled point went to ``tip``, its axes kept, between
        plan steps (the synchroniser's moves out of another robot's way,
        ``kitpipe.viewer.timeline``): its next step starts from there."""
        current, self.robot = self.robot, self.robots[name]
        try:
            self.robot.tip = tip
            step = PlanStep("move out of the way", (name,), ("robot",))
            self.store.transact(lambda view: self._record_robot(view, step))
        finally:
            self.robot = current

    def _require_holding(self, step: PlanStep, obj: str) -> None:
        held = self.robot.carrying.name if self.robot.carrying else None
        if held != obj:
            what = f"holds {held}" if held else "holds nothing"
            raise InterpretationError(f"{step.action}: the robot {what}, not {obj}", name=obj)

    # ---- the whole program ---------------------------------------------------------------------
    def ordered(self, steps: Sequence[StepLike]) -> Iterator[tuple[int, PlanStep]]:
        """The plan's steps (named by soap.owl's signatures) in the order they are carried out,
        each with its number in the plan (1 the first): runs of part picks into one kit in the
        order that makes the way shortest (``order_picks``), each run's order chosen when it is
        reached, from the state the steps before it left."""
        plan = soap_plan(steps)
        return picks.numbered(plan, self.order_picks if self.settings.order_picks else None)

    def action(self, step: StepLike, number: int | None = None) -> tuple[Command, ...]:
        """The commands of one plan action (its Message first), its changes recorded in the
        store in one transaction (as the plan's step ``number``, for a store keeping a
        history)."""
        return self.step(step, number)

    def preamble(self, robot: str | None = None) -> list[Command]:
        """The commands a program starts with (``robot``'s: the current robot's by default)."""
        s = self.settings
        start_effector = self.robots[robot].start_effector if robot else self.robot.start_effector
        return [
            InitCanon(),
            SetLengthUnits(self.units.unit),
            SetRelativeSpeed(s.speed_percent),
            SetRelativeAcceleration(s.acceleration_percent),
            SetEndPointTolerance(s.end_point_tolerance_m * self.units.per_m),
            SetIntermediatePointTolerance(s.intermediate_point_tolerance_m * self.units.per_m),
            # the gripper's state at the start is not known (the Kitting Viewer: closed)
            *([OpenGripper()] if start_effector is not None else []),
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
    """The CRCL program of a plan for one robot, with the warnings met on the way (a plan for
    several robots: ``kitpipe.viewer.timeline.synchronise``)."""
    state = _Interpreter(workstation, goal, poses, settings or MotionSettings())
    plan = soap_plan(steps)
    robots = sorted({s.arg("robot") for s in plan if "robot" in s.params})
    if len(robots) > 1:
        raise InterpretationError(
            f"the plan's steps name {len(robots)} robots ({', '.join(robots)}): one program "
            "is written for one robot (synchronise writes one per robot)",
            name=robots[1],
        )
    for number, step in state.ordered(plan):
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
