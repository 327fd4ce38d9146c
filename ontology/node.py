"""The generic, lossless content of a kitting file: a tree of typed nodes.

A Node is one thing of the kitting model (a KitTray, a PoseLocationIn, a Point, ...): its class
and its fields in schema order. A field's value is either the lexical text of a data value or a
nested Node. References to other things (RefObject, SkuName, ...) are kept as the text of the
name they give. The typed views of ``workstation.py`` are computed from this tree.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Union

Value = Union[str, "Node"]


@dataclass(frozen=True, slots=True)
class Node:
    """One thing of the kitting model: its class and its fields, in schema order."""

    cls: str
    fields: tuple[tuple[str, Value], ...]
    line: int | None = field(default=None, compare=False, repr=False)

    @property
    def name(self) -> str | None:
        for element, value in self.fields:
            if element == "Name" and isinstance(value, str):
                return value
        return None

    def get(self, element: str) -> Value | None:
        """The first value of a field, or None."""
        for key, value in self.fields:
            if key == element:
                return value
        return None

    def all(self, element: str) -> tuple[Value, ...]:
        """Every value of a field, in order."""
        return tuple(value for key, value in self.fields if key == element)

    def text(self, element: str) -> str | None:
        value = self.get(element)
        return value if isinstance(value, str) else None

    def child(self, element: str) -> Node | None:
        value = self.get(element)
        return value if isinstance(value, Node) else None

    def children(self) -> Iterator[tuple[str, Node]]:
        """The nested nodes, with the field they are in."""
        for key, value in self.fields:
            if isinstance(value, Node):
                yield key, value

    def walk(self) -> Iterator[Node]:
        """This node and every node nested in it, depth first, in document order."""
        stack: list[Node] = [self]
        while stack:
            node = stack.pop()
            yield node
            nested = [value for _, value in node.fields if isinstance(value, Node)]
            stack.extend(reversed(nested))

    def with_fields(self, fields: tuple[tuple[str, Value], ...]) -> Node:
        return Node(self.cls, fields, self.line)
