"""NIST's text CRCL (the 2013 Kitting Viewer's command-file grammar): reader and writer.

One command per line, except ``MoveThroughTo``, whose poses follow on further lines. A pose is
``{{x,y,z},{Z axis},{X axis}}``. Blank lines are skipped. A line that does not parse becomes an
``Unreadable`` command (the viewer's UnreadableMsg); reading never stops on bad input.

Two grammars are offered:

* the default follows the documentation (NIST.IR.7942 section IV, Kitting Viewer manual
  section 4): exact command names, nothing after the closing parenthesis, ``mm`` accepted as
  the length unit the documents name, ``StopMotion`` and ``SetCoordinateFrame`` read, and a
  ``MoveThroughTo`` whose poses may be broken over lines anywhere;
* ``compat=True`` reproduces what the 2013 program's ``CommandParser`` accepts, quirks
  included (see docs/evaluator.md): a command word matches any name it is a prefix of, a
  number argument need not be followed by ``)``, length units are only ``inch``,
  ``millimeter`` or ``meter``, and ``MoveThroughTo`` must have exactly one pose per line, the
  comma ending the line.

``iter_text_crcl`` streams commands from any iterable of lines (memory does not grow with the
program), taking them one at a time from a ``Feed`` (the compiled kernel's, see
viewer/_kernel.c, or ``_Lines``), which numbers them; ``TextFile`` streams a file's commands;
``parse_text_crcl`` and ``load_text_crcl`` build a whole ``CrclProgram``.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol

from kitpipe import files
from kitpipe.crcl.model import (
    CloseGripper,
    CloseToolChanger,
    Command,
    CrclPose,
    CrclProgram,
    Dwell,
    EndCanon,
    InitCanon,
    Message,
    MoveStraightTo,
    MoveThroughTo,
    MoveTo,
    OpenGripper,
    OpenToolChanger,
    SetAbsoluteAcceleration,
    SetAbsoluteSpeed,
    SetAngleUnits,
    SetCoordinateFrame,
    SetEndAngleTolerance,
    SetEndPointTolerance,
    SetIntermediatePointTolerance,
    SetLengthUnits,
    SetRelativeAcceleration,
    SetRelativeSpeed,
    StopMotion,
    Unreadable,
)
from kitpipe.errors import CrclParseError

_NUM = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_INT = r"[-+]?\d+"
_VEC = rf"\{{\s*({_NUM})\s*,\s*({_NUM})\s*,\s*({_NUM})\s*\}}"
_POSE = rf"\{{\s*{_VEC}\s*,\s*{_VEC}\s*,\s*{_VEC}\s*\}}"
_POSE_RE = re.compile(_POSE)

# ---------------------------------------------------------------- documented (default) grammar
_CALL = re.compile(r"([A-Za-z]+)\s*\((.*)\)\s*\Z", re.S)
_S_FLOAT = re.compile(rf"\s*({_NUM})\s*\Z")
_S_INT = re.compile(rf"\s*({_INT})\s*\Z")
_S_STRING = re.compile(r'\s*"([^"]*)"\s*\Z')
_S_POSE = re.compile(rf"\s*{_POSE}\s*\Z")
_S_THROUGH = re.compile(
    rf"\s*MoveThroughTo\s*\(\s*\{{\s*({_POSE}(?:\s*,\s*{_POSE})*)\s*\}}\s*,\s*({_INT})\s*\)\s*\Z",
    re.S,
)
_STRICT_LENGTH_UNITS = {"meter": "meter", "millimeter": "millimeter", "mm": "millimeter"}
_STRICT_LENGTH_UNITS["inch"] = "inch"

# ------------------------------------------------------------------ 2013 program (compat) grammar
_WORD = re.compile(r"[A-Za-z]*")
_C_NOARG = re.compile(r"\s*\(\s*\)\s*\Z")
_C_FLOAT = re.compile(rf"\s*\(\s*((?>{_NUM}))\s*+(?:\)\s*\Z|(?!\)))")
_C_INT = re.compile(rf"\s*\(\s*((?>{_INT}))\s*+(?:\)\s*\Z|(?!\)))")
_C_STRING = re.compile(r'\s*\(\s*"((?>[^"]+))(?:"\s*+(?:\)\s*\Z|(?!\)))|\Z)')
_C_POSE = re.compile(rf"\s*\(\s*{_POSE}\s*\)\s*\Z")
_C_THROUGH_START = re.compile(r"\s*MoveThroughTo\s*\(\s*\{\s*")
_C_POSE_AT = re.compile(rf"\s*{_POSE}\s*")
_C_THROUGH_END = re.compile(rf"\}}\s*,\s*({_INT})")

# ------------------------------------------------------------------------------ fast paths
# Narrower patterns tried first, for the layout programs are written in (no white space inside
# a vector, at most spaces between vectors). A number field holds only the characters of a
# number; float() accepts exactly the numbers of _NUM among such strings (and raises on the
# rest, which then take the full path), so whatever a fast pattern reads, the full grammar
# reads the same way in both grammars.
_FN = r"([-+.0-9eE]+)"
_FV = rf"\{{{_FN},{_FN},{_FN}\}}"
_FPOSE = rf"\{{{_FV}, *{_FV}, *{_FV}\}}"
_F_POSE_ARG = re.compile(rf"\({_FPOSE}\)\s*\Z")  # matched at the "(" of a command
_F_FLOAT_ARG = re.compile(r"\(([-+.0-9eE]+)\)\s*\Z")
_F_INT_ARG = re.compile(r"\(([-+]?[0-9]+)\)\s*\Z")
_F_STRING_ARG = re.compile(r'\("([^"]+)"\)\s*\Z')
_F_POSE_AT = re.compile(rf"\s*{_FPOSE}\s*")
_F_NOCAP_POSE = _FPOSE.replace("(", "(?:")
_F_THROUGH = re.compile(
    rf"\s*MoveThroughTo\s*\(\s*\{{\s*({_F_NOCAP_POSE}(?:\s*,\s*{_F_NOCAP_POSE})*)\s*\}}"
    rf"\s*,\s*([-+]?[0-9]+)\s*\)\s*\Z"
)

_new = object.__new__
_set_line: Callable[[object, int], None] = vars(Command)["line"].__set__
_set_point: Callable[[object, object], None] = vars(CrclPose)["point"].__set__
_set_z: Callable[[object, object], None] = vars(CrclPose)["z_axis"].__set__
_set_x: Callable[[object, object], None] = vars(CrclPose)["x_axis"].__set__


def _fast_pose(groups: tuple[str | Any, ...]) -> CrclPose:
    """The pose of nine number fields (raises ValueError for a field that is no number)."""
    v = tuple(map(float, groups))
    pose = _new(CrclPose)
    _set_point(pose, v[0:3])
    _set_z(pose, v[3:6])
    _set_x(pose, v[6:9])
    return pose


# The axes of a pose, as written (``{0,0,-1}, {1,0,0}``), are nearly always the same few: their
# values are remembered by text (a bounded table), so most poses convert only their point.
# Poses read from the same text share the axis tuples (equal values, one object).
_AXES_LIMIT = 256
_F_AXES_FIELDS = re.compile(rf"{_FV}, *{_FV}")
_axes_cache: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {}


def _axes(text: str) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The Z and X axes of ``text`` (two vectors of number fields, as _F_AXES matched it);
    raises ValueError for a field that is no number."""
    found = _axes_cache.get(text)
    if found is not None:
        return found
    m = _F_AXES_FIELDS.fullmatch(text)
    if m is None:  # cannot happen for text that _F_AXES matched
        raise ValueError(text)
    v = tuple(map(float, m.groups()))
    found = ((v[0], v[1], v[2]), (v[3], v[4], v[5]))
    if len(_axes_cache) >= _AXES_LIMIT:
        _axes_cache.clear()
    _axes_cache[text] = found
    return found


