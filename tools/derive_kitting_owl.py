"""Derive ontology/kitting.owl from NIST's kitting.xsd (run once; then kitting.owl is the source).

Every complexType becomes an OWL class (``FooType`` -> ``Foo``) under its base type; every
element of a type's sequence becomes a property ``has<Class>_<Element>`` with domain and range,
annotated with what the XML form needs (element name, position, occurrences, whether it is a
reference by name). Simple types become datatypes; the unit enumerations become ``owl:oneOf``.

Usage: python tools/derive_kitting_owl.py PATH/TO/kitting.xsd ontology/kitting.owl
"""

from __future__ import annotations

import sys
from pathlib import Path

from lxml import etree
from rdflib import BNode, Graph, Literal, Namespace, URIRef
from rdflib.collection import Collection
from rdflib.namespace import OWL, RDF, RDFS, XSD

XS = "{http://www.w3.org/2001/XMLSchema}"
KIT = Namespace("https://kitpipe.dev/ontology/kitting.owl#")

# What an xs:IDREF element names (the xsd says only "IDREF").
REFERENCE_RANGES = {
    "RefObject": "SolidObject",
    "SkuName": "StockKeepingUnit",
    "KitTraySkuName": "StockKeepingUnit",
    "PartSkuName": "StockKeepingUnit",
    "DesignName": "KitDesign",
    "KitDesignName": "KitDesign",
    "EndEffectorName": "EndEffector",
}


def cls(type_name: str) -> str:
    return type_name[:-4] if type_name.endswith("Type") else type_name


def main(xsd_path: str, out_path: str) -> None:
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    root = etree.parse(xsd_path, parser).getroot()
    g = Graph()
    g.bind("kit", KIT)
    g.bind("owl", OWL)
    onto = URIRef(str(KIT).rstrip("#"))
    g.add((onto, RDF.type, OWL.Ontology))
    g.add((onto, RDFS.label, Literal("kitpipe kitting ontology")))
    g.add(
        (
            onto,
            RDFS.comment,
            Literal(
                "The kitting workstation: NIST's kitting.xsd (2013) as OWL 2 classes and "
                "has<Class>_<Attribute> properties. Annotations kit:xmlElement, kit:position, "
                "kit:minOccurs, kit:maxOccurs and kit:byName give the XML form."
            ),
        )
    )
    for name in ("xmlElement", "position", "minOccurs", "maxOccurs", "byName", "rootElement"):
        g.add((KIT[name], RDF.type, OWL.AnnotationProperty))

    simple: dict[str, URIRef] = {}
    for st in root.iter(f"{XS}simpleType"):
        name = st.get("name")
        dt = KIT[name]
        simple[name] = dt
        g.add((dt, RDF.type, RDFS.Datatype))
        restriction = st.find(f"{XS}restriction")
        enums = [e.get("value") for e in restriction.findall(f"{XS}enumeration")]
        if enums:
            lst = BNode()
            Collection(g, lst, [Literal(v) for v in enums])
            eq = BNode()
            g.add((eq, RDF.type, RDFS.Datatype))
            g.add((eq, OWL.oneOf, lst))
            g.add((dt, OWL.equivalentClass, eq))
        else:
            base = restriction.get("base").split(":")[1]
            eq = BNode()
            g.add((eq, RDF.type, RDFS.Datatype))
            g.add((eq, OWL.onDatatype, XSD[base]))
            facets = BNode()
            items = []
            for facet in restriction:
                if not isinstance(facet.tag, str):
                    continue
                f = BNode()
                g.add(
                    (
                        f,
                        XSD[etree.QName(facet).localname],
                        Literal(facet.get("value"), datatype=XSD[base]),
                    )
                )
                items.append(f)
            Collection(g, facets, items)
            g.add((eq, OWL.withRestrictions, facets))
            g.add((dt, OWL.equivalentClass, eq))

    for ct in root.iter(f"{XS}complexType"):
        c = cls(ct.get("name"))
        g.add((KIT[c], RDF.type, OWL.Class))
        doc = ct.find(f"{XS}annotation/{XS}documentation")
        if doc is not None and doc.text:
            g.add((KIT[c], RDFS.comment, Literal(" ".join(doc.text.split()))))
        if ct.get("abstract") == "true":
            g.add((KIT[c], RDFS.comment, Literal("abstract")))
        ext = ct.find(f"{XS}complexContent/{XS}extension")
        seq = ct.find(f"{XS}sequence")
        if ext is not None:
            g.add((KIT[c], RDFS.subClassOf, KIT[cls(ext.get("base"))]))
            seq = ext.find(f"{XS}sequence")
        if seq is None:
            continue
        for position, el in enumerate(seq.findall(f"{XS}element"), start=1):
            ename = el.get("name")
            etype = el.get("type")
            prop = KIT[f"has{c}_{ename}"]
            g.add((prop, RDFS.domain, KIT[c]))
            g.add((prop, KIT.xmlElement, Literal(ename)))
            g.add((prop, KIT.position, Literal(position)))
            g.add((prop, KIT.minOccurs, Literal(int(el.get("minOccurs", "1")))))
            max_occurs = el.get("maxOccurs", "1")
            g.add((prop, KIT.maxOccurs, Literal(max_occurs)))
            if max_occurs == "1":
                g.add((prop, RDF.type, OWL.FunctionalProperty))
            if etype == "xs:IDREF":
                g.add((prop, RDF.type, OWL.ObjectProperty))
                g.add((prop, KIT.byName, Literal(True)))
                g.add((prop, RDFS.range, KIT[REFERENCE_RANGES[ename]]))
            elif etype.startswith("xs:"):
                g.add((prop, RDF.type, OWL.DatatypeProperty))
                g.add((prop, RDFS.range, XSD[etype[3:]]))
            elif etype in simple:
                g.add((prop, RDF.type, OWL.DatatypeProperty))
                g.add((prop, RDFS.range, simple[etype]))
            else:
                g.add((prop, RDF.type, OWL.ObjectProperty))
                g.add((prop, RDFS.range, KIT[cls(etype)]))
    top = root.find(f"{XS}element")
    g.add((KIT[cls(top.get("type"))], KIT.rootElement, Literal(top.get("name"))))
    Path(out_path).write_bytes(g.serialize(format="xml").encode())


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
