"""The SOAP ontology (``soap.owl``): kitting actions, predicates and functions as typed data.

``load_soap()`` reads the packaged ``soap.owl`` (or any file in its vocabulary) into frozen
dataclasses; ``Soap.domain(variant)`` gives one planning domain ("classical", "numeric" or
"counted") with only the predicates, functions and types its actions use. Every PDDL domain
of kitpipe is generated from this data. A malformed file raises OntologyError naming the
individual at fault.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

from rdflib import Graph, Literal, Namespace, URIRef
from rdflib.collection import Collection
from rdflib.namespace import OWL, RDF, RDFS
from rdflib.term import Node as RdfNode

from kitpipe.errors import OntologyError
from kitpipe.ontology.rdf_adapter import local, parse_graph

SOAP_NS = "https://kitpipe.dev/ontology/soap.owl#"
KITTING_NS = "https://kitpipe.dev/ontology/kitting.owl#"
SOAP_PATH = Path(__file__).with_name("soap.owl")
VARIANTS = ("classical", "numeric", "counted")
MAX_ARGUMENTS = 4
COMPARATORS = ("<", "<=", ">", ">=", "=")
OPERATORS = ("increase", "decrease", "assign")

S = Namespace(SOAP_NS)


@dataclass(frozen=True, slots=True)
class PlanningType:
    """A parameter type: a class of kitting.owl, or a SOAP class (a union, or Count).

    ``kitting_classes`` are the kitting classes whose objects belong to the type (empty for
    a type whose objects are generated per problem, such as Count).
    """

    name: str
    iri: str
    kitting_classes: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Parameter:
    name: str
    type: PlanningType


@dataclass(frozen=True, slots=True)
class Predicate:
    name: str
    parameters: tuple[Parameter, ...]
    description: str = ""


@dataclass(frozen=True, slots=True)
class Function:
    name: str
    parameters: tuple[Parameter, ...]
    description: str = ""


@dataclass(frozen=True, slots=True)
class PredicateLiteral:
    """A predicate applied to parameters of the action (by parameter name)."""

    predicate: str
    args: tuple[str, ...]
    positive: bool = True


@dataclass(frozen=True, slots=True)
class FunctionTerm:
    function: str
    args: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class NumericCondition:
    comparator: str
    left: FunctionTerm
    right: FunctionTerm | float


@dataclass(frozen=True, slots=True)
class NumericEffect:
    operator: str
    target: FunctionTerm
    value: FunctionTerm | float


Condition = PredicateLiteral | NumericCondition
Effect = PredicateLiteral | NumericEffect


@dataclass(frozen=True, slots=True)
class Action:
    name: str
    parameters: tuple[Parameter, ...]
    preconditions: tuple[Condition, ...]
    effects: tuple[Effect, ...]
    description: str = ""
    ident: str = ""

    def parameter(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)


@dataclass(frozen=True, slots=True)
class Domain:
    """One planning domain of SOAP: its actions and what they use."""

    name: str
    variant: str
    actions: tuple[Action, ...]
    predicates: tuple[Predicate, ...]
    functions: tuple[Function, ...]
    types: tuple[PlanningType, ...]
    description: str = ""

    def action(self, name: str) -> Action:
        for a in self.actions:
            if a.name == name:
                return a
        raise KeyError(name)

    def predicate(self, name: str) -> Predicate:
        for p in self.predicates:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def is_numeric(self) -> bool:
        return bool(self.functions)


@dataclass(frozen=True, slots=True)
class Soap:
    domains: tuple[Domain, ...]
    predicates: tuple[Predicate, ...]
    functions: tuple[Function, ...]
    source: str = ""

    def domain(self, variant: str) -> Domain:
        for d in self.domains:
            if d.variant == variant:
                return d
        known = ", ".join(d.variant for d in self.domains)
        raise OntologyError(
            f"no domain of variant {variant!r} (there are: {known})", path=self.source
        )


# ---- reading --------------------------------------------------------------------------------


class _Reader:
    """Reads the SOAP individuals of one RDF graph; every error names the individual."""

    def __init__(self, graph: Graph, source: str) -> None:
        self.g = graph
        self.source = source
        self._types: dict[str, PlanningType] = {}

    def fail(self, message: str, node: RdfNode) -> OntologyError:
        return OntologyError(message, path=self.source, name=local(node))

    def of_class(self, cls: str) -> list[URIRef]:
        found = [s for s in self.g.subjects(RDF.type, S[cls]) if isinstance(s, URIRef)]
        return sorted(found, key=str)

    def text(self, node: RdfNode, prop: str, *, required: bool = True) -> str | None:
        values = list(self.g.objects(node, S[prop]))
        if len(values) > 1:
            raise self.fail(f"{prop} has {len(values)} values, expected one", node)
        if not values:
            if required:
                raise self.fail(f"missing {prop}", node)
            return None
        value = values[0]
        if not isinstance(value, Literal):
            raise self.fail(f"{prop} must be a literal value", node)
        return str(value)

    def req_text(self, node: RdfNode, prop: str) -> str:
        value = self.text(node, prop)
        if value is None:  # unreachable: text() raises for a missing required value
            raise self.fail(f"missing {prop}", node)
        return value

    def req_ref(self, node: RdfNode, prop: str) -> URIRef:
        value = self.ref(node, prop)
        if value is None:  # unreachable: ref() raises for a missing required value
            raise self.fail(f"missing {prop}", node)
        return value

    def number(self, node: RdfNode, prop: str) -> float | None:
        text = self.text(node, prop, required=False)
        if text is None:
            return None
        try:
            return float(Decimal(text.strip()))
        except InvalidOperation:
            raise self.fail(f"{prop} is not a number: {text!r}", node) from None

    def ref(self, node: RdfNode, prop: str, *, required: bool = True) -> URIRef | None:
        values = [v for v in self.g.objects(node, S[prop])]
        if len(values) > 1:
            raise self.fail(f"{prop} has {len(values)} values, expected one", node)
        if not values:
            if required:
                raise self.fail(f"missing {prop}", node)
            return None
        if not isinstance(values[0], URIRef):
            raise self.fail(f"{prop} must name an individual", node)
        return values[0]

    def refs(self, node: RdfNode, prop: str) -> list[URIRef]:
        values = list(self.g.objects(node, S[prop]))
        for v in values:
            if not isinstance(v, URIRef):
                raise self.fail(f"{prop} must name individuals", node)
        return sorted((v for v in values if isinstance(v, URIRef)), key=str)

    def is_a(self, node: RdfNode, cls: str) -> bool:
        return (node, RDF.type, S[cls]) in self.g

    # ---- types and parameters ---------------------------------------------------------
    def planning_type(self, iri: URIRef, owner: RdfNode) -> PlanningType:
        key = str(iri)
        if key in self._types:
            return self._types[key]
        name = local(iri)
        if key.startswith(KITTING_NS):
            found = PlanningType(name, key, (name,))
        elif key.startswith(SOAP_NS):
            found = PlanningType(name, key, self.union_members(iri, owner))
        else:
            raise self.fail(
                f"parameter type {key} is neither a kitting.owl nor a SOAP class", owner
            )
        self._types[key] = found
        return found

    def union_members(self, iri: URIRef, owner: RdfNode) -> tuple[str, ...]:
        if (iri, RDF.type, OWL.Class) not in self.g:
            raise self.fail(f"parameter type {local(iri)} is not declared as a class", owner)
        members: list[str] = []
        for eq in self.g.objects(iri, OWL.equivalentClass):
            for union in self.g.objects(eq, OWL.unionOf):
                for member in Collection(self.g, union):
                    if not str(member).startswith(KITTING_NS):
                        raise self.fail(
                            f"{local(iri)}: union member {member} is not a kitting class", iri
                        )
                    members.append(local(member))
        return tuple(members)

    def parameters(self, owner: RdfNode, prop: str) -> tuple[Parameter, ...]:
        by_position: dict[int, Parameter] = {}
        for p in self.refs(owner, prop):
            name = self.req_text(p, "hasParameter_Name")
            position_text = self.text(p, "hasParameter_Position")
            try:
                position = int(str(position_text))
            except ValueError:
                raise self.fail(
                    f"hasParameter_Position is not an integer: {position_text!r}", p
                ) from None
            type_iri = self.req_ref(p, "hasParameter_Type")
            if position in by_position:
                raise self.fail(f"two parameters at position {position}", owner)
            by_position[position] = Parameter(name, self.planning_type(type_iri, p))
        expected = list(range(1, len(by_position) + 1))
        if sorted(by_position) != expected:
            raise self.fail(
                f"parameter positions must be 1..{len(by_position)}, got {sorted(by_position)}",
                owner,
            )
        params = tuple(by_position[i] for i in expected)
        names = [p.name for p in params]
        if len(set(names)) != len(names):
            raise self.fail("two parameters have the same name", owner)
        return params

    # ---- predicates and functions -------------------------------------------------------
    def predicates(self) -> dict[str, tuple[URIRef, Predicate]]:
        out: dict[str, tuple[URIRef, Predicate]] = {}
        for node in self.of_class("Predicate"):
            name = self.req_text(node, "hasPredicate_Name")
            if name in {p.name for _, p in out.values()}:
                raise self.fail(f"two predicates are named {name!r}", node)
            pred = Predicate(
                name, self.parameters(node, "hasPredicate_Parameter"), self.comment(node)
            )
            out[str(node)] = (node, pred)
        return out

    def functions(self) -> dict[str, tuple[URIRef, Function]]:
        out: dict[str, tuple[URIRef, Function]] = {}
        for node in self.of_class("Function"):
            name = self.req_text(node, "hasFunction_Name")
            fn = Function(name, self.parameters(node, "hasFunction_Parameter"), self.comment(node))
            out[str(node)] = (node, fn)
        return out

    def comment(self, node: RdfNode) -> str:
        value = self.g.value(node, RDFS.comment)
        return str(value) if value is not None else ""


def _arguments(
    reader: _Reader,
    node: URIRef,
    prop_prefix: str,
    action_params: dict[str, Parameter],
    param_names: dict[str, str],
    expected: tuple[Parameter, ...],
    what: str,
) -> tuple[str, ...]:
    refs = {
        i: reader.ref(node, f"{prop_prefix}{i}", required=False)
        for i in range(1, MAX_ARGUMENTS + 1)
    }
    given = sorted(i for i, ref in refs.items() if ref is not None)
    if given != list(range(1, len(given) + 1)):
        gap = next(i for i in range(1, MAX_ARGUMENTS + 1) if i not in given)
        raise reader.fail(f"argument {gap} is missing ({prop_prefix}{gap})", node)
    args: list[str] = []
    for i in given:
        ref = str(refs[i])
        if ref not in param_names:
            raise reader.fail(f"argument {i} is not a parameter of the action", node)
        args.append(param_names[ref])
    if len(args) != len(expected):
        raise reader.fail(f"{what} takes {len(expected)} arguments, got {len(args)}", node)
    for i, (arg, formal) in enumerate(zip(args, expected, strict=True), 1):
        actual = action_params[arg].type
        if actual.iri != formal.type.iri:
            raise reader.fail(
                f"argument {i} of {what} is ?{arg} of type {actual.name}, "
                f"expected {formal.type.name}",
                node,
            )
    return tuple(args)


def _read_action(
    reader: _Reader,
    node: URIRef,
    predicates: dict[str, tuple[URIRef, Predicate]],
    functions: dict[str, tuple[URIRef, Function]],
) -> tuple[Action, dict[str, set[str]]]:
    """One action, and for each statement that is restricted, the domains it is limited to."""
    name = reader.req_text(node, "hasAction_Name")
    params = reader.parameters(node, "hasAction_Parameter")
    by_name = {p.name: p for p in params}
    param_names = {
        str(p): str(reader.text(p, "hasParameter_Name"))
        for p in reader.refs(node, "hasAction_Parameter")
    }
    only_in: dict[str, set[str]] = {}

    def term(t: URIRef) -> FunctionTerm:
        fn_ref = reader.ref(t, "hasFunctionTerm_Function")
        if fn_ref is None or str(fn_ref) not in functions:
            raise reader.fail("hasFunctionTerm_Function does not name a soap:Function", t)
        fn = functions[str(fn_ref)][1]
        args = _arguments(
            reader, t, "hasFunctionTerm_Argument", by_name, param_names, fn.parameters, fn.name
        )
        return FunctionTerm(fn.name, args)

    def statement(s: URIRef, role: str) -> PredicateLiteral | NumericCondition | NumericEffect:
        if reader.is_a(s, "Literal"):
            pred_ref = reader.ref(s, "hasLiteral_Predicate")
            if pred_ref is None or str(pred_ref) not in predicates:
                raise reader.fail("hasLiteral_Predicate does not name a soap:Predicate", s)
            pred = predicates[str(pred_ref)][1]
            args = _arguments(
                reader,
                s,
                "hasLiteral_Argument",
                by_name,
                param_names,
                pred.parameters,
                pred.name,
            )
            positive_text = reader.text(s, "hasLiteral_Positive", required=False)
            if positive_text not in (None, "true", "false", "1", "0"):
                raise reader.fail(
                    f"hasLiteral_Positive must be true or false, got {positive_text!r}", s
                )
            return PredicateLiteral(pred.name, args, positive_text not in ("false", "0"))
        if reader.is_a(s, "NumericCondition") and role == "precondition":
            comparator = reader.text(s, "hasNumericCondition_Comparator")
            if comparator not in COMPARATORS:
                raise reader.fail(
                    f"comparator must be one of {' '.join(COMPARATORS)}, got {comparator!r}", s
                )
            left_ref = reader.req_ref(s, "hasNumericCondition_Left")
            right_term = reader.ref(s, "hasNumericCondition_RightTerm", required=False)
            right_value = reader.number(s, "hasNumericCondition_RightValue")
            if (right_term is None) == (right_value is None):
                raise reader.fail("give exactly one of RightTerm and RightValue", s)
            right = term(right_term) if right_term is not None else float(right_value or 0.0)
            return NumericCondition(comparator, term(left_ref), right)
        if reader.is_a(s, "NumericEffect") and role == "effect":
            operator = reader.text(s, "hasNumericEffect_Operator")
            if operator not in OPERATORS:
                raise reader.fail(
                    f"operator must be one of {', '.join(OPERATORS)}, got {operator!r}", s
                )
            target_ref = reader.req_ref(s, "hasNumericEffect_Target")
            value_term = reader.ref(s, "hasNumericEffect_ValueTerm", required=False)
            value_number = reader.number(s, "hasNumericEffect_Value")
            if (value_term is None) == (value_number is None):
                raise reader.fail("give exactly one of ValueTerm and Value", s)
            value = term(value_term) if value_term is not None else float(value_number or 0.0)
            return NumericEffect(operator, term(target_ref), value)
        kinds = (
            "Literal or NumericCondition" if role == "precondition" else "Literal or NumericEffect"
        )
        raise reader.fail(f"a {role} must be a soap:{kinds}", s)

    def statements(
        prop: str, role: str
    ) -> list[PredicateLiteral | NumericCondition | NumericEffect]:
        out = []
        for s in reader.refs(node, prop):
            out.append(statement(s, role))
            domains = {str(d) for d in reader.refs(s, "hasStatement_OnlyIn")}
            if domains:
                only_in[f"{role}:{len(out) - 1}"] = domains
        return out

    pre = statements("hasAction_Precondition", "precondition")
    eff = statements("hasAction_Effect", "effect")
    action = Action(
        name,
        params,
        tuple(p for p in pre if not isinstance(p, NumericEffect)),
        tuple(e for e in eff if not isinstance(e, NumericCondition)),
        reader.comment(node),
        local(node),
    )
    return action, only_in


def _restrict(action: Action, only_in: dict[str, set[str]], domain_iri: str) -> Action:
    """The action as one domain sees it: without the statements limited to other domains."""
    pre = tuple(
        p
        for i, p in enumerate(action.preconditions)
        if domain_iri in only_in.get(f"precondition:{i}", {domain_iri})
    )
    eff = tuple(
        e
        for i, e in enumerate(action.effects)
        if domain_iri in only_in.get(f"effect:{i}", {domain_iri})
    )
    return Action(action.name, action.parameters, pre, eff, action.description, action.ident)


def _used(action_list: Iterable[Action]) -> tuple[set[str], set[str]]:
    preds: set[str] = set()
    fns: set[str] = set()

    def term_fns(t: FunctionTerm | float) -> None:
        if isinstance(t, FunctionTerm):
            fns.add(t.function)

    for a in action_list:
        for s in (*a.preconditions, *a.effects):
            if isinstance(s, PredicateLiteral):
                preds.add(s.predicate)
            elif isinstance(s, NumericCondition):
                term_fns(s.left)
                term_fns(s.right)
            else:
                term_fns(s.target)
                term_fns(s.value)
    return preds, fns


def _check_parameter_names(
    reader: _Reader,
    node: URIRef,
    actions: list[Action],
    predicates: tuple[Predicate, ...],
    functions: tuple[Function, ...],
) -> None:
    """One type per parameter name within a domain (PDDL writers rename clashing ones)."""
    seen: dict[str, tuple[str, str]] = {}
    owners = [(a.name, a.parameters) for a in actions]
    owners += [(p.name, p.parameters) for p in predicates]
    owners += [(f.name, f.parameters) for f in functions]
    for owner, params in owners:
        for p in params:
            first = seen.setdefault(p.name, (p.type.name, owner))
            if first[0] != p.type.name:
                raise reader.fail(
                    f"parameter ?{p.name} is a {p.type.name} in {owner} but a {first[0]} in "
                    f"{first[1]}; give parameters of different types different names",
                    node,
                )


def parse_soap(graph: Graph, *, source: str = "soap.owl") -> Soap:
    """The SOAP domains, predicates and functions of an RDF graph."""
    reader = _Reader(graph, source)
    predicates = reader.predicates()
    functions = reader.functions()
    actions: dict[str, tuple[Action, dict[str, set[str]]]] = {}
    for node in reader.of_class("Action"):
        actions[str(node)] = _read_action(reader, node, predicates, functions)
    domains: list[Domain] = []
    for node in reader.of_class("Domain"):
        variant = reader.req_text(node, "hasDomain_Variant")
        if variant not in VARIANTS:
            raise reader.fail(
                f"hasDomain_Variant must be one of {', '.join(VARIANTS)}, got {variant!r}", node
            )
        members = []
        for a_ref in reader.refs(node, "hasDomain_Action"):
            if str(a_ref) not in actions:
                raise reader.fail(f"hasDomain_Action {local(a_ref)} is not a soap:Action", node)
            action, only_in = actions[str(a_ref)]
            members.append(_restrict(action, only_in, str(node)))
        if not members:
            raise reader.fail("the domain has no actions", node)
        names = [a.name for a in members]
        for n in names:
            if names.count(n) > 1:
                raise reader.fail(f"two actions of the domain are named {n!r}", node)
        members.sort(key=lambda a: _ACTION_ORDER.get(a.name, len(_ACTION_ORDER)))
        used_preds, used_fns = _used(members)
        preds = tuple(
            p
            for _, p in sorted(predicates.values(), key=lambda x: x[1].name)
            if p.name in used_preds
        )
        fns = tuple(
            f for _, f in sorted(functions.values(), key=lambda x: x[1].name) if f.name in used_fns
        )
        if variant != "numeric" and fns:
            raise reader.fail(
                f"a {variant} domain cannot use numeric functions ({', '.join(sorted(used_fns))})",
                node,
            )
        _check_parameter_names(reader, node, members, preds, fns)
        types: dict[str, PlanningType] = {}
        signatures = [a.parameters for a in members]
        signatures += [p.parameters for p in preds] + [f.parameters for f in fns]
        for signature in signatures:
            for param in signature:
                types.setdefault(param.type.name, param.type)
        domains.append(
            Domain(
                name=str(reader.text(node, "hasDomain_Name")),
                variant=variant,
                actions=tuple(members),
                predicates=preds,
                functions=fns,
                types=tuple(sorted(types.values(), key=lambda t: t.name)),
                description=reader.comment(node),
            )
        )
    if not domains:
        raise OntologyError("no soap:Domain individual in the file", path=source)
    variants = [d.variant for d in domains]
    for v in variants:
        if variants.count(v) > 1:
            raise OntologyError(f"two domains of variant {v!r}", path=source)
    return Soap(
        domains=tuple(domains),
        predicates=tuple(p for _, p in predicates.values()),
        functions=tuple(f for _, f in functions.values()),
        source=source,
    )


# The order in which a robot meets the actions while building a kit (for readable domains).
_ACTION_ORDER = {
    name: i
    for i, name in enumerate(
        (
            "take-kit-tray",
            "place-kit-tray",
            "create-kit",
            "attach-end-effector",
            "detach-end-effector",
            "look-for-part",
            "take-part",
            "place-part",
            "take-kit",
            "place-kit",
        )
    )
}

_CACHE: dict[str, Soap] = {}


def load_soap(path: str | Path | None = None) -> Soap:
    """Read a SOAP ontology file (default: the packaged ``soap.owl``)."""
    file = Path(path) if path is not None else SOAP_PATH
    key = str(file.resolve())
    if key not in _CACHE:
        if not file.is_file():
            raise OntologyError("no such file", path=file)
        _CACHE[key] = parse_soap(parse_graph(file), source=str(file))
    return _CACHE[key]


def parse_soap_text(text: str, *, source: str = "soap.owl") -> Soap:
    """Read SOAP from the text of an RDF/XML file."""
    return parse_soap(parse_graph(source, data=text), source=source)