def _point_axes_pose(x: str, y: str, z: str, axes: str) -> CrclPose:
    """The pose of three point fields and the text of its axes (ValueError: no number)."""
    zx = _axes_cache.get(axes) or _axes(axes)
    pose = _new(CrclPose)
    _set_point(pose, (float(x), float(y), float(z)))
    _set_z(pose, zx[0])
    _set_x(pose, zx[1])
    return pose


Maker = Callable[..., Command]
Cloner = Callable[[Command, int], Command]


def _maker(cls: type[Command]) -> Maker:
    """``make(line, *fields)``: a command built without the dataclass's keyword machinery."""
    sets = [vars(cls)[f].__set__ for f in cls.__slots__]
    set_line = _set_line
    if not sets:

        def make0(line: int) -> Command:
            cmd = _new(cls)
            set_line(cmd, line)
            return cmd

        return make0
    if len(sets) == 1:
        (set1,) = sets

        def make1(line: int, a: object) -> Command:
            cmd = _new(cls)
            set1(cmd, a)
            set_line(cmd, line)
            return cmd

        return make1

    def make(line: int, *fields: object) -> Command:
        cmd = _new(cls)
        for set_field, value in zip(sets, fields, strict=True):
            set_field(cmd, value)
        set_line(cmd, line)
        return cmd

    return make


def _cloner(cls: type[Command]) -> Cloner:
    """``clone(cmd, line)``: the same command read from another line."""
    descriptors = [vars(cls)[f] for f in cls.__slots__]
    set_line = _set_line
    if not descriptors:

        def clone0(cmd: Command, line: int) -> Command:
            new = _new(cls)
            set_line(new, line)
            return new

        return clone0
    if len(descriptors) == 1:
        get1, set1 = descriptors[0].__get__, descriptors[0].__set__

        def clone1(cmd: Command, line: int) -> Command:
            new = _new(cls)
            set1(new, get1(cmd))
            set_line(new, line)
            return new

        return clone1

    def clone(cmd: Command, line: int) -> Command:
        new = _new(cls)
        for d in descriptors:
            d.__set__(new, d.__get__(cmd))
        set_line(new, line)
        return new

    return clone


