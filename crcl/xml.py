"""CRCL XML programs (standard schema 2019Sep24, ``CRCLProgram``): reader and writer.

This module is the one place where lxml meets CRCL XML. Programs are validated against
``CRCLProgramInstance.xsd`` (shipped in ``kitpipe/crcl/schemas``) and mapped onto the same
command model as text CRCL:

* ``SetEndEffector`` with ``Setting`` 1 is ``CloseGripper`` (grip) and 0 is ``OpenGripper``,
  as NIST's twin example files ``commands1`` and ``programExample.xml`` pair them;
* ``SetTransSpeed`` / ``SetTransAccel`` give absolute values or relative fractions (0..1,
  written as percentages in the model);
* ``SetEndPoseTolerance`` gives the end point tolerance (``XPointTolerance``) or, without a
  point tolerance, the end angle tolerance; ``SetIntermediatePoseTolerance`` the intermediate
  point tolerance;
* ``MoveTo`` with ``MoveStraight`` true is ``MoveStraightTo``.

Valid commands that the Kitting Viewer cannot simulate (joint moves, force and torque settings,
...) become ``Unreadable`` commands, so that they count as parse errors when executed, as an
unknown line of text CRCL does.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

from lxml import etree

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
from kitpipe.ontology.nist_xml import DOCTYPE_REFUSED, doctype_line, xml_error_text

XSI = "http://www.w3.org/2001/XMLSchema-instance"
_XSI_TYPE = f"{{{XSI}}}type"


def _parser() -> etree.XMLParser:
    return etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, remove_blank_text=True
    )


@cache
def crcl_program_schema() -> etree.XMLSchema:
    """The CRCLProgramInstance.xsd schema (with its included files)."""
    path = resources.files("kitpipe.crcl").joinpath("schemas", "CRCLProgramInstance.xsd")
    with resources.as_file(path) as file:
        doc = etree.parse(str(file), _parser())
        return etree.XMLSchema(doc)


def _local(tag: object) -> str:
    return etree.QName(tag).localname if isinstance(tag, str) else ""


def _child(el: etree._Element, name: str) -> etree._Element | None:
    for c in el:
        if _local(c.tag) == name:
            return c
    return None


def _text(el: etree._Element, name: str) -> str:
    c = _child(el, name)
    return (c.text or "").strip() if c is not None else ""


def _float(el: etree._Element, name: str) -> float:
    return float(_text(el, name))


def _vector(el: etree._Element | None, names: tuple[str, str, str]) -> tuple[float, float, float]:
    if el is None:
        raise CrclParseError("pose lacks a vector")
    a, b, c = (_float(el, n) for n in names)
    return (a, b, c)


def _pose(el: etree._Element) -> CrclPose:
    return CrclPose(
        _vector(_child(el, "Point"), ("X", "Y", "Z")),
        _vector(_child(el, "ZAxis"), ("I", "J", "K")),
        _vector(_child(el, "XAxis"), ("I", "J", "K")),
    )


def _xsi_type(el: etree._Element) -> str:
    value = el.get(_XSI_TYPE, "")
    return value.split(":")[-1]


def _middle(el: etree._Element) -> Command:
    kind = _xsi_type(el)
    line = el.sourceline or 0
    if kind == "MessageType":
        return Message(_text(el, "Message"), line=line)
    if kind == "MoveToType":
        end = _child(el, "EndPosition")
        if end is None:
            raise CrclParseError("MoveTo lacks its EndPosition", line=line)
        pose = _pose(end)
        if _text(el, "MoveStraight") in ("true", "1"):
            return MoveStraightTo(pose, line=line)
        return MoveTo(pose, line=line)
    if kind == "MoveThroughToType":
        poses = tuple(_pose(c) for c in el if _local(c.tag) == "Waypoint")
        if int(_text(el, "NumPositions")) != len(poses):
            return Unreadable(
                f"MoveThroughTo with {len(poses)} waypoints", "NumPositions differs", line=line
            )
        return MoveThroughTo(poses, line=line)
    if kind == "DwellType":
        return Dwell(_float(el, "DwellTime"), line=line)
    if kind == "SetEndEffectorType":
        setting = _float(el, "Setting")
        if setting == 1.0:
            return CloseGripper(line=line)
        if setting == 0.0:
            return OpenGripper(line=line)
        return Unreadable(f"SetEndEffector({setting})", "only settings 0 and 1", line=line)
    if kind == "OpenToolChangerType":
        return OpenToolChanger(line=line)
    if kind == "CloseToolChangerType":
        return CloseToolChanger(line=line)
    if kind in ("SetTransSpeedType", "SetTransAccelType"):
        speed = kind == "SetTransSpeedType"
        inner = _child(el, "TransSpeed" if speed else "TransAccel")
        if inner is None:
            raise CrclParseError(f"{kind} lacks its setting", line=line)
        sub = _xsi_type(inner)
        if sub.endswith("AbsoluteType"):
            value = _float(inner, "Setting")
            return (
                SetAbsoluteSpeed(value, line=line)
                if speed
                else SetAbsoluteAcceleration(value, line=line)
            )
        percent = 100.0 * _float(inner, "Fraction")
        return (
            SetRelativeSpeed(percent, line=line)
            if speed
            else SetRelativeAcceleration(percent, line=line)
        )
    if kind == "SetLengthUnitsType":
        return SetLengthUnits(_text(el, "UnitName"), line=line)
    if kind == "SetAngleUnitsType":
        return SetAngleUnits(_text(el, "UnitName"), line=line)
    if kind in ("SetEndPoseToleranceType", "SetIntermediatePoseToleranceType"):
        tol = _child(el, "Tolerance")
        if tol is None:
            raise CrclParseError(f"{kind} lacks its Tolerance", line=line)
        point = _text(tol, "XPointTolerance")
        if kind == "SetIntermediatePoseToleranceType":
            if not point:
                return Unreadable(kind, "no XPointTolerance", line=line)
            return SetIntermediatePointTolerance(float(point), line=line)
        if point:
            return SetEndPointTolerance(float(point), line=line)
        angle = _text(tol, "XAxisTolerance") or _text(tol, "ZAxisTolerance")
        if not angle:
            return Unreadable(kind, "no tolerance given", line=line)
        return SetEndAngleTolerance(float(angle), line=line)
    if kind == "StopMotionType":
        immediate = _text(el, "StopCondition") == "Immediate"
        return StopMotion(1 if immediate else 0, line=line)
    return Unreadable(kind.removesuffix("Type"), "not simulated by the Kitting Viewer", line=line)


def validate_crcl_xml(text: str | bytes, *, source: str | None = None) -> None:
    """Check a CRCL XML program as ``parse_crcl_xml`` does (well-formed, no DOCTYPE, valid
    against CRCLProgramInstance.xsd), without making its commands; CrclParseError if not."""
    _validated_root(text, source)


def _validated_root(text: str | bytes, source: str | None) -> etree._Element:
    data = text.encode("utf-8") if isinstance(text, str) else text
    try:
        root = etree.fromstring(data, _parser())
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno else None
        raise CrclParseError(
            f"not well-formed XML: {xml_error_text(exc)}", path=source, line=line
        ) from None
    doctype = doctype_line(root, data)
    if doctype is not None:
        raise CrclParseError(DOCTYPE_REFUSED, path=source, line=doctype)
    schema = crcl_program_schema()
    if not schema.validate(root):
        err = schema.error_log.last_error
        raise CrclParseError(
            f"invalid against CRCLProgramInstance.xsd: {err.message}",
            path=source,
            line=err.line,
        )
    return root


def parse_crcl_xml(text: str | bytes, *, source: str | None = None) -> CrclProgram:
    """Read and validate a CRCL XML program."""
    root = _validated_root(text, source)
    commands: list[Command] = []
    for el in root:
        tag = _local(el.tag)
        if tag == "InitCanon":
            commands.append(InitCanon(line=el.sourceline or 0))
        elif tag == "EndCanon":
            commands.append(EndCanon(0, line=el.sourceline or 0))
        elif tag == "MiddleCommand":
            try:
                commands.append(_middle(el))
            except ValueError as exc:
                raise CrclParseError(str(exc), path=source, line=el.sourceline) from exc
    return CrclProgram(tuple(commands), source=source, format="xml")


def load_crcl_xml(path: str | Path) -> CrclProgram:
    """Read and validate a CRCL XML program file."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise CrclParseError(f"cannot read: {exc.strerror}", path=path) from exc
    return parse_crcl_xml(data, source=str(path))


