"""The one module that talks to rdflib: reads the schema from kitting.owl, and OWL instance files.

rdflib's exceptions are turned into OntologyError here.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import rdflib
from rdflib import BNode, Graph, Literal, Namespace, URIRef
from rdflib.collection import Collection
from rdflib.namespace import OWL, RDF, RDFS, XSD

from kitpipe.errors import OntologyError
from kitpipe.ontology import literals
from kitpipe.ontology.schema import KITTING_NS, ClassDef, Datatype, FieldDef, KittingSchema

KIT = Namespace(KITTING_NS)


@contextmanager
def rdflib_quiet() -> Iterator[None]:
    """rdflib logs (with tracebacks) what it cannot convert or resolve, such as a literal that
    is not of its datatype or an IRI without a base; kitpipe reports such input itself."""
    logger = logging.getLogger("rdflib")
    level = logger.level
    logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        logger.setLevel(level)


def parse_graph(source: str | Path, *, data: str | None = None) -> Graph:
    """Parse an RDF/XML (or Turtle) file into a graph, with a clear error on failure."""
    with rdflib_quiet():
        return _parse_graph(source, data)


def _parse_graph(source: str | Path, data: str | None) -> Graph:
    g = Graph()
    fmt = "turtle" if str(source).endswith((".ttl", ".turtle")) else "xml"
    try:
        if data is not None:
            g.parse(data=data, format=fmt, publicID=str(source))
        else:
            g.parse(str(source), format=fmt)
    except Exception as exc:  # rdflib raises many unrelated types (SAX, BadSyntax, ...)
        line = getattr(exc, "getLineNumber", lambda: None)()
        column = getattr(exc, "getColumnNumber", lambda: None)()
        error = exc
        message = getattr(exc, "getMessage", lambda: str(error))()
        raise OntologyError(
            f"not readable as OWL ({fmt}): {message}", path=source, line=line, column=column
        ) from None
    return g


def local(term: Any) -> str:
    text = str(term)
    for sep in ("#", "/"):
        if sep in text:
            return text.rsplit(sep, 1)[1]
    return text


def schema_from_owl(path: str) -> KittingSchema:
    """Build the KittingSchema from the classes and annotated properties of an OWL file."""
    g = parse_graph(path)
    parents: dict[str, str | None] = {}
    abstract: set[str] = set()
    for c in g.subjects(RDF.type, OWL.Class):
        if not isinstance(c, URIRef):
            continue
        name = local(c)
        parent = g.value(c, RDFS.subClassOf)
        parents[name] = local(parent) if isinstance(parent, URIRef) else None
        if (c, RDFS.comment, Literal("abstract")) in g:
            abstract.add(name)
    datatypes: dict[str, Datatype] = {}
    for d in g.subjects(RDF.type, RDFS.Datatype):
        if not isinstance(d, URIRef):
            continue
        eq = g.value(d, OWL.equivalentClass)
        values: tuple[str, ...] = ()
        base = "string"
        if eq is not None:
            one_of = g.value(eq, OWL.oneOf)
            if one_of is not None:
                values = tuple(str(v) for v in Collection(g, one_of))
                base = "NMTOKEN"
            on = g.value(eq, OWL.onDatatype)
            if on is not None:
                base = local(on)
        datatypes[local(d)] = Datatype(local(d), base, values)
    own: dict[str, list[tuple[int, FieldDef]]] = {name: [] for name in parents}
    for prop in set(g.subjects(KIT.xmlElement, None)):
        pname = local(prop)
        domain = g.value(prop, RDFS.domain)
        rng = g.value(prop, RDFS.range)
        if domain is None or rng is None:
            raise OntologyError("property without domain or range", path=path, name=pname)
        owner = local(domain)
        if owner not in own:
            raise OntologyError(f"domain {owner!r} is not a class", path=path, name=pname)
        if (prop, KIT.byName, None) in g:
            kind = "reference"
        elif (prop, RDF.type, OWL.ObjectProperty) in g:
            kind = "object"
        else:
            kind = "data"
        max_text = str(g.value(prop, KIT.maxOccurs, default=Literal("1")))
        min_value = g.value(prop, KIT.minOccurs, default=Literal(1))
        position = g.value(prop, KIT.position, default=Literal(999))
        nist_max = g.value(prop, KIT.nistMaxOccurs)
        fdef = FieldDef(
            prop=pname,
            element=str(g.value(prop, KIT.xmlElement)),
            owner=owner,
            kind=kind,
            range=local(rng),
            min_occurs=int(str(min_value)),
            max_occurs=None if max_text == "unbounded" else int(max_text),
            nist_max_occurs=None if nist_max is None else int(str(nist_max)),
        )
        own[owner].append((int(str(position)), fdef))
    for items in own.values():
        items.sort(key=lambda item: (item[0], item[1].element))

    classes: dict[str, ClassDef] = {}

    def build(name: str, seen: tuple[str, ...] = ()) -> ClassDef:
        if name in classes:
            return classes[name]
        if name in seen:
            raise OntologyError("class hierarchy has a cycle", path=path, name=name)
        parent = parents.get(name)
        if parent is not None and parent not in parents:
            raise OntologyError(f"superclass {parent!r} is not defined", path=path, name=name)
        inherited = build(parent, (*seen, name)).fields if parent else ()
        classes[name] = ClassDef(
            name, parent, name in abstract, inherited + tuple(f for _, f in own[name])
        )
        return classes[name]

    for name in sorted(parents):
        build(name)
    roots = [(local(s), str(o)) for s, o in g.subject_objects(KIT.rootElement)]
    if len(roots) != 1:
        raise OntologyError("exactly one class must carry kit:rootElement", path=path)
    ordered = {n: classes[n] for n in sorted(classes)}
    return KittingSchema(ordered, datatypes, roots[0][0], roots[0][1], path)


# A value of a property: (True, IRI) for a resource, (False, lexical form) for a literal.
Term = tuple[bool, str]


class GraphStore:
    """The statements of any RDF/XML instance file, read through rdflib, as plain strings."""

    def __init__(self, g: Graph) -> None:
        self.g = g

    def types(self, subject: str) -> list[str]:
        return [str(o) for o in self.g.objects(URIRef(subject), RDF.type) if isinstance(o, URIRef)]

    def objects(self, subject: str, predicate: str) -> list[Term]:
        return [
            (isinstance(o, URIRef), str(o))
            for o in self.g.objects(URIRef(subject), URIRef(predicate))
            if isinstance(o, URIRef | Literal)
        ]

    def predicates(self, subject: str) -> set[str]:
        return {str(p) for p in self.g.predicates(URIRef(subject), None)}

    def subjects_of_type(self, cls: str) -> list[str]:
        return [str(s) for s in self.g.subjects(RDF.type, URIRef(cls)) if isinstance(s, URIRef)]

    def line(self, subject: str) -> int | None:
        return None  # rdflib keeps no source lines


@contextmanager
def _literals_as_written() -> Iterator[None]:
    """Keep literals' lexical forms as the file writes them, and log nothing about ill-typed
    ones (rdflib normalises ``01`` to ``1`` and logs a traceback for ``seven``^^xsd:decimal)."""
    normalize = rdflib.NORMALIZE_LITERALS
    logger = logging.getLogger("rdflib.term")
    level = logger.level
    rdflib.NORMALIZE_LITERALS = False
    logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        rdflib.NORMALIZE_LITERALS = normalize
        logger.setLevel(level)


_FACETS = {
    str(XSD[f]): f
    for f in (
        "minExclusive",
        "minInclusive",
        "maxExclusive",
        "maxInclusive",
        "length",
        "minLength",
        "maxLength",
        "pattern",
    )
}


class DataGraph:
    """An OWL file and the ontologies it imports, as ``literals`` needs them: the file's data
    property assertions, the ranges and functional data properties of all of them, the
    classes asserted for the file's individuals and the class hierarchy."""

    def __init__(self, source: str | Path, data: bytes, imports: list[Path]) -> None:
        with _literals_as_written():
            self.main = parse_graph(source, data=data.decode("utf-8"))
            self.union = Graph()
            for triple in self.main:
                self.union.add(triple)
            for path in imports:
                for triple in parse_graph(path):
                    self.union.add(triple)
        self._triples: dict[literals.Assertion, tuple[Any, Any, Any]] = {}

    def _literal(self, term: Literal) -> literals.Literal:
        datatype = str(term.datatype) if term.datatype is not None else None
        return literals.Literal(str(term), datatype, term.language)

    def _range(self, term: Any) -> literals.DataRange:
        g = self.union
        name = literals.short(str(term)) if isinstance(term, URIRef) else "an anonymous data range"
        definition = term
        if isinstance(term, URIRef) and not literals.is_supported(str(term)):
            definition = g.value(term, OWL.equivalentClass)
            if definition is None:
                return literals.DataRange(name, str(term), known=False)
        if isinstance(definition, URIRef):
            return literals.DataRange(name, str(definition))
        one_of = g.value(definition, OWL.oneOf)
        if one_of is not None:
            members = tuple(
                self._literal(m) for m in Collection(g, one_of) if isinstance(m, Literal)
            )
            return literals.DataRange(name, str(RDFS.Literal), one_of=members)
        base = g.value(definition, OWL.onDatatype)
        restrictions = g.value(definition, OWL.withRestrictions)
        if isinstance(base, URIRef) and literals.is_supported(str(base)):
            facets: list[tuple[str, literals.Literal]] = []
            for node in Collection(g, restrictions) if restrictions is not None else []:
                for p, o in g.predicate_objects(node):
                    if str(p) in _FACETS and isinstance(o, Literal):
                        facets.append((_FACETS[str(p)], self._literal(o)))
            return literals.DataRange(name, str(base), facets=tuple(facets))
        return literals.DataRange(name, str(RDFS.Literal), known=False)

    def ranges(self) -> dict[str, list[literals.DataRange]]:
        """The ranges of every data property of the file and its imports."""
        out: dict[str, list[literals.DataRange]] = {}
        for prop in set(self.union.subjects(RDF.type, OWL.DatatypeProperty)):
            out[str(prop)] = [self._range(r) for r in self.union.objects(prop, RDFS.range)]
        return out

    def functional(self) -> frozenset[str]:
        g = self.union
        return frozenset(
            str(p)
            for p in g.subjects(RDF.type, OWL.FunctionalProperty)
            if (p, RDF.type, OWL.DatatypeProperty) in g
        )

    def assertions(self) -> list[literals.Assertion]:
        """The file's assertions of data properties (not annotations), in a stable order."""
        data_props = set(self.union.subjects(RDF.type, OWL.DatatypeProperty))
        out = []
        for s, p, o in self.main:
            if p in data_props and isinstance(o, Literal):
                assertion = literals.Assertion(str(s), str(p), self._literal(o))
                self._triples[assertion] = (s, p, o)
                out.append(assertion)
        out.sort(key=lambda a: (a.subject, a.prop, a.literal.lexical))
        return out

    def asserted_types(self) -> dict[str, set[str]]:
        """The named classes each individual of the file is asserted to belong to."""
        out: dict[str, set[str]] = {}
        for s, o in self.main.subject_objects(RDF.type):
            if isinstance(o, URIRef) and not isinstance(s, BNode):
                out.setdefault(str(s), set()).add(str(o))
        return out

    def superclasses(self) -> dict[str, set[str]]:
        """Each named class's direct named superclasses, in the file and its imports."""
        out: dict[str, set[str]] = {}
        for s, o in self.union.subject_objects(RDFS.subClassOf):
            if isinstance(s, URIRef) and isinstance(o, URIRef):
                out.setdefault(str(s), set()).add(str(o))
        return out

    def ntriples_without(self, dropped: list[literals.Assertion]) -> bytes:
        """The file's statements without some assertions, as N-Triples."""
        g = Graph()
        for triple in self.main:
            g.add(triple)
        for assertion in dropped:
            g.remove(self._triples[assertion])
        return g.serialize(format="nt", encoding="utf-8")


RDF_NS = str(RDF)
XSD_NS = str(XSD)
__all__ = [
    "KIT",
    "RDF_NS",
    "XSD_NS",
    "DataGraph",
    "GraphStore",
    "Term",
    "local",
    "parse_graph",
    "schema_from_owl",
]