_ALL = (
    CloseGripper, CloseToolChanger, Dwell, EndCanon, InitCanon, Message, MoveStraightTo,
    MoveThroughTo, MoveTo, OpenGripper, OpenToolChanger, SetAbsoluteAcceleration,
    SetAbsoluteSpeed, SetAngleUnits, SetCoordinateFrame, SetEndAngleTolerance,
    SetEndPointTolerance, SetIntermediatePointTolerance, SetLengthUnits,
    SetRelativeAcceleration, SetRelativeSpeed, StopMotion, Unreadable,
)  # fmt: skip
_MAKE: dict[type[Command], Maker] = {cls: _maker(cls) for cls in _ALL}
_CLONE: dict[type[Command], Cloner] = {cls: _cloner(cls) for cls in _ALL}
_MAKE_MOVE_TO = _MAKE[MoveTo]
_MOVES: dict[str, tuple[type[Command], Callable[[object, object], None]]] = {
    "MoveTo": (MoveTo, vars(MoveTo)["pose"].__set__),
    "MoveStraightTo": (MoveStraightTo, vars(MoveStraightTo)["pose"].__set__),
}
_MAKE_THROUGH = _MAKE[MoveThroughTo]

# command name -> (pattern of its argument list, how to build it); both grammars read these
# exact names and argument forms the same way
_FAST_POSE_KINDS = {
    name: _MAKE[cls] for name, cls in (("MoveTo", MoveTo), ("MoveStraightTo", MoveStraightTo))
}
_FAST_FLOAT_KINDS = {
    name: _MAKE[cls]
    for name, cls in {
        "Dwell": Dwell,
        "SetAbsoluteAcceleration": SetAbsoluteAcceleration,
        "SetAbsoluteSpeed": SetAbsoluteSpeed,
        "SetEndAngleTolerance": SetEndAngleTolerance,
        "SetEndPointTolerance": SetEndPointTolerance,
        "SetIntermediatePointTolerance": SetIntermediatePointTolerance,
        "SetRelativeAcceleration": SetRelativeAcceleration,
        "SetRelativeSpeed": SetRelativeSpeed,
    }.items()
}


def _fast_command(text: str, number: int, compat: bool) -> Command | None:
    """``text`` (starting with the command name) read by a narrow pattern, or None."""
    at = text.find("(")
    if at <= 0:
        return None
    name = text[:at]
    try:
        make = _FAST_POSE_KINDS.get(name)
        if make is not None:
            m = _F_POSE_ARG.match(text, at)
            return make(number, _fast_pose(m.groups())) if m is not None else None
        make = _FAST_FLOAT_KINDS.get(name)
        if make is not None:
            m = _F_FLOAT_ARG.match(text, at)
            return make(number, float(m.group(1))) if m is not None else None
    except ValueError:  # a field of number characters that is no number: the full path says so
        return None
    if name == "Message":
        m = _F_STRING_ARG.match(text, at)
        return _MAKE[Message](number, m.group(1)) if m is not None else None
    if name == "EndCanon":
        m = _F_INT_ARG.match(text, at)
        return _MAKE[EndCanon](number, int(m.group(1))) if m is not None else None
    if compat and name in _NOARG_NAMES and _C_NOARG.match(text, at):
        return _MAKE[_NOARG[name]](number)
    return None


def _pose(groups: tuple[str | None, ...]) -> CrclPose:
    """The pose of the nine numbers a pose pattern matched (point, Z axis, X axis)."""
    v = list(map(float, groups[:9]))  # type: ignore[arg-type]
    return CrclPose((v[0], v[1], v[2]), (v[3], v[4], v[5]), (v[6], v[7], v[8]))


_NOARG: dict[str, type[Command]] = {
    "InitCanon": InitCanon,
    "OpenGripper": OpenGripper,
    "CloseGripper": CloseGripper,
    "OpenToolChanger": OpenToolChanger,
    "CloseToolChanger": CloseToolChanger,
}
_FLOAT_ARG: dict[str, Callable[..., Command]] = {
    "Dwell": Dwell,
    "SetAbsoluteAcceleration": SetAbsoluteAcceleration,
    "SetAbsoluteSpeed": SetAbsoluteSpeed,
    "SetEndAngleTolerance": SetEndAngleTolerance,
    "SetEndPointTolerance": SetEndPointTolerance,
    "SetIntermediatePointTolerance": SetIntermediatePointTolerance,
    "SetRelativeAcceleration": SetRelativeAcceleration,
    "SetRelativeSpeed": SetRelativeSpeed,
}
# fast path: the exact text of argument-free commands
_EXACT = {f"{name}()": cls for name, cls in _NOARG.items()}
_NOARG_NAMES = frozenset(_NOARG)

# --------------------------------------------------------------------- whole-line fast pattern
# One pattern for a whole line of the usual layout (the command name at the start of the line,
# the narrow argument forms of the fast paths above, white space only at the end), with one
# alternative per command name: the index of the last group it matched (``lastindex``) says
# which, and _LINE_KINDS gives what to build. Both grammars read these lines the same way; a
# line it does not match (or whose number fields are no numbers) takes the paths above.
_FN0 = r"[-+.0-9eE]+"
_F_AXES = rf"\{{{_FN0},{_FN0},{_FN0}\}}, *\{{{_FN0},{_FN0},{_FN0}\}}"
#: a pose with its point's three number fields and the text of its axes captured
_F_POSE4 = rf"\{{\{{{_FN},{_FN},{_FN}\}}, *({_F_AXES})\}}"
_F_POSE4_RE = re.compile(_F_POSE4)
_F_POSE4_AT = re.compile(rf"\s*{_F_POSE4}\s*")

