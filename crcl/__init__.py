"""CRCL programs: the command model, NIST's text CRCL and standard CRCL XML.

``load_program(path)`` detects the format (an XML document starts with ``<``);
``iter_program(path)`` streams the commands of a text file without holding them all.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from kitpipe.crcl.model import *  # noqa: F403
from kitpipe.crcl.model import Command, CrclProgram
from kitpipe.crcl.model import __all__ as _model_all
from kitpipe.crcl.text import (
    TextFile,
    iter_text_crcl,
    load_text_crcl,
    parse_text_crcl,
    render_command,
    render_pose,
    render_text_crcl,
    write_text_crcl,
)
from kitpipe.crcl.xml import (
    load_crcl_xml,
    parse_crcl_xml,
    render_crcl_xml,
    validate_crcl_xml,
    write_crcl_xml,
)
from kitpipe.errors import CrclParseError


def detect_format(head: str | bytes) -> str:
    """``"xml"`` when the text starts (after white space or a byte order mark) with ``<``."""
    if isinstance(head, bytes):
        head = head.decode("utf-8", errors="replace")
    return "xml" if head.lstrip("\ufeff \t\r\n").startswith("<") else "text"


def parse_program(text: str, *, compat: bool = False, source: str | None = None) -> CrclProgram:
    """Read a program from text in either format."""
    if detect_format(text) == "xml":
        return parse_crcl_xml(text, source=source)
    return parse_text_crcl(text, compat=compat, source=source)


def _read_head(path: Path) -> bytes:
    try:
        with path.open("rb") as f:
            return f.read(4096)
    except OSError as exc:
        raise CrclParseError(f"cannot read: {exc.strerror}", path=path) from exc


def load_program(path: str | Path, *, compat: bool = False) -> CrclProgram:
    """Read a text CRCL or CRCL XML program file (format detected automatically)."""
    path = Path(path)
    if detect_format(_read_head(path)) == "xml":
        return load_crcl_xml(path)
    return load_text_crcl(path, compat=compat)


def iter_program(path: str | Path, *, compat: bool = False) -> Iterator[Command]:
    """Stream the commands of a program file; text files are read line by line (a
    ``TextFile``), XML files whole."""
    path = Path(path)
    if detect_format(_read_head(path)) == "xml":
        return iter(load_crcl_xml(path))
    return TextFile(path, compat=compat)


__all__ = [
    *_model_all,
    "TextFile",
    "detect_format",
    "iter_program",
    "iter_text_crcl",
    "load_crcl_xml",
    "load_program",
    "load_text_crcl",
    "parse_crcl_xml",
    "parse_program",
    "parse_text_crcl",
    "render_command",
    "render_crcl_xml",
    "validate_crcl_xml",
    "render_pose",
    "render_text_crcl",
    "write_crcl_xml",
    "write_text_crcl",
]
