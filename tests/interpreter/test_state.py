"""The in-memory state store: children and world poses kept as changes are committed, as a scan
would find them."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from kitpipe.interpreter import MemoryStore
from kitpipe.interpreter.state import StateView
from kitpipe.ontology import load_workstation
from kitpipe.ontology.pose import IDENTITY, Pose


def scanned_children(store: MemoryStore, order: list[str], name: str) -> tuple[str, ...]:
    """The children of ``name`` found by looking at every object, in the order recorded."""
    return tuple(n for n in order if store.has(n) and store.location(n)[0] == name)


def composed_world(store: MemoryStore, root: str, name: str) -> Pose:
    """The poses along the RefObject chain composed from the workstation down, afresh."""
    chain = []
    while name != root:
        ref, pose = store.location(name)
        assert pose is not None
        chain.append(pose)
        name = ref
    world = IDENTITY
    for pose in reversed(chain):
        world = world.compose(pose)
    return world


def test_children_and_world_poses_follow_moves_kits_and_removed_trays(nist_init_xml: Path) -> None:
    ws = load_workstation(nist_init_xml)
    store = MemoryStore(ws)
    order = [o.name for o in ws.objects]  # then the kits made, in the order they are made
    rng = random.Random(3)
    trays = [o.name for o in ws.of_class("KitTray")]
    supplies = [o.name for o in ws.of_class("PartsTrayWithParts")]
    kits = 0
    for round_ in range(200):
        names = [n for n in order if store.has(n)]
        choice = rng.random()
        if choice < 0.05 and trays:
            tray = trays.pop()
            kits += 1
            kit = f"kit_{kits}"
            store.transact(lambda v, k=kit, t=tray: v.create_kit(k, design="d", tray=t))
            order.append(kit)
        elif choice < 0.1 and supplies:
            supply = supplies.pop()
            store.transact(lambda v, s=supply: v.remove_parts_tray(s))
        else:
            obj = rng.choice(names)

            def move(view: StateView, obj: str = obj, names: list[str] = names) -> tuple[str, ...]:
                inside = set(view.contents(obj)) | {obj}
                ref = rng.choice([n for n in [*names, ws.name] if n not in inside])
                before = view.children(ref)
                view.move(obj, ref, Pose((rng.random(), 0.0, 0.0)))
                # within the transaction the staged move is seen, after what was there
                assert view.children(ref) == (*[c for c in before if c != obj], obj)
                return before

            store.transact(move)
        for name in [*names, ws.name]:
            want = scanned_children(store, order, name)
            assert store.transact(lambda v, n=name: v.children(n)) == want, (round_, name)
            assert store.children_of(name) == want
        for name in rng.sample([n for n in order if store.has(n)], 8):
            kept = store.transact(lambda v, n=name: v.world_pose(n))
            assert kept == composed_world(store, ws.name, name), (round_, name)


def test_a_removed_trays_parts_keep_their_world_place(nist_init_xml: Path) -> None:
    ws = load_workstation(nist_init_xml)
    store = MemoryStore(ws)
    before = store.transact(lambda v: v.world_pose("part_a_1"))
    supply_ref = store.location("part_a_supply")[0]
    store.transact(lambda v: v.remove_parts_tray("part_a_supply"))
    assert not store.has("part_a_supply")
    assert store.location("part_a_1")[0] == supply_ref
    assert "part_a_1" in store.children_of(supply_ref)
    assert store.children_of("part_a_supply") == ()
    after = store.transact(lambda v: v.world_pose("part_a_1"))
    assert after.point == pytest.approx(before.point, abs=1e-12)
    assert store.transact(lambda v: v.world_pose(ws.name)) == IDENTITY