_POSE_LINE, _FLOAT_LINE, _STRING_LINE, _NOARG_LINE, _INT_LINE = range(5)
_USUAL_AXES = "{0,0,-1}, {1,0,0}"


def _line_pattern() -> tuple[re.Pattern[str], tuple[tuple[int, Any], ...]]:
    """The whole-line pattern, and for each group index (``lastindex``) the form of its
    alternative and what the form builds (a command class and its pose setter, or a maker)."""
    parts: list[str] = []
    kinds: list[tuple[int, Any]] = [(-1, None)]

    def alternative(pattern: str, groups: int, form: int, what: object) -> None:
        parts.append(pattern)
        kinds.extend([(-1, None)] * (groups - 1))
        kinds.append((form, what))

    for name, cls in (("MoveTo", MoveTo), ("MoveStraightTo", MoveStraightTo)):
        set_pose = vars(cls)["pose"].__set__
        # NIST's usual axes written as in commands1 (gripper pointing down) first: their values
        # are known, so only the point is captured
        usual = rf"\{{\{{{_FN},{_FN},{_FN}\}}, {re.escape(_USUAL_AXES)}\}}"
        alternative(rf"{name}\({usual}\)", 3, _POSE_LINE, (cls, set_pose, _axes(_USUAL_AXES)))
        alternative(rf"{name}\({_F_POSE4}\)", 4, _POSE_LINE, (cls, set_pose, None))
    for name, make in _FAST_FLOAT_KINDS.items():
        alternative(rf"{name}\(([-+.0-9eE]+)\)", 1, _FLOAT_LINE, make)
    alternative(r'Message\("([^"]+)"\)', 1, _STRING_LINE, _MAKE[Message])
    for name, noarg in _NOARG.items():
        alternative(rf"({name})\(\)", 1, _NOARG_LINE, _MAKE[noarg])
    alternative(r"EndCanon\(([-+]?[0-9]+)\)", 1, _INT_LINE, _MAKE[EndCanon])
    return re.compile("(?:" + "|".join(parts) + r")\s*"), tuple(kinds)


_LINE, _LINE_TABLE = _line_pattern()
#: the Z and X axes of NIST's usual poses (``{0,0,-1}, {1,0,0}``), the very tuples the reader
#: gives the poses of its usual lines
USUAL_Z, USUAL_X = _axes(_USUAL_AXES)
#: the argument-free commands, as whole lines: both grammars read them so, and they are
#: cheaper to make than to remember (not in the line cache, whose hit rate they would distort)
_NOARG_LINES: dict[str, Maker] = {
    f"{name}(){end}": _MAKE[cls] for name, cls in _NOARG.items() for end in ("", "\n", "\r\n")
}


def _line_command(m: re.Match[str], number: int) -> Command | None:
    """The command of a line ``_LINE`` matched, or None if a number field is no number."""
    k = m.lastindex or 0
    form, what = _LINE_TABLE[k]
    try:
        if form == _POSE_LINE:
            cls, set_pose, zx = what
            if zx is None:
                x, y, z, axes = m.group(k - 3, k - 2, k - 1, k)
                zx = _axes_cache.get(axes) or _axes(axes)
            else:
                x, y, z = m.group(k - 2, k - 1, k)
            pose = _new(CrclPose)
            _set_point(pose, (float(x), float(y), float(z)))
            _set_z(pose, zx[0])
            _set_x(pose, zx[1])
            cmd = _new(cls)
            set_pose(cmd, pose)
            _set_line(cmd, number)
            return cmd
        if form == _FLOAT_LINE:
            return what(number, float(m.group(k)))
    except ValueError:
        return None
    if form == _STRING_LINE:
        return what(number, m.group(k))
    if form == _NOARG_LINE:
        return what(number)
    return what(number, int(m.group(k)))


class NumberedLines(Protocol):
    """What the readers take their lines from: the kernel's ``Feed``, or ``_Lines``."""

    @property
    def number(self) -> int:
        """Lines taken so far."""
        ...

    def __iter__(self) -> Iterator[str]: ...

    def __next__(self) -> str: ...

    def next(self) -> str | None:
        """The next line, or None at the end."""
        ...

    def unread(self) -> None:
        """Give the last line taken back."""
        ...


class _Lines:
    """Numbered lines taken from ``lines`` (as ``kitpipe.viewer._kernel.Feed``, which is used
    instead when it is built): ``number`` counts the lines taken, ``next()`` takes one or gives
    None at the end, ``unread()`` gives the last one back."""

    __slots__ = ("_back", "_last", "number", "source")

    def __init__(self, lines: Iterable[str]) -> None:
        self.source = iter(lines)
        self.number = 0
        self._back: str | None = None
        self._last: str | None = None

    def __iter__(self) -> _Lines:
        return self

    def __next__(self) -> str:
        line = self._back
        if line is None:
            line = next(self.source)
        else:
            self._back = None
        self.number += 1
        self._last = line
        return line

    def next(self) -> str | None:
        return next(self, None)

    def unread(self) -> None:
        if self._last is None or self._back is not None:
            raise RuntimeError("no line to unread")
        self._back, self._last = self._last, None
        self.number -= 1


