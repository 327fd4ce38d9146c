"""Grasping and releasing in the simulation, and the supplies and kits they change.

Plain functions over a ``World`` (lengths in millimeters), used by ``Simulator`` for
CloseGripper and OpenGripper, as the Kitting Viewer does them (manual section 5.2): what the
closing gripper takes (the six conditions), where a released object comes to rest (the surface
below it), a parts tray with parts whose last part was taken (only its parts tray remains), and
a kit that comes to be when a part is put into a kit tray that is in none.
"""

from __future__ import annotations

from kitpipe.errors import EvaluationError
from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.world import IDENTITY, TINYVAL, Frame, Thing, World, compose

_X: Vec3 = (1.0, 0.0, 0.0)
_DOWN: Vec3 = (0.0, 0.0, -1.0)
_UP: Vec3 = (0.0, 0.0, 1.0)
_ORIGIN: Vec3 = (0.0, 0.0, 0.0)
_new_frame = tuple.__new__  # a Frame without the named tuple's Python-level constructor

#: whether a gripper can handle an object and the height of the object's top, by both
Handling = tuple[bool, float | None]


# ================================================================ grasping
def find_gripped(world: World, point: Vec3, tolerance: float) -> Thing | None:
    """The part, tray, kit or parts tray with parts under the cup at ``point`` (name order)."""
    x, y, z = point
    # parts (their top at ``top`` above their origin), then trays (gripped at their
    # origin; ``composite``: what they are the tray of)
    for thing, top, composite in world.grips_near(x, y):
        pose = thing.world
        p = pose[0]
        d = x - p[0]
        if d > 1.0 or d < -1.0:  # abs(d) > 1.0
            continue
        d = y - p[1]
        if d > 1.0 or d < -1.0:
            continue
        up = pose[2]
        if up != _UP and not (  # (exactly upright, or within TINYVAL)
            abs(up[0]) <= TINYVAL and abs(up[1]) <= TINYVAL and abs(up[2] - 1.0) <= TINYVAL
        ):
            continue
        if composite is None:
            if abs(p[2] + top - z) < tolerance:
                return thing
        elif abs(p[2] - z) < tolerance:
            parent = world.things[thing.ref]
            return parent if parent.kind == composite else thing
    return None


def handling(world: World, solid: Thing, gripper: Thing) -> Handling:
    """Whether the gripper can handle ``solid`` (its SKU, or its tray's, lists it), and the
    height of its top above its origin (a part; None if it has no boxy shape) or 0 (nothing it
    depends on ever changes: a caller may remember it)."""
    kind = solid.kind
    if kind == "Kit" or kind == "PartsTrayWithParts":
        tray = world.things.get(solid.tray) if solid.tray else None
        sku = tray.sku if tray is not None else None
    else:
        sku = solid.sku
    info = world.skus.get(sku) if sku is not None else None
    height: float | None = 0.0
    handled = info is not None and gripper.name in info.end_effectors  # World.can_handle
    if info is not None and kind == "Part":
        box = info.shape  # World.sku_box: sku is the part's own
        height = box.height if box is not None else None
    return handled, height


