"""NIST's kitting instance XML (kitting.xsd, namespace ``urn:kitting``): read (validated) and write.

The one module of the ontology stage that uses lxml. External entities, DTDs and network
access are disabled in every parser.
"""

from __future__ import annotations

import re
from functools import cache
from importlib import resources
from pathlib import Path

from lxml import etree

from kitpipe import files
from kitpipe.errors import OntologyError
from kitpipe.ontology.node import Node, Value
from kitpipe.ontology.schema import ClassDef, FieldDef, KittingSchema, load_schema
from kitpipe.ontology.workstation import DEFAULT_ROBOT_SPEED_M_S, METERS_PER_UNIT

KITTING_XML_NS = "urn:kitting"
XSI_NS = "http://www.w3.org/2001/XMLSchema-instance"
XSI_TYPE = f"{{{XSI_NS}}}type"
_NS = f"{{{KITTING_XML_NS}}}"


def xml_parser() -> etree.XMLParser:
    """An XML parser that resolves no entity, loads no DTD and never touches the network."""
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        huge_tree=True,
        remove_comments=True,
    )


@cache
def _kitting_xsd() -> etree.XMLSchema:
    path = resources.files("kitpipe.ontology").joinpath("schemas/kitting.xsd")
    doc = etree.parse(str(path), xml_parser())
    return etree.XMLSchema(doc)


def xml_error_text(exc: etree.XMLSyntaxError) -> str:
    """lxml's message of a syntax error, without the position it repeats on a second line."""
    text = str(exc.msg or exc)
    return re.sub(r"\s*,?\s*line \d+, column \d+\s*$", "", text).strip()


#: what an XML reader says of a file with a DOCTYPE
DOCTYPE_REFUSED = (
    "has a DOCTYPE (DTD or entity declarations), which kitpipe does not read: write the text "
    "of each entity in its place"
)


def doctype_line(root: etree._Element, data: bytes) -> int | None:
    """The line of the document's DOCTYPE, or None without one. kitpipe reads no DTD (and so no
    entity): an entity left unexpanded would be dropped or break schema validation."""
    info = root.getroottree().docinfo
    if not info.doctype and info.internalDTD is None:
        return None
    at = data.find(b"<!DOCTYPE")
    return data.count(b"\n", 0, at) + 1 if at >= 0 else 1


def parse_xml_document(data: bytes, source: str | Path) -> etree._ElementTree:
    """Parse XML bytes; a malformed file gives its path, line and column."""
    try:
        root = etree.fromstring(data, xml_parser())
    except etree.XMLSyntaxError as exc:
        line, column = exc.position
        raise OntologyError(
            f"malformed XML: {xml_error_text(exc)}", path=source, line=line, column=column
        ) from None
    line = doctype_line(root, data)
    if line is not None:
        raise OntologyError(DOCTYPE_REFUSED, path=source, line=line)
    return etree.ElementTree(root)


def validate_kitting_xml(doc: etree._ElementTree, source: str | Path) -> None:
    """Validate against kitting.xsd; a violation gives the element path and the rule."""
    schema = _kitting_xsd()
    if schema.validate(doc):
        return
    err = schema.error_log[0]
    path = readable_path(doc, err.path or "")
    message = err.message.replace("{urn:kitting}", "")
    raise OntologyError(
        f"not valid against kitting.xsd at {path}: {message}", path=source, line=err.line
    )


def readable_path(doc: etree._ElementTree, xpath: str) -> str:
    """An error's element path with element names (``/KittingWorkstation/Object[3]/Part``)."""
    try:
        found = doc.xpath(xpath) if xpath else []
    except etree.XPathError:
        found = []
    element = found[0] if isinstance(found, list) and found else None
    if not isinstance(element, etree._Element):
        return xpath.replace("{urn:kitting}", "")
    steps: list[str] = []
    while element is not None:
        name = etree.QName(element).localname
        parent = element.getparent()
        if parent is not None:
            same = [e for e in parent if e.tag == element.tag]
            if len(same) > 1:
                name += f"[{same.index(element) + 1}]"
        steps.append(name)
        element = parent
    return "/" + "/".join(reversed(steps))


def parse_kitting_xml(
    data: bytes, *, source: str | Path = "<string>", schema: KittingSchema | None = None
) -> Node:
    """Read a NIST kitting instance file into its node tree (validated against kitting.xsd)."""
    schema = schema or load_schema()
    doc = parse_xml_document(data, source)
    root = doc.getroot()
    if etree.QName(root).localname != schema.root_element:
        raise OntologyError(
            f"root element is {etree.QName(root).localname!r}, expected {schema.root_element!r}",
            path=source,
            line=root.sourceline,
        )
    validate_kitting_xml(doc, source)
    return _Reader(schema, source).node(root, schema.root_class)