try:
    from kitpipe.viewer._kernel import Feed as _Feed
except ImportError:  # the compiled kernel is not built: the same in Python
    Feed: Callable[[Iterable[str]], NumberedLines] = _Lines
    FEEDS: tuple[type, ...] = (_Lines,)
else:
    Feed = _Feed
    FEEDS = (_Lines, _Feed)


def _strict_command(body: str, number: int) -> Command:
    """One command in the documented grammar; ``body`` has no line ending."""
    cls = _EXACT.get(body.strip())
    if cls is not None:
        return cls(line=number)
    call = _CALL.match(body.lstrip())
    if call is None:
        return Unreadable(body, "expected Name(arguments)", line=number)
    name, args = call.group(1), call.group(2)
    if name in _NOARG:
        if args.strip():
            return Unreadable(body, f"{name} takes no argument", line=number)
        return _NOARG[name](line=number)
    if name in _FLOAT_ARG:
        m = _S_FLOAT.match(args)
        if m is None:
            return Unreadable(body, f"{name} expects one number", line=number)
        return _FLOAT_ARG[name](float(m.group(1)), line=number)
    if name in ("EndCanon", "StopMotion"):
        m = _S_INT.match(args)
        if m is None:
            return Unreadable(body, f"{name} expects one integer", line=number)
        cls2 = EndCanon if name == "EndCanon" else StopMotion
        return cls2(int(m.group(1)), line=number)
    if name in ("MoveTo", "MoveStraightTo"):
        m = _S_POSE.match(args)
        if m is None:
            return Unreadable(
                body, f"{name} expects one pose {{{{x,y,z}},{{Z}},{{X}}}}", line=number
            )
        cls3 = MoveTo if name == "MoveTo" else MoveStraightTo
        return cls3(_pose(m.groups()), line=number)
    if name in ("Message", "SetLengthUnits", "SetAngleUnits", "SetCoordinateFrame"):
        m = _S_STRING.match(args)
        if m is None:
            return Unreadable(body, f'{name} expects one "string"', line=number)
        text = m.group(1)
        if name == "Message":
            return Message(text, line=number)
        if name == "SetLengthUnits":
            unit = _STRICT_LENGTH_UNITS.get(text)
            if unit is None:
                return Unreadable(body, "length unit must be inch, mm or meter", line=number)
            return SetLengthUnits(unit, line=number)
        if name == "SetAngleUnits":
            if text not in ("degree", "radian"):
                return Unreadable(body, "angle unit must be degree or radian", line=number)
            return SetAngleUnits(text, line=number)
        if text not in ("Workstation", "RobotBase", "ToolTip"):
            return Unreadable(
                body, "coordinate system must be Workstation, RobotBase or ToolTip", line=number
            )
        return SetCoordinateFrame(text, line=number)
    if name == "MoveThroughTo":
        return _strict_through(body, number)
    return Unreadable(body, f"unknown command {name}", line=number)


def _strict_through(text: str, number: int) -> Command:
    m = _F_THROUGH.match(text)
    if m is not None:
        try:
            poses = tuple([_point_axes_pose(*p) for p in _F_POSE4_RE.findall(m.group(1))])
        except ValueError:
            pass
        else:
            if len(poses) == int(m.group(2)):
                return _MAKE_THROUGH(number, poses)
    m = _S_THROUGH.match(text)
    if m is None:
        return Unreadable(text, "malformed MoveThroughTo", line=number)
    poses = tuple(_pose(p.groups()) for p in _POSE_RE.finditer(m.group(1)))
    if len(poses) != int(m.group(m.lastindex or 0)):
        return Unreadable(text, f"MoveThroughTo lists {len(poses)} poses", line=number)
    return MoveThroughTo(poses, line=number)


_CACHE_LIMIT = 1024  # small: a big cache costs more in memory traffic and GC than it saves
#: lines read without the cache when it filled up with few hits (lines that hardly repeat)
_CACHE_REST = 16 * _CACHE_LIMIT


def _args(cmd: Command) -> tuple[object, ...]:
    """The positional fields of a command (to rebuild it for another line)."""
    return tuple(getattr(cmd, f) for f in type(cmd).__slots__)