# ------------------------------------------------------------------------------------ writer
def _num(value: float) -> str:
    return repr(float(value))


def _sub(parent: etree._Element, tag: str, text: str | None = None) -> etree._Element:
    el = etree.SubElement(parent, tag)
    if text is not None:
        el.text = text
    return el


def _write_pose(parent: etree._Element, tag: str, pose: CrclPose) -> None:
    el = _sub(parent, tag)
    p = _sub(el, "Point")
    for name, v in zip(("X", "Y", "Z"), pose.point, strict=True):
        _sub(p, name, _num(v))
    for axis, vec in (("XAxis", pose.x_axis), ("ZAxis", pose.z_axis)):
        a = _sub(el, axis)
        for name, v in zip(("I", "J", "K"), vec, strict=True):
            _sub(a, name, _num(v))


def _fraction(cmd: Command, percent: float) -> str:
    if not 0.0 <= percent <= 100.0:
        raise CrclParseError(f"line {cmd.line}: {cmd.name}({percent}) has no CRCL XML form")
    return _num(percent / 100.0)


def _write_middle(root: etree._Element, cmd: Command, ident: int) -> None:
    el = _sub(root, "MiddleCommand")
    _sub(el, "CommandID", str(ident))

    def typed(name: str) -> None:
        el.set(_XSI_TYPE, name)

    if isinstance(cmd, Message):
        typed("MessageType")
        _sub(el, "Message", cmd.text)
    elif isinstance(cmd, MoveTo | MoveStraightTo):
        typed("MoveToType")
        _sub(el, "MoveStraight", "true" if isinstance(cmd, MoveStraightTo) else "false")
        _write_pose(el, "EndPosition", cmd.pose)
    elif isinstance(cmd, MoveThroughTo):
        typed("MoveThroughToType")
        _sub(el, "MoveStraight", "false")
        for pose in cmd.poses:
            _write_pose(el, "Waypoint", pose)
        _sub(el, "NumPositions", str(len(cmd.poses)))
    elif isinstance(cmd, Dwell):
        typed("DwellType")
        _sub(el, "DwellTime", _num(cmd.seconds))
    elif isinstance(cmd, OpenGripper | CloseGripper):
        typed("SetEndEffectorType")
        _sub(el, "Setting", "1" if isinstance(cmd, CloseGripper) else "0")
    elif isinstance(cmd, OpenToolChanger):
        typed("OpenToolChangerType")
    elif isinstance(cmd, CloseToolChanger):
        typed("CloseToolChangerType")
    elif isinstance(cmd, SetAbsoluteSpeed | SetRelativeSpeed):
        typed("SetTransSpeedType")
        inner = _sub(el, "TransSpeed")
        if isinstance(cmd, SetAbsoluteSpeed):
            inner.set(_XSI_TYPE, "TransSpeedAbsoluteType")
            _sub(inner, "Setting", _num(cmd.speed))
        else:
            inner.set(_XSI_TYPE, "TransSpeedRelativeType")
            _sub(inner, "Fraction", _fraction(cmd, cmd.percent))
    elif isinstance(cmd, SetAbsoluteAcceleration | SetRelativeAcceleration):
        typed("SetTransAccelType")
        inner = _sub(el, "TransAccel")
        if isinstance(cmd, SetAbsoluteAcceleration):
            inner.set(_XSI_TYPE, "TransAccelAbsoluteType")
            _sub(inner, "Setting", _num(cmd.acceleration))
        else:
            inner.set(_XSI_TYPE, "TransAccelRelativeType")
            _sub(inner, "Fraction", _fraction(cmd, cmd.percent))
    elif isinstance(cmd, SetLengthUnits):
        typed("SetLengthUnitsType")
        _sub(el, "UnitName", cmd.unit)
    elif isinstance(cmd, SetAngleUnits):
        typed("SetAngleUnitsType")
        _sub(el, "UnitName", cmd.unit)
    elif isinstance(cmd, SetEndPointTolerance | SetIntermediatePointTolerance):
        end = isinstance(cmd, SetEndPointTolerance)
        typed("SetEndPoseToleranceType" if end else "SetIntermediatePoseToleranceType")
        tol = _sub(el, "Tolerance")
        for name in ("XPointTolerance", "YPointTolerance", "ZPointTolerance"):
            _sub(tol, name, _num(cmd.tolerance))
    elif isinstance(cmd, SetEndAngleTolerance):
        typed("SetEndPoseToleranceType")
        tol = _sub(el, "Tolerance")
        for name in ("XAxisTolerance", "ZAxisTolerance"):
            _sub(tol, name, _num(cmd.tolerance))
    elif isinstance(cmd, StopMotion):
        typed("StopMotionType")
        _sub(el, "StopCondition", "Immediate" if cmd.is_emergency else "Normal")
    else:
        raise CrclParseError(f"line {cmd.line}: {cmd.name} has no CRCL XML form")


