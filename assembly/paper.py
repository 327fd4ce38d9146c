"""The five structures of the second seed paper (Vera, Maza, Ollero: IHS for assembly sequencing).

Our copy of the paper has no figures, so the structures are rebuilt from what the text says:

* **square** (4 bars, figure 1: "A -> B, C", A rests on B and C): bars 0 and 1 lie on the
  ground, parallel; bars 2 and 3 lie across them, each resting on both.
* **cube** (12 bars, figure 3): the square as its base; four pillars stand at the corners, on
  the upper base bar of their corner (4 and 5 on bar 2, 6 and 7 on bar 3); four top bars
  each rest on the two pillars at their ends: 8 on 4 and 7, 9 on 4 and 5, 10 on 5 and 6,
  11 on 6 and 7. The corner numbering is the one that makes both published cube sequences
  valid and two-robot parallel.
* **18, 19 and 25 pieces**: only their published sequences survive. Piece u must precede
  piece v when u comes before v in every published sequence of that structure and the two
  never share a two-robot window in one of them (the paper says every published sequence is
  fully parallel for two robots). This relation is transitive (a piece between u and v keeps
  them out of one window), so it is a precedence order, and the structure's precedences are
  its covering pairs. It is the largest order consistent with the text; for the 25-piece
  structure, with one published sequence, it is a ladder of pairs.

The square and the cube carry geometry (bar centres, in metres, and storage places on a rack
along y = -1), so the distance criterion applies to them.
"""

from __future__ import annotations

from collections.abc import Sequence

from kitpipe.assembly.model import Piece, PieceId, Structure

# The sequences of section 5.1 of the paper.
PUBLISHED: dict[str, dict[str, tuple[int, ...]]] = {
    "square": {"backtracking": (0, 1, 2, 3), "ihs": (0, 1, 2, 3)},
    "cube": {
        "backtracking": (0, 1, 2, 3, 4, 5, 6, 7, 9, 8, 10, 11),
        "ihs": (0, 1, 2, 3, 4, 7, 6, 8, 5, 11, 10, 9),
    },
    "structure18": {
        "backtracking": (0, 1, 2, 3, 12, 13, 14, 8, 9, 10, 5, 6, 11, 16, 4, 17, 7, 15),
        "ihs": (0, 1, 2, 3, 12, 13, 14, 11, 8, 17, 4, 16, 9, 10, 5, 6, 7, 15),
    },
    "structure19": {
        "backtracking": (0, 1, 2, 3, 12, 13, 14, 8, 9, 10, 5, 6, 11, 17, 4, 7, 18, 16, 15),
        "ihs": (0, 1, 2, 3, 12, 13, 14, 11, 8, 18, 4, 17, 9, 15, 10, 5, 16, 7, 6),
    },
    "structure25": {
        "ihs": (
            0,
            1,
            2,
            3,
            12,
            13,
            14,
            11,
            8,
            19,
            4,
            18,
            9,
            17,
            5,
            15,
            10,
            21,
            6,
            16,
            7,
            20,
            22,
            23,
            24,
        ),
    },
}

# Tables 1 and 2 of the paper: total seconds (None: no sequence found) and IHS iterations.
PAPER_BACKTRACKING_S: dict[str, float | None] = {
    "square": 0.005,
    "cube": 0.079,
    "structure18": 92.807,
    "structure19": 1126.953,
    "structure25": None,
}
PAPER_IHS_S: dict[str, float] = {
    "square": 0.004,
    "cube": 0.085,
    "structure18": 1.086,
    "structure19": 2.380,
    "structure25": 7.730,
}
PAPER_IHS_ITERATIONS: dict[str, int | None] = {
    "square": None,
    "cube": 5,
    "structure18": 12,
    "structure19": 13,
    "structure25": 20,
}

_BAR = 0.05  # bar thickness (m)
_SIDE = 1.0  # cube side (m)


def _round(point: tuple[float, float, float]) -> tuple[float, float, float]:
    return (round(point[0], 9), round(point[1], 9), round(point[2], 9))


def _rack(i: int) -> tuple[float, float, float]:
    return (0.2 * i, -1.0, _BAR / 2)