def _iter_strict(lines: NumberedLines) -> Iterator[Command]:
    # lines repeat a lot in robot programs: remember what each text parses to (bounded)
    cache: dict[str, tuple[Cloner, Command]] = {}
    get = cache.get
    clones = _CLONE
    exact = _EXACT
    fast = _fast_command
    line_match = _LINE.fullmatch
    noarg_get = _NOARG_LINES.get
    hits = resting = 0  # resting: lines still to read without the cache
    parts: list[str] | None = None  # the lines of an unfinished MoveThroughTo
    first = depth = 0
    for raw in lines:
        number = lines.number
        if parts is not None:
            cont = raw.lstrip()
            if cont and cont[0] in "{},)":
                line = raw.rstrip("\r\n")
                parts.append(line)
                depth += line.count("(") - line.count(")")
                if depth > 0:
                    continue
                yield _finish_through(parts, first, cache)
                parts = None
                continue
            lines.unread()  # this line is not part of it: read it again after the command
            yield _finish_through(parts, first, cache)
            parts = None
            continue
        noarg_line = noarg_get(raw)
        if noarg_line is not None:
            yield noarg_line(number)
            continue
        if resting:
            resting -= 1
        else:
            hit = get(raw)
            if hit is not None:
                hits += 1
                yield hit[0](hit[1], number)
                continue
        cmd: Command | None = None
        m = line_match(raw)
        if m is not None:
            cmd = _line_command(m, number)
        if cmd is None:
            stripped = raw.strip()
            if not stripped:
                continue
            noarg = exact.get(stripped)
            if noarg is not None:
                cmd = _MAKE[noarg](number)
            else:
                if stripped[0] == "M" and stripped.startswith("MoveThroughTo"):
                    body = raw.rstrip("\r\n")
                    depth = body.count("(") - body.count(")")
                    if depth > 0:
                        parts, first = [body], number
                        continue
                cmd = fast(stripped, number, False)
                if cmd is None:
                    cmd = _strict_command(raw.rstrip("\r\n"), number)
        if not resting:
            if len(cache) >= _CACHE_LIMIT:
                cache.clear()
                if hits < _CACHE_LIMIT // 8:  # lines hardly repeat: rest the cache a while
                    resting = _CACHE_REST
                hits = 0
            cache[raw] = (clones[type(cmd)], cmd)
        yield cmd
    if parts is not None:
        yield _finish_through(parts, first, cache)


def _finish_through(
    parts: list[str], first: int, cache: dict[str, tuple[Cloner, Command]]
) -> Command:
    """The MoveThroughTo of ``parts`` (lines without their endings) starting on line ``first``."""
    if len(parts) == 1:  # an unfinished command: it depends on what follows, so not remembered
        return _strict_through(parts[0], first)
    text = "\n".join(parts)  # contains a line break, so never equal to a one-line key
    hit = cache.get(text)
    if hit is not None:
        return hit[0](hit[1], first)
    cmd = _strict_through(text, first)
    if len(cache) >= _CACHE_LIMIT:
        cache.clear()
    cache[text] = (_CLONE[type(cmd)], cmd)
    return cmd


# ------------------------------------------------------------------------------------ compat
class _PoseCache:
    """The poses read from (line text, position), remembered (bounded) and, like the line
    cache, rested a while when they hardly repeat."""

    __slots__ = ("hits", "resting", "table")

    def __init__(self) -> None:
        self.table: dict[tuple[str, int], tuple[CrclPose, int] | None] = {}
        self.hits = 0
        self.resting = 0  # lookups still to make without the table


def _compat_line(raw: str, number: int, lines: NumberedLines, poses: _PoseCache) -> Command:
    """One command exactly as the 2013 CommandParser reads it."""
    body = raw.lstrip(" \t")
    word = _WORD.match(body).group(0)  # type: ignore[union-attr]
    rest = body[len(word) :].rstrip("\r\n")
    n = len(word)

    def prefix_of(name: str) -> bool:
        return name[:n] == word

    if word == "MoveThroughTo":  # no command name before it in the search starts so
        start = _C_THROUGH_START.match(raw)
        if start is not None:
            return _compat_through(raw, start.end(), number, lines, poses)

    for name in ("CloseGripper", "CloseToolChanger"):
        if prefix_of(name) and _C_NOARG.match(rest):
            return _NOARG[name](line=number)
    if prefix_of("Dwell") and (m := _C_FLOAT.match(rest)):
        return Dwell(float(m.group(1)), line=number)
    if prefix_of("EndCanon") and (m := _C_INT.match(rest)):
        return EndCanon(int(m.group(1)), line=number)
    if prefix_of("InitCanon") and _C_NOARG.match(rest):
        return InitCanon(line=number)
    if prefix_of("Message") and (m := _C_STRING.match(rest)):
        return Message(m.group(1), line=number)
    if prefix_of("MoveStraightTo") and (m := _C_POSE.match(rest)):
        return MoveStraightTo(_pose(m.groups()), line=number)
    start = _C_THROUGH_START.match(raw)
    if start is not None:
        return _compat_through(raw, start.end(), number, lines, poses)
    if prefix_of("MoveTo") and (m := _C_POSE.match(rest)):
        return MoveTo(_pose(m.groups()), line=number)
    for name in ("OpenGripper", "OpenToolChanger"):
        if prefix_of(name) and _C_NOARG.match(rest):
            return _NOARG[name](line=number)
    for name in ("SetAbsoluteAcceleration", "SetAbsoluteSpeed"):
        if prefix_of(name) and (m := _C_FLOAT.match(rest)):
            return _FLOAT_ARG[name](float(m.group(1)), line=number)
    if prefix_of("SetAngleUnits") and (m := _C_STRING.match(rest)):
        if m.group(1) not in ("radian", "degree"):
            return Unreadable(m.group(1), "angle unit must be radian or degree", line=number)
        return SetAngleUnits(m.group(1), line=number)
    for name in ("SetEndAngleTolerance", "SetEndPointTolerance", "SetIntermediatePointTolerance"):
        if prefix_of(name) and (m := _C_FLOAT.match(rest)):
            return _FLOAT_ARG[name](float(m.group(1)), line=number)
    if prefix_of("SetLengthUnits") and (m := _C_STRING.match(rest)):
        if m.group(1) not in ("inch", "millimeter", "meter"):
            return Unreadable(
                m.group(1), "length unit must be inch, millimeter, or meter", line=number
            )
        return SetLengthUnits(m.group(1), line=number)
    for name in ("SetRelativeAcceleration", "SetRelativeSpeed"):
        if prefix_of(name) and (m := _C_FLOAT.match(rest)):
            return _FLOAT_ARG[name](float(m.group(1)), line=number)
    return Unreadable(raw.rstrip("\r\n"), "unreadable command", line=number)