def render_crcl_xml(program: CrclProgram | list[Command] | tuple[Command, ...]) -> str:
    """A program as a CRCL XML document; it must start with InitCanon and end with EndCanon."""
    commands = list(program)
    if len(commands) < 2 or not isinstance(commands[0], InitCanon):
        raise CrclParseError("a CRCL XML program must start with InitCanon")
    if not isinstance(commands[-1], EndCanon):
        raise CrclParseError("a CRCL XML program must end with EndCanon")
    root = etree.Element("CRCLProgram", nsmap={"xsi": XSI})
    root.set(f"{{{XSI}}}noNamespaceSchemaLocation", "CRCLProgramInstance.xsd")
    init = _sub(root, "InitCanon")
    _sub(init, "CommandID", "1")
    for ident, cmd in enumerate(commands[1:-1], start=2):
        if isinstance(cmd, InitCanon | EndCanon):
            raise CrclParseError(f"line {cmd.line}: {cmd.name} only at the start or end")
        _write_middle(root, cmd, ident)
    end = _sub(root, "EndCanon")
    _sub(end, "CommandID", str(len(commands)))
    body = etree.tostring(root, pretty_print=True, encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + body


def write_crcl_xml(
    program: CrclProgram | list[Command] | tuple[Command, ...], path: str | Path
) -> None:
    """Write a program as a CRCL XML file."""
    files.write_text(path, render_crcl_xml(program))
