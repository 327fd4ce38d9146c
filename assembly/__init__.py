"""kitpipe.assembly: sequencing the placement of pieces that rest on other pieces.

``load_structure(path) -> Structure`` reads our ``.struct`` format, SALBP ``.IN2``/``.alb``
and TSPLIB ``.sop``; ``sequence(structure, algorithm=..., robots=...) -> SequenceResult``
orders the placements (IHS, Backtracking+, A*, optimal k-robot windows, distance). Kit
designs of a workstation become structures with ``kitpipe.assembly.kits.kit_structure``;
structures become PDDL with ``kitpipe.assembly.pddl``. See docs/assembly.md.
"""

from __future__ import annotations

from kitpipe.assembly.formats import (
    load_structure,
    parse_alb,
    parse_any,
    parse_in2,
    parse_sop,
    parse_structure,
    render_structure,
    write_structure,
)
from kitpipe.assembly.model import Piece, PieceId, Structure, check_sequence
from kitpipe.assembly.solve import ALGORITHMS, SequenceResult, sequence

__all__ = [
    "ALGORITHMS",
    "Piece",
    "PieceId",
    "SequenceResult",
    "Structure",
    "check_sequence",
    "load_structure",
    "parse_alb",
    "parse_any",
    "parse_in2",
    "parse_sop",
    "parse_structure",
    "render_structure",
    "sequence",
    "write_structure",
]