def _pose_at(line: str, at: int, cache: _PoseCache) -> tuple[CrclPose, int] | None:
    """The pose starting at ``at`` (after white space) and where it ends (remembered)."""
    if cache.resting:
        cache.resting -= 1
        return _read_pose_at(line, at)
    key = (line, at)
    table = cache.table
    found = table.get(key, False)
    if found is not False:
        cache.hits += 1
        return found  # type: ignore[return-value]
    found = _read_pose_at(line, at)
    if len(table) >= _CACHE_LIMIT:
        table.clear()
        if cache.hits < _CACHE_LIMIT // 8:
            cache.resting = _CACHE_REST
        cache.hits = 0
    table[key] = found
    return found


def _read_pose_at(line: str, at: int) -> tuple[CrclPose, int] | None:
    """The pose starting at ``at`` (after white space) and where it ends."""
    m = _F_POSE4_AT.match(line, at)
    if m is not None:
        try:
            return _point_axes_pose(*m.groups()), m.end()
        except ValueError:
            pass
    m = _C_POSE_AT.match(line, at)
    return (_pose(m.groups()), m.end()) if m is not None else None


def _bad_through(consumed: list[str], reason: str, number: int) -> Unreadable:
    return Unreadable("\n".join(consumed), reason, line=number)


def _compat_through(
    first: str, at: int, number: int, lines: NumberedLines, cache: _PoseCache
) -> Command:
    """``readMoveThroughTo``: one pose per line, each line but the last ending in a comma."""
    consumed = [first.rstrip("\r\n")]
    found = _pose_at(first, at, cache)
    if found is None:
        return _bad_through(consumed, "MoveThroughTo: first pose unreadable", number)
    poses = [found[0]]
    line, here = first, found[1]
    while here < len(line) and line[here] == ",":
        if line[here + 1 : here + 2] not in ("\n", "\r"):
            return _bad_through(consumed, "a newline must follow the comma after each pose", number)
        nxt = lines.next()
        if nxt is None:
            return _bad_through(consumed, "premature end of file in MoveThroughTo", number)
        consumed.append(nxt.rstrip("\r\n"))
        found = _pose_at(nxt, 0, cache)
        if found is None:
            return _bad_through(consumed, "MoveThroughTo: pose unreadable", number)
        poses.append(found[0])
        line, here = nxt, found[1]
    end = _C_THROUGH_END.match(line, here)
    if end is None:
        return _bad_through(consumed, "bad end of MoveThroughTo command", number)
    if int(end.group(1)) != len(poses):
        return _bad_through(consumed, "bad pose count in MoveThroughTo command", number)
    return _MAKE_THROUGH(number, tuple(poses))


def _last_line(lines: NumberedLines) -> bool:
    """No line follows the one just taken."""
    if lines.next() is None:
        return True
    lines.unread()
    return False


def _iter_compat(lines: NumberedLines) -> Iterator[Command]:
    cache: dict[str, tuple[Cloner, Command]] = {}
    get = cache.get
    clones = _CLONE
    fast = _fast_command
    poses = _PoseCache()
    line_match = _LINE.fullmatch
    noarg_get = _NOARG_LINES.get
    through_start = _C_THROUGH_START.match
    hits = resting = 0
    for raw in lines:  # (the MoveThroughTo reader takes further lines itself)
        number = lines.number
        noarg_line = noarg_get(raw)
        if noarg_line is not None:
            yield noarg_line(number)
            continue
        body = raw.lstrip(" \t")
        if not body or body[0] in "\r\n":
            if not body and raw and _last_line(lines):
                # spaces and tabs without a line break: the 2013 program reads them as a
                # command at the end of the file (an unreadable one)
                yield Unreadable(raw, "white space without a line break", line=number)
            continue
        if resting:
            resting -= 1
        else:
            hit = get(raw)
            if hit is not None:
                hits += 1
                yield hit[0](hit[1], number)
                continue
        cmd: Command | None = None
        m = line_match(body)
        if m is not None:
            cmd = _line_command(m, number)
        if cmd is None:
            text = raw if raw.endswith("\n") else raw + "\n"
            if body[0] != "M" or not body.startswith("MoveThroughTo"):
                cmd = fast(body, number, True) or _compat_line(text, number, lines, poses)
            elif (start := through_start(text)) is not None:  # as _compat_line would read it
                cmd = _compat_through(text, start.end(), number, lines, poses)
            else:
                cmd = _compat_line(text, number, lines, poses)
        if lines.number == number and not resting:  # one line: the same text reads the same
            if len(cache) >= _CACHE_LIMIT:
                cache.clear()
                if hits < _CACHE_LIMIT // 8:
                    resting = _CACHE_REST
                hits = 0
            cache[raw] = (clones[type(cmd)], cmd)
        yield cmd


