"""kitpipe's OWL instance files (RDF/XML): one named individual per thing of the kitting model.

Each thing is an individual of its class; each field is an assertion of the field's
``has<Class>_<Element>`` property: nested things and references point to individuals, data values
are typed literals. Several values of one property keep their order through ``kit:sequence``.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

from rdflib import Graph, Literal, URIRef
from rdflib.namespace import RDF, XSD

from kitpipe.errors import OntologyError
from kitpipe.ontology.node import Node, Value
from kitpipe.ontology.rdf_adapter import KIT, local, parse_graph
from kitpipe.ontology.schema import FieldDef, KittingSchema, load_schema

INSTANCE_BASE = "https://kitpipe.dev/instances/"


def _datatype(schema: KittingSchema, fdef: FieldDef) -> URIRef:
    if fdef.range in schema.datatypes:
        return XSD[schema.datatypes[fdef.range].base]
    return XSD[fdef.range]


def render_owl_instances(
    root: Node, *, schema: KittingSchema | None = None, base: str | None = None
) -> str:
    """Write a node tree as an OWL ontology of individuals importing kitting.owl (RDF/XML).

    The output is deterministic: individuals in document order, properties in schema order.
    """
    schema = schema or load_schema()
    ns = base or f"{INSTANCE_BASE}{root.name}#"
    kit = str(KIT)
    xsd = str(XSD)
    out = [
        '<?xml version="1.0" encoding="utf-8"?>',
        "<rdf:RDF",
        '  xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#"',
        '  xmlns:rdfs="http://www.w3.org/2000/01/rdf-schema#"',
        '  xmlns:owl="http://www.w3.org/2002/07/owl#"',
        f'  xmlns:kit="{kit}"',
        f'  xml:base="{escape(ns.rstrip("#"))}">',
        f'  <owl:Ontology rdf:about="{escape(ns.rstrip("#"))}">',
        f'    <owl:imports rdf:resource="{escape(kit.rstrip("#"))}"/>',
        "  </owl:Ontology>",
        f'  <owl:AnnotationProperty rdf:about="{kit}sequence"/>',
    ]
    sequence: dict[str, int] = {}  # position of a thing among several values of one property
    for node in root.walk():
        cdef = schema.cls(node.cls)
        counts: dict[str, int] = {}
        for element, value in node.fields:
            if isinstance(value, Node) and value.name:
                fdef = cdef.field(element)
                if fdef is not None and fdef.multiple:
                    counts[element] = counts.get(element, 0) + 1
                    sequence[value.name] = counts[element]
    for node in root.walk():
        out.append(f'  <owl:NamedIndividual rdf:about="#{escape(node.name or "")}">')
        out.append(f'    <rdf:type rdf:resource="{kit}{node.cls}"/>')
        by_element = {f.element: f for f in schema.cls(node.cls).fields}
        for element, value in node.fields:
            if element == "Name":
                continue  # the individual's IRI carries the name
            fdef = by_element[element]
            tag = f"kit:{fdef.prop}"
            if isinstance(value, Node):
                out.append(f'    <{tag} rdf:resource="#{escape(value.name or "")}"/>')
            elif fdef.kind == "reference":
                out.append(f'    <{tag} rdf:resource="#{escape(value)}"/>')
            else:
                dt = _datatype(schema, fdef)
                out.append(f'    <{tag} rdf:datatype="{dt}">{escape(value)}</{tag}>')
        if node.name in sequence:
            position = sequence[node.name]
            out.append(f'    <kit:sequence rdf:datatype="{xsd}integer">{position}</kit:sequence>')
        out.append("  </owl:NamedIndividual>")
    out.append("</rdf:RDF>")
    return "\n".join(out) + "\n"


def parse_owl_instances(
    data: bytes | str, *, source: str | Path = "<string>", schema: KittingSchema | None = None
) -> Node:
    """Read a kitpipe OWL instance file back into its node tree."""
    schema = schema or load_schema()
    text = data.decode("utf-8") if isinstance(data, bytes) else data
    g = parse_graph(source, data=text)
    return _Builder(g, schema, source).root()


class _Builder:
    def __init__(self, g: Graph, schema: KittingSchema, source: str | Path) -> None:
        self.g = g
        self.schema = schema
        self.source = source
        self.kit = str(KIT)

    def class_of(self, subject: URIRef) -> str:
        classes = [
            local(o)
            for o in self.g.objects(subject, RDF.type)
            if isinstance(o, URIRef) and str(o).startswith(self.kit)
        ]
        if not classes:
            raise OntologyError(
                "individual has no kitting class", path=self.source, name=local(subject)
            )
        for cls in classes:
            if cls not in self.schema.classes:
                raise OntologyError(
                    f"unknown class {cls!r} in the kitting ontology",
                    path=self.source,
                    name=local(subject),
                )
        # the most specific of its classes
        classes.sort(key=lambda c: -len(self.schema.ancestors(c)))
        return classes[0]

    def _sequence(self, subject: URIRef) -> int:
        value = self.g.value(subject, KIT.sequence)
        return int(str(value)) if isinstance(value, Literal) else 0

    def root(self) -> Node:
        roots = list(self.g.subjects(RDF.type, KIT[self.schema.root_class]))
        if len(roots) != 1:
            raise OntologyError(
                f"expected exactly one {self.schema.root_class} individual, found {len(roots)}",
                path=self.source,
            )
        subject = roots[0]
        assert isinstance(subject, URIRef)
        return self.node(subject, frozenset())

    def node(self, subject: URIRef, seen: frozenset[str]) -> Node:
        name = local(subject)
        if name in seen:
            raise OntologyError("individual contains itself", path=self.source, name=name)
        cls = self.class_of(subject)
        cdef = self.schema.cls(cls)
        known = {KIT[f.prop]: f for f in cdef.fields}
        for pred in set(self.g.predicates(subject, None)):
            if str(pred).startswith(self.kit) and pred not in known and pred != KIT.sequence:
                raise OntologyError(
                    f"property {local(pred)!r} is not a property of {cls} in the kitting ontology",
                    path=self.source,
                    name=name,
                )
        values: list[tuple[str, Value]] = []
        for fdef in cdef.fields:
            if fdef.element == "Name":
                values.append(("Name", name))
                continue
            objects = list(self.g.objects(subject, KIT[fdef.prop]))
            if fdef.kind == "object":
                children = [o for o in objects if isinstance(o, URIRef)]
                children.sort(key=lambda o: (self._sequence(o), local(o)))
                for child in children:
                    values.append((fdef.element, self.node(child, seen | {name})))
            elif fdef.kind == "reference":
                for o in sorted(objects, key=str):
                    values.append((fdef.element, local(o)))
            else:
                for o in sorted(objects, key=str):
                    values.append((fdef.element, str(o)))
        return Node(cls, tuple(values))


def load_owl_instances(path: str | Path) -> Node:
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise OntologyError(f"cannot read: {exc.strerror}", path=path) from None
    return parse_owl_instances(data, source=path)