def grip(
    world: World,
    gripper: Thing,
    point: Vec3,
    tolerance: float,
    *,
    compat: bool,
    robot_moved: bool,
    handled: dict[tuple[Thing, Thing], Handling],
    dissolved: dict[str, Thing],
) -> bool:
    """Attach ``gripper`` (its cup at ``point``) to the object under its cup, if the six
    conditions hold; True if it took one.

    ``robot_moved``: the robot's workstation poses are not up to date; ``handled``: what
    ``handling`` said so far, by object and gripper (added to); ``dissolved``: the parts trays
    with parts dissolved so far, by their parts tray (added to, see ``dissolve_supply``).
    """
    solid = find_gripped(world, point, tolerance)
    if solid is None:
        return False
    kind = solid.kind
    handled_height = handled.get((solid, gripper))
    if handled_height is None:
        handled_height = handled[solid, gripper] = handling(world, solid, gripper)
    can, height = handled_height
    if not can:
        return False
    if not robot_moved:
        axes = gripper.world
    else:  # the gripper's axes in the workstation, without the full update
        robot = world.things[world.robot].rel
        axes = gripper.rel
        if not (robot[1] == _X and robot[2] == _DOWN):
            axes = compose(robot, axes)
        elif axes[1] == _X and axes[2] == _UP:
            # compose turns them into X 1,0,0 and Z 0,0,-1 (negating J and K)
            axes = robot
        else:
            axes = compose(robot, axes)
    gx, gz = axes[1], axes[2]
    # the 2013 program wants these exactly; the manual allows the vector tolerance
    if not (gx == _X and gz == _DOWN) and (
        compat
        or not (
            abs(gx[0] - 1.0) <= TINYVAL
            and abs(gx[1]) <= TINYVAL
            and abs(gx[2]) <= TINYVAL
            and abs(gz[0]) <= TINYVAL
            and abs(gz[1]) <= TINYVAL
            and abs(gz[2] + 1.0) <= TINYVAL
        )
    ):
        return False
    if height is None:
        raise EvaluationError("cannot handle a part without a boxy shape", name=solid.name)
    old_ref = world.things[solid.ref]
    # X axis in gripper coordinates: the 2013 program negates J of the primary X axis;
    # the documented rule uses the X axis in workstation coordinates
    x = solid.rel[1] if compat else solid.world[1]
    solid.rel = _new_frame(
        Frame, ((0.0, 0.0, gripper.length + height), (x[0], -x[1], x[2]), (0.0, 0.0, -1.0))
    )
    world.reparent(solid.name, gripper.name)
    if kind == "Part":
        supply = emptied_supply(world, old_ref, compat)
        if supply is not None:
            dissolve_supply(world, supply, dissolved)
    return True


# ================================================================ supplies
def emptied_supply(world: World, old_ref: Thing, compat: bool) -> Thing | None:
    """The parts tray with parts a part just left (``old_ref``: what it was located relative
    to), if that was its last part."""
    if compat:
        # the 2013 program: the part was located relative to the parts tray with parts,
        # and only the parts tray is located relative to it now
        if old_ref.kind == "PartsTrayWithParts" and len(old_ref.children) == 1:
            return old_ref
        return None
    # documented: the last part has been removed from it (wherever its parts were located
    # within it: relative to it or to its parts tray)
    things = world.things
    supply = old_ref
    if supply.kind == "PartsTray":
        supply = things[supply.ref]
    if supply.kind != "PartsTrayWithParts":
        return None
    stack = list(supply.children)
    while stack:
        thing = things[stack.pop()]
        if thing.kind == "Part":
            return None
        stack.extend(thing.children)
    return supply


def dissolve_supply(world: World, supply: Thing, dissolved: dict[str, Thing]) -> None:
    """The last part left a parts tray with parts: only its parts tray remains (``dissolved``
    records the parts tray with parts by its parts tray)."""
    tray = world.things[supply.tray] if supply.tray else None
    if tray is not None:
        tray.rel = supply.rel
        world.reparent(tray.name, supply.ref)
        dissolved[tray.name] = supply
    parent = world.things[supply.ref]
    if supply.name in parent.children:
        parent.children.remove(supply.name)
    world.remove(supply.name)


# ================================================================ releasing
def release(world: World, goal: World, name: str, tolerance: float, compat: bool) -> str:
    """Put the released object ``name`` on the surface below it (or leave it where it is); a
    warning, or "" (``goal``: the goal's workstation, whose kits come to be)."""
    things = world.things
    solid = things[name]
    here = solid.world
    message = ""
    surface = find_surface(world, solid, tolerance, compat)
    if surface is not None:
        target, offsets = surface
        rx, ry, _ = target.world[1]
        sx, sy, _ = here[1]
        solid.rel = _new_frame(Frame, (offsets, (rx * sx + ry * sy, rx * sy - ry * sx, 0.0), _UP))
        world.reparent(name, target.name)
    else:
        if compat:  # the 2013 program dereferences the missing surface and crashes
            raise EvaluationError(
                f"OpenGripper: {name} released in mid-air, with no surface below it "
                "(the 2013 program stops here)"
            )
        message = (
            f"Warning: {name} released in mid-air, with no surface below it; "
            "it stays where it is, relative to the workstation"
        )
        solid.rel = here
        world.reparent(name, world.name)
    if not compat:  # documented model: the object rests exactly on the surface
        world.update_subtree(name, things[solid.ref].world)
    if surface is None:
        return message
    target = surface[0]
    parent = things[target.ref]
    kind = solid.kind
    if kind == "Part":
        if target.kind == "PartsTray" and parent.kind == "PartsTrayWithParts":
            world.reparent(name, parent.name)
        elif target.kind == "KitTray":
            if parent.kind == "Kit":
                world.reparent(name, parent.name)
            else:
                create_kit(world, goal, solid, target, parent, compat)
    elif kind == "Kit" and target.kind == "LargeContainer" and parent.kind == "LargeBoxWithKits":
        world.reparent(name, parent.name)
    return message