# ------------------------------------------------------------------------------------- API
class TextFile(Iterator[Command]):
    """The commands of a text CRCL file, streamed: the file is opened when the first command is
    taken, read line by line, and closed after the last. ``lines()`` gives the file's lines
    instead (the evaluator reads them itself when it is given a TextFile not yet started)."""

    def __init__(self, path: str | Path, *, compat: bool = False) -> None:
        self.path = Path(path)
        self.compat = compat
        self._commands: Iterator[Command] | None = None

    @property
    def started(self) -> bool:
        """The commands are being read (a command was taken, or an iterator over them made)."""
        return self._commands is not None

    def __iter__(self) -> Iterator[Command]:
        # the reader itself (a loop over it then takes commands without a call of __next__)
        if self._commands is None:
            self._commands = self._read()
        return self._commands

    def __next__(self) -> Command:
        return next(iter(self))

    def _read(self) -> Iterator[Command]:
        with self.lines() as lines:
            yield from iter_text_crcl(lines, compat=self.compat)

    @contextmanager
    def lines(self) -> Iterator[Iterator[str]]:
        """The file's lines (the file is closed on leaving the context)."""
        try:
            f = self.path.open(encoding="utf-8", errors="replace")
        except OSError as exc:
            raise CrclParseError(f"cannot read: {exc.strerror}", path=self.path) from exc
        with f:
            yield f


def iter_text_crcl(lines: Iterable[str], *, compat: bool = False) -> Iterator[Command]:
    """Stream the commands of text CRCL from lines (with or without their line endings)."""
    feed: NumberedLines = lines if isinstance(lines, FEEDS) else Feed(lines)  # type: ignore[assignment]
    return _iter_compat(feed) if compat else _iter_strict(feed)


def parse_text_crcl(text: str, *, compat: bool = False, source: str | None = None) -> CrclProgram:
    """Read a whole text CRCL program."""
    commands = tuple(iter_text_crcl(text.splitlines(keepends=True), compat=compat))
    return CrclProgram(commands, source=source, format="text")


def load_text_crcl(path: str | Path, *, compat: bool = False) -> CrclProgram:
    """Read a text CRCL file."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise CrclParseError(f"cannot read: {exc.strerror}", path=path) from exc
    return parse_text_crcl(text, compat=compat, source=str(path))


# ------------------------------------------------------------------------------------ writer
def _num(value: float) -> str:
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return repr(float(value))


def _vec(v: tuple[float, float, float]) -> str:
    return "{" + ",".join(_num(c) for c in v) + "}"


def render_pose(pose: CrclPose) -> str:
    """A pose in text CRCL: ``{{x,y,z}, {Z axis}, {X axis}}``."""
    return "{" + f"{_vec(pose.point)}, {_vec(pose.z_axis)}, {_vec(pose.x_axis)}" + "}"


def _quoted(cmd: Command, text: str) -> str:
    if '"' in text or "\n" in text or not text:
        raise CrclParseError(f"{cmd.name}: text CRCL cannot write the string {text!r}")
    return f'"{text}"'


def render_command(cmd: Command) -> str:
    """One command in text CRCL (MoveThroughTo over several lines, one pose per line)."""
    name = cmd.name
    if isinstance(cmd, MoveThroughTo):
        body = ",\n  ".join(render_pose(p) for p in cmd.poses)
        return f"MoveThroughTo({{ {body} }}, {len(cmd.poses)})"
    if isinstance(cmd, MoveTo | MoveStraightTo):
        return f"{name}({render_pose(cmd.pose)})"
    if isinstance(cmd, Unreadable):
        return cmd.text
    if isinstance(cmd, EndCanon):
        return f"EndCanon({cmd.reason})"
    if isinstance(cmd, StopMotion):
        return f"StopMotion({cmd.is_emergency})"
    if isinstance(cmd, Message):
        return f"Message({_quoted(cmd, cmd.text)})"
    if isinstance(cmd, SetLengthUnits | SetAngleUnits):
        return f"{name}({_quoted(cmd, cmd.unit)})"
    if isinstance(cmd, SetCoordinateFrame):
        return f"{name}({_quoted(cmd, cmd.frame)})"
    if isinstance(cmd, Dwell):
        return f"Dwell({_num(cmd.seconds)})"
    if isinstance(cmd, SetAbsoluteSpeed):
        return f"{name}({_num(cmd.speed)})"
    if isinstance(cmd, SetAbsoluteAcceleration):
        return f"{name}({_num(cmd.acceleration)})"
    if isinstance(cmd, SetRelativeSpeed | SetRelativeAcceleration):
        return f"{name}({_num(cmd.percent)})"
    if isinstance(cmd, SetEndPointTolerance | SetEndAngleTolerance | SetIntermediatePointTolerance):
        return f"{name}({_num(cmd.tolerance)})"
    return f"{name}()"


def render_text_crcl(program: CrclProgram | Iterable[Command]) -> str:
    """A whole program in text CRCL, one command per line, ending with a newline."""
    return "".join(render_command(c) + "\n" for c in program)


def write_text_crcl(program: CrclProgram | Iterable[Command], path: str | Path) -> None:
    """Write a program as a text CRCL file."""
    files.write_text(path, render_text_crcl(program))