class _Reader:
    def __init__(self, schema: KittingSchema, source: str | Path) -> None:
        self.schema = schema
        self.source = source
        # class -> {namespaced tag: (element, nested class or None for a text value)}
        self._fields: dict[str, dict[str, tuple[str, str | None]]] = {}

    def fields_of(self, cls: str) -> dict[str, tuple[str, str | None]]:
        found = self._fields.get(cls)
        if found is None:
            found = {
                f"{_NS}{f.element}": (f.element, f.range if f.kind == "object" else None)
                for f in self.schema.cls(cls).fields
            }
            self._fields[cls] = found
        return found

    def node(self, element: etree._Element, declared: str) -> Node:
        xsi = element.get(XSI_TYPE)
        cls = declared
        if xsi is not None:
            cls = xsi.split(":")[-1]
            cls = cls[:-4] if cls.endswith("Type") else cls
        if cls not in self.schema.classes:
            raise OntologyError(
                f"class {cls!r} is not in the kitting ontology",
                path=self.source,
                line=element.sourceline,
            )
        fields = self.fields_of(cls)
        values: list[tuple[str, Value]] = []
        append = values.append
        for child in element:
            entry = fields.get(child.tag)
            if entry is None:
                if not isinstance(child.tag, str):
                    continue  # a processing instruction
                tag = child.tag[len(_NS) :] if child.tag.startswith(_NS) else child.tag
                raise OntologyError(
                    f"{cls} has no property {tag!r} in the kitting ontology",
                    path=self.source,
                    line=child.sourceline,
                )
            name, nested = entry
            if nested is not None:
                append((name, self.node(child, nested)))
            else:
                text = child.text
                append((name, text.strip() if text else ""))
        return Node(cls, tuple(values), element.sourceline)


def render_kitting_xml(root: Node, *, schema: KittingSchema | None = None) -> str:
    """Write a node tree as a NIST kitting instance file (valid against kitting.xsd).

    What kitting.xsd cannot hold is refused (``nist_form``): several robots, a robot's
    ``MaximumSpeed`` other than the Kitting Viewer's."""
    schema = schema or load_schema()
    root = nist_form(root, schema)
    nsmap = {None: KITTING_XML_NS, "xsi": XSI_NS}
    top = etree.Element(f"{_NS}{schema.root_element}", nsmap=nsmap)
    top.set(f"{{{XSI_NS}}}schemaLocation", f"{KITTING_XML_NS} kitting.xsd")
    _fill(top, root, schema)
    etree.indent(top, space="  ")
    body = etree.tostring(top, encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n"


#: kitpipe's own properties that NIST's files imply (class, element: value in meters): a
#: robot's MaximumSpeed of the Kitting Viewer's 1 m/s says nothing a NIST file does not
_IMPLIED = {("Robot", "MaximumSpeed"): DEFAULT_ROBOT_SPEED_M_S}


def nist_form(root: Node, schema: KittingSchema | None = None) -> Node:
    """The tree as NIST's kitting.xsd can hold it: kitpipe's own properties that NIST's files
    imply (``_IMPLIED``) left out. Raises OntologyError if it has more values of a property
    than kitting.xsd allows (several robots) or another property of kitpipe's own (the fields
    whose ``nist_max_occurs`` kitting.owl gives): such a workstation is written in kitpipe's
    OWL instead."""
    schema = schema or load_schema()
    per_unit = METERS_PER_UNIT.get(root.text("LengthUnit") or "meter", 1.0)
    by_class: dict[str, dict[str, FieldDef]] = {}

    def visit(node: Node) -> Node:
        limited = by_class.get(node.cls)
        if limited is None:
            fields = schema.cls(node.cls).fields
            limited = {f.element: f for f in fields if f.nist_max_occurs is not None}
            by_class[node.cls] = limited
        kept: list[tuple[str, Value]] = []
        found: dict[str, list[Value]] = {}
        changed = False
        for element, value in node.fields:
            if element in limited and not _implied(node.cls, element, value, per_unit):
                found.setdefault(element, []).append(value)
            elif element in limited:
                changed = True
                continue
            if isinstance(value, Node):
                nested = visit(value)
                changed |= nested is not value
                value = nested
            kept.append((element, value))
        for element, values in found.items():
            most = limited[element].nist_max_occurs or 0
            if len(values) <= most:
                continue
            if most == 0:
                raise OntologyError(
                    f"{element} {values[0]} is kitpipe's own property of a {node.cls}, not in "
                    "NIST's kitting.xsd: write the workstation as kitpipe OWL (.owl) instead",
                    name=node.name,
                )
            names = [(v.name or "?") if isinstance(v, Node) else v for v in values]
            raise OntologyError(
                f"NIST's kitting.xsd allows {most} {element} in a {node.cls}; this one has "
                f"{len(values)} ({', '.join(names)}): write it as kitpipe OWL (.owl) instead",
                name=node.name,
            )
        return node.with_fields(tuple(kept)) if changed else node

    return visit(root)


def _implied(cls: str, element: str, value: Value, per_unit: float) -> bool:
    meters = _IMPLIED.get((cls, element))
    if meters is None or not isinstance(value, str):
        return False
    try:
        return abs(float(value) * per_unit - meters) <= 1e-9 * meters
    except ValueError:
        return False


def _fill(element: etree._Element, node: Node, schema: KittingSchema) -> None:
    cdef: ClassDef = schema.cls(node.cls)
    by_element = {f.element: f for f in cdef.fields}
    for tag, value in node.fields:
        child = etree.SubElement(element, f"{_NS}{tag}")
        if isinstance(value, Node):
            fdef = by_element.get(tag)
            if fdef is None or value.cls != fdef.range or schema.cls(value.cls).abstract:
                child.set(XSI_TYPE, f"{value.cls}Type")
            _fill(child, value, schema)
        else:
            child.text = value


def load_kitting_xml(path: str | Path) -> Node:
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise OntologyError(f"cannot read: {exc.strerror}", path=path) from None
    return parse_kitting_xml(data, source=path)


def write_kitting_xml(root: Node, path: str | Path) -> None:
    files.write_text(path, render_kitting_xml(root))
