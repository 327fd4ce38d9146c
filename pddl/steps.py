"""A plan step in ontology names (what the later stages read)."""

from __future__ import annotations

from dataclasses import dataclass

from kitpipe.errors import PddlError


@dataclass(frozen=True)
class PlanStep:
    """One plan step in ontology names: ``action`` with ``args`` for ``params``."""

    action: str
    args: tuple[str, ...]
    params: tuple[str, ...] = ()

    def arg(self, param: str) -> str:
        """The argument given for a parameter (by its SOAP name, e.g. ``"part"``)."""
        try:
            return self.args[self.params.index(param)]
        except ValueError:
            raise PddlError(f"{self.action} has no parameter {param!r}", name=self.action) from None

    def as_list(self) -> list[str]:
        return [self.action, *self.args]
