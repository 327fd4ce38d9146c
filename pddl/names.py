"""The two-way map between ontology names and PDDL symbols.

PDDL symbols are case-insensitive and may hold only letters, digits, ``-`` and ``_``, starting
with a letter; planners print them in lower case. Ontology names are kept as they are wherever
they already are such symbols in lower case; anything else is lower-cased, cleaned and, if that
makes two names collide, numbered. A plan therefore maps back to ontology names without guessing.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field

from kitpipe.errors import PddlError

_INVALID = re.compile(r"[^a-z0-9_-]")
# Words of PDDL's syntax (and those unified-planning's writer renames): never object names.
_RESERVED = frozenset(
    (
        "define", "domain", "requirements", "types", "constants", "predicates", "functions",
        "problem", "objects", "init", "goal", "action", "parameters", "precondition", "effect",
        "durative-action", "duration", "condition", "derived", "and", "or", "not", "imply",
        "exists", "forall", "when", "either", "object", "number", "at", "over", "start", "end",
        "all",
        "increase", "decrease", "assign", "scale-up", "scale-down", "metric", "minimize",
        "maximize", "total-time", "time", "strips", "typing", "negative-preconditions",
        "disjunctive-preconditions", "equality", "existential-preconditions",
        "universal-preconditions", "quantified-preconditions", "conditional-effects", "fluents",
        "adl", "durative-actions", "derived-predicates", "timed-initial-literals",
        "timed-initial-effects", "contingent", "continuous-effects",
    )
)  # fmt: skip


def pddl_symbol(name: str) -> str:
    """A valid lower-case PDDL symbol close to ``name`` (not yet made unique)."""
    symbol = _INVALID.sub("_", name.lower())
    if not symbol or not symbol[0].isalpha():
        symbol = "o_" + symbol
    if symbol in _RESERVED:
        symbol = symbol + "_"
    return symbol


@dataclass(frozen=True)
class NameMap:
    """Pairs (ontology name, PDDL symbol), one to one; symbols are looked up case-insensitively."""

    pairs: tuple[tuple[str, str], ...]
    _to_symbol: dict[str, str] = field(init=False, repr=False, compare=False)
    _to_name: dict[str, str] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        to_symbol: dict[str, str] = {}
        to_name: dict[str, str] = {}
        for name, symbol in self.pairs:
            key = symbol.lower()
            if name in to_symbol or key in to_name:
                raise PddlError(f"name map is not one to one at {name!r} / {symbol!r}", name=name)
            to_symbol[name] = symbol
            to_name[key] = name
        object.__setattr__(self, "_to_symbol", to_symbol)
        object.__setattr__(self, "_to_name", to_name)

    @classmethod
    def build(cls, names: Iterable[str], *, taken: Iterable[str] = ()) -> NameMap:
        """Symbols for ``names`` (in order), avoiding each other and the symbols in ``taken``."""
        used = {t.lower() for t in taken}
        pairs: list[tuple[str, str]] = []
        seen: set[str] = set()
        for name in names:
            if name in seen:
                continue
            seen.add(name)
            base = pddl_symbol(name)
            symbol, n = base, 1
            while symbol in used:
                n += 1
                symbol = f"{base}_{n}"
            used.add(symbol)
            pairs.append((name, symbol))
        return cls(tuple(pairs))

    @classmethod
    def identity(cls, symbols: Iterable[str]) -> NameMap:
        """The map of a PDDL file read as it is: every symbol names itself."""
        return cls(tuple((s, s) for s in dict.fromkeys(symbols)))

    def symbol(self, name: str) -> str:
        """The PDDL symbol of an ontology name."""
        try:
            return self._to_symbol[name]
        except KeyError:
            raise PddlError("no PDDL symbol for this name", name=name) from None

    def name(self, symbol: str) -> str:
        """The ontology name of a PDDL symbol (any case)."""
        try:
            return self._to_name[symbol.lower()]
        except KeyError:
            raise PddlError("the PDDL symbol names no ontology object", name=symbol) from None

    def has_name(self, name: str) -> bool:
        return name in self._to_symbol

    def has_symbol(self, symbol: str) -> bool:
        return symbol.lower() in self._to_name

    def __len__(self) -> int:
        return len(self.pairs)