def square() -> Structure:
    """Figure 1: two bars on the ground, two across them."""
    t, s = _BAR, _SIDE
    centres = [(s / 2, 0.0, t / 2), (s / 2, s, t / 2), (0.0, s / 2, 1.5 * t), (s, s / 2, 1.5 * t)]
    supports: dict[int, tuple[int, ...]] = {0: (), 1: (), 2: (0, 1), 3: (0, 1)}
    return _build(
        "square", centres, supports, "figure 1 of the paper: bars 2 and 3 rest on bars 0 and 1"
    )


def cube() -> Structure:
    """Figure 3 (12 bars): the square, four corner pillars and four top bars."""
    t, s = _BAR, _SIDE
    z_pillar = 2 * t + s / 2
    z_top = 2 * t + s + t / 2
    centres = [
        (s / 2, 0.0, t / 2),
        (s / 2, s, t / 2),
        (0.0, s / 2, 1.5 * t),
        (s, s / 2, 1.5 * t),
        (0.0, 0.0, z_pillar),  # 4: on bar 2 (x = 0)
        (0.0, s, z_pillar),  # 5: on bar 2
        (s, s, z_pillar),  # 6: on bar 3 (x = s)
        (s, 0.0, z_pillar),  # 7: on bar 3
        (s / 2, 0.0, z_top),  # 8: pillars 4 and 7
        (0.0, s / 2, z_top),  # 9: pillars 4 and 5
        (s / 2, s, z_top),  # 10: pillars 5 and 6
        (s, s / 2, z_top),  # 11: pillars 6 and 7
    ]
    supports = {
        0: (), 1: (), 2: (0, 1), 3: (0, 1),
        4: (2,), 5: (2,), 6: (3,), 7: (3,),
        8: (4, 7), 9: (4, 5), 10: (5, 6), 11: (6, 7),
    }  # fmt: skip
    return _build(
        "cube", centres, supports, "figure 3 of the paper: a cube of 12 bars on the square base"
    )


def _build(
    name: str,
    centres: Sequence[tuple[float, float, float]],
    supports: dict[int, tuple[int, ...]],
    description: str,
) -> Structure:
    pieces = tuple(
        Piece(i, 1.0, None, _round(_rack(i)), _round(centres[i])) for i in range(len(centres))
    )
    precedences = tuple((u, v) for v in sorted(supports) for u in supports[v])
    return Structure(name, pieces, precedences, description=description)


def from_sequences(
    name: str, sequences: Sequence[Sequence[PieceId]], *, robots: int = 2
) -> Structure:
    """The largest precedence order under which every sequence is valid and fully parallel.

    u precedes v iff u is before v in every sequence and they never share a window of
    ``robots`` consecutive pieces (aligned from the start); the precedences returned are the
    covering pairs of that order.
    """
    first = list(sequences[0])
    positions = [{p: i for i, p in enumerate(seq)} for seq in sequences]
    together: set[frozenset[PieceId]] = set()
    for seq in sequences:
        for start in range(0, len(seq), robots):
            window = list(seq[start : start + robots])
            together.update(frozenset((a, b)) for a in window for b in window if a != b)

    def before(u: PieceId, v: PieceId) -> bool:
        return all(pos[u] < pos[v] for pos in positions) and frozenset((u, v)) not in together

    below = {v: [u for u in first if u != v and before(u, v)] for v in first}
    covers: list[tuple[PieceId, PieceId]] = []
    for v in sorted(first, key=lambda p: (str(type(p)), p)):
        for u in below[v]:
            if not any(before(u, w) for w in below[v] if w != u):
                covers.append((u, v))
    pieces = tuple(Piece(p) for p in sorted(first, key=lambda p: (str(type(p)), p)))
    return Structure(
        name,
        pieces,
        tuple(covers),
        description=f"rebuilt from the {len(sequences)} published sequence(s) of the paper",
    )


def paper_structures() -> dict[str, Structure]:
    """The five structures, by name: square, cube, structure18, structure19, structure25."""
    out = {"square": square(), "cube": cube()}
    for name in ("structure18", "structure19", "structure25"):
        out[name] = from_sequences(name, list(PUBLISHED[name].values()))
    return out