def find_surface(
    world: World, solid: Thing, tolerance: float, compat: bool
) -> tuple[Thing, Vec3] | None:
    """The upward-facing surface under the origin of ``solid`` (the viewer's findSurface), and
    the offsets of ``solid`` on it."""
    x, y, z = solid.world[0]
    tol = tolerance
    tiny = TINYVAL
    # never the released object, what it contains or anything else the robot carries
    things = world.things
    robot, top = world.robot, world.name
    kind = solid.kind
    # documented mode: a kit or kit tray may rest on the rim of a kit tray (kits in layers)
    stacking = not compat and (kind == "Kit" or kind == "KitTray")
    # (the object itself is carried when its holder is the robot's: no need to test it)
    holder = things.get(solid.ref)
    itself = solid if holder is not None and holder.ref == robot else None
    found: Thing | None = None
    offsets: Vec3 = _ORIGIN
    for test, box, height, reach in world.surfaces_near(x, y):
        if test is itself:
            continue
        pose = test.world
        p0, p1, p2 = pose[0]
        vi = x - p0
        if vi > reach or vi < -reach:
            continue
        vj = y - p1
        if vj > reach or vj < -reach:
            continue
        level = height
        if abs(p2 + height - z) > tol:
            if not (stacking and test.kind == "KitTray" and abs(p2 + box.height - z) <= tol):
                continue
            level = box.height
        # carried: located relative to the robot, directly or not (in its subtree)
        above, up_name = test, test.name
        while up_name != robot and up_name != top:
            ref = things.get(above.ref)
            if ref is None:
                break
            above, up_name = ref, ref.name
        else:
            if up_name == robot:
                continue
        up = pose[2]
        if up != _UP:  # (exactly upright, or within TINYVAL)
            u0, u1, u2 = up
            if abs(u0) > tiny or abs(u1) > tiny or abs(u2 - 1.0) > tiny:
                continue
        xi, xj, _ = pose[1]
        x_off = vi * xi + vj * xj
        y_off = xi * vj - vi * xj
        if not (abs(x_off) < box.length / 2.0 and abs(y_off) < box.width / 2.0):
            continue
        if (
            found is None
            or (
                kind == "Part"
                and found.kind == "WorkTable"
                and test.kind in ("PartsTray", "KitTray")
            )
            or (kind == "Kit" and found.kind == "KitTray" and test.kind == "LargeContainer")
        ):
            found, offsets = test, (x_off, y_off, level)
    return (found, offsets) if found is not None else None


def create_kit(
    world: World, goal: World, part: Thing, tray: Thing, parent: Thing, compat: bool
) -> None:
    """A part was put into a kit tray that is not in a kit: the goal's kit comes to be."""
    goal_kit = next(
        (t for t in goal.sorted_things() if t.kind == "Kit" and t.tray == tray.name), None
    )
    if goal_kit is None or goal_kit.name in world.things:
        return
    kit = Thing(goal_kit.name, "Kit", None, parent.name, tray.rel, IDENTITY)
    kit.design, kit.tray = goal_kit.design, tray.name
    world.add(kit)
    parent.children.append(kit.name)
    kit.world = world.chain_pose(kit.name)
    tray.rel = IDENTITY
    world.reparent(tray.name, kit.name)
    world.reparent(part.name, kit.name)
    if not compat:
        world.update_subtree(kit.name, parent.world)
