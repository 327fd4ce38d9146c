"""The kitting schema, read from ``kitting.owl``: classes, their fields, and how each is written.

Every other part of kitpipe that needs to know the classes and properties of the kitting model
(the XML and OWL readers and writers, the database schema) asks this module, so that adding a
class or a property to ``kitting.owl`` is enough to extend them all.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path

from kitpipe.errors import OntologyError

KITTING_NS = "https://kitpipe.dev/ontology/kitting.owl#"
XSD_NS = "http://www.w3.org/2001/XMLSchema#"


@dataclass(frozen=True)
class FieldDef:
    """One property of a class, as an XML element and an OWL property."""

    prop: str  # OWL property name, has<DeclaringClass>_<Element>
    element: str  # XML element name
    owner: str  # the class that declares it
    kind: str  # "data" | "object" (a nested thing) | "reference" (a thing named by its Name)
    range: str  # class (object, reference) or datatype (data: "decimal", "LengthUnitType", ...)
    min_occurs: int
    max_occurs: int | None  # None: unbounded
    #: at most this many in NIST's kitting.xsd, where kitpipe's model allows more (0: kitpipe's
    #: own property, not in kitting.xsd); None: as ``max_occurs``
    nist_max_occurs: int | None = None

    @property
    def multiple(self) -> bool:
        return self.max_occurs is None or self.max_occurs > 1


@dataclass(frozen=True)
class ClassDef:
    """A class of the kitting model with all its fields, inherited ones first."""

    name: str
    parent: str | None
    abstract: bool
    fields: tuple[FieldDef, ...]

    def field(self, element: str) -> FieldDef | None:
        for f in self.fields:
            if f.element == element:
                return f
        return None


@dataclass(frozen=True)
class Datatype:
    """A named datatype: an enumeration (units) or a restricted XSD base type."""

    name: str
    base: str  # XSD base type name ("NMTOKEN", "decimal", ...)
    values: tuple[str, ...]  # enumeration values, empty if not an enumeration


@dataclass(frozen=True)
class KittingSchema:
    """All classes and datatypes of the kitting ontology."""

    classes: dict[str, ClassDef]
    datatypes: dict[str, Datatype]
    root_class: str
    root_element: str
    source: str

    def cls(self, name: str) -> ClassDef:
        try:
            return self.classes[name]
        except KeyError:
            raise OntologyError(f"unknown class {name!r}", name=name) from None

    def ancestors(self, name: str) -> tuple[str, ...]:
        """The class and its superclasses, nearest first."""
        out = []
        current: str | None = name
        while current is not None:
            out.append(current)
            current = self.cls(current).parent
        return tuple(out)

    def is_a(self, name: str, ancestor: str) -> bool:
        return ancestor in self._ancestor_sets()[name] if name in self.classes else False

    def ancestor_set(self, name: str) -> frozenset[str]:
        """The class and its superclasses (empty for a name that is no class)."""
        return self._ancestor_sets().get(name, frozenset())

    @cache  # noqa: B019 - schemas are few and live for the whole process
    def _ancestor_sets(self) -> dict[str, frozenset[str]]:
        return {n: frozenset(self.ancestors(n)) for n in self.classes}

    def subclasses(self, name: str) -> tuple[str, ...]:
        """Every class that is a ``name`` (itself included), in definition order."""
        return tuple(c for c in self.classes if self.is_a(c, name))

    def data_python_type(self, datatype: str) -> type:
        """The Python type a data value of this datatype reads as."""
        base = self.datatypes[datatype].base if datatype in self.datatypes else datatype
        if base in ("decimal", "double", "float"):
            return float
        if base in ("integer", "positiveInteger", "nonNegativeInteger", "int", "long"):
            return int
        if base == "boolean":
            return bool
        return str

    def __hash__(self) -> int:
        return hash(self.source)


def default_ontology_path() -> Path:
    return Path(str(resources.files("kitpipe.ontology").joinpath("kitting.owl")))


def load_schema(path: str | Path | None = None) -> KittingSchema:
    """Read the kitting schema from an OWL file (the packaged ``kitting.owl`` by default)."""
    resolved = Path(path).resolve() if path is not None else default_ontology_path()
    return _load_schema_cached(str(resolved))


@cache
def _load_schema_cached(path: str) -> KittingSchema:
    from kitpipe.ontology import rdf_adapter

    return rdf_adapter.schema_from_owl(path)
