"""Large workstations for load tests and benchmarks: a real workstation plus many parts trays.

``scale_up(ws, objects)`` adds PartsTrayWithParts supplies (each a parts tray and its parts, laid
out on a grid of the workstation floor) until the workstation has ``objects`` solid objects. The
SKUs are those of a parts tray and a part already in the workstation.
"""

from __future__ import annotations

from kitpipe.errors import DatabaseError
from kitpipe.ontology.node import Node, Value
from kitpipe.ontology.workstation import Workstation

PARTS_PER_TRAY = 48


def _f(x: float) -> str:
    return f"{x:.6f}"


def _location(cls: str, name: str, ref: str, x: float, y: float, z: float) -> Node:
    def vec(cls_: str, suffix: str, keys: str, v: tuple[float, float, float]) -> Node:
        return Node(
            cls_,
            (("Name", f"{name}_{suffix}"), *((k, _f(c)) for k, c in zip(keys, v, strict=True))),
        )

    return Node(
        cls,
        (
            ("Name", f"{name}_pose"),
            ("RefObject", ref),
            ("Point", vec("Point", "point", "XYZ", (x, y, z))),
            ("XAxis", vec("Vector", "x_axis", "IJK", (1.0, 0.0, 0.0))),
            ("ZAxis", vec("Vector", "z_axis", "IJK", (0.0, 0.0, 1.0))),
        ),
    )


def scale_up(ws: Workstation, objects: int, *, parts_per_tray: int = PARTS_PER_TRAY) -> Workstation:
    """The workstation with supplies of parts added until it has ``objects`` solid objects."""
    trays = ws.of_class("PartsTray")
    parts = ws.of_class("Part")
    if not trays or not parts or trays[0].sku is None or parts[0].sku is None:
        raise DatabaseError("the workstation has no parts tray and part to copy", name=ws.name)
    tray_sku, part_sku = trays[0].sku, parts[0].sku
    missing = objects - len(ws.objects)
    added: list[tuple[str, Value]] = []
    index = 0
    while missing > 0:
        supply = f"synthetic_supply_{index}"
        tray = f"synthetic_tray_{index}"
        count = min(parts_per_tray, max(missing - 2, 0))
        x, y = 10.0 + (index % 50) * 0.5, 10.0 + (index // 50) * 0.5
        fields: list[tuple[str, Value]] = [
            ("Name", supply),
            ("PrimaryLocation", _location("PoseOnlyLocation", supply, ws.name, x, y, 0.0)),
            (
                "PartsTray",
                Node(
                    "PartsTray",
                    (
                        ("Name", tray),
                        ("PrimaryLocation", _location("PoseOnlyLocation", tray, supply, 0, 0, 0)),
                        ("SkuName", tray_sku),
                        ("SerialNumber", f"st{index}"),
                    ),
                ),
            ),
        ]
        for k in range(count):
            part = f"synthetic_part_{index}_{k}"
            px, py = -0.2 + (k % 8) * 0.05, -0.15 + (k // 8) * 0.05
            fields.append(
                (
                    "Part",
                    Node(
                        "Part",
                        (
                            ("Name", part),
                            (
                                "PrimaryLocation",
                                _location("PoseLocationIn", part, supply, px, py, 0.0001),
                            ),
                            ("SkuName", part_sku),
                            ("SerialNumber", f"sp{index}x{k}"),
                        ),
                    ),
                )
            )
        added.append(("Object", Node("PartsTrayWithParts", tuple(fields))))
        missing -= 2 + count
        index += 1
    # the new objects go after the last existing Object field
    root_fields = list(ws.root.fields)
    last = max(i for i, (e, _) in enumerate(root_fields) if e == "Object")
    root_fields[last + 1 : last + 1] = added
    return Workstation(ws.root.with_fields(tuple(root_fields)), schema=ws.schema, source=ws.source)
