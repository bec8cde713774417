"""PDDL text: the domain generated from the schema, the problem from a grounded scene."""

from __future__ import annotations

from aas_plan.domain.facts import Problem
from aas_plan.domain.literals import Fact
from aas_plan.schema.model import Lit, Param, Schema


def _params(params: tuple[Param, ...]) -> str:
    return " ".join(f"{p.name} - {p.type}" for p in params)


def _lit(lit: Lit) -> str:
    atom = f"({' '.join((lit.predicate, *lit.args))})"
    return atom if lit.positive else f"(not {atom})"


def _conj(lits: list[str], indent: str) -> str:
    if not lits:
        return "()"
    return "(and\n" + "".join(f"{indent}  {x}\n" for x in lits) + f"{indent})"


def domain_text(schema: Schema) -> str:
    """The schema as a typed STRIPS PDDL domain (positive preconditions only)."""
    types: dict[str, list[str]] = {}
    for typ, parent in schema.types.items():
        types.setdefault(parent or "object", []).append(typ)
    lines = [
        f"; Generated from aas_plan's {schema.name} schema — do not edit; regenerate with",
        "; `aas-plan domain -o domains/libero.pddl` (a test fails when it drifts from the schema).",
        f"(define (domain {schema.name})",
        "  (:requirements :strips :typing)",
        "  (:types",
        *(f"    {' '.join(children)} - {parent}" for parent, children in types.items()),
        "  )",
        "  (:predicates",
        *(f"    ({' '.join((p.name, _params(p.params))).strip()})" for p in schema.predicates),
        "  )",
    ]
    for op in schema.operators:
        effects = [_lit(x) for x in op.add] + [
            _lit(x.model_copy(update={"positive": False})) for x in op.delete
        ]
        lines += [
            f"  (:action {op.name}",
            f"    :parameters ({_params(op.params)})",
            f"    :precondition {_conj([_lit(x) for x in op.pre], '    ')}",
            f"    :effect {_conj(effects, '    ')}",
            "  )",
        ]
    lines += [")", ""]
    return "\n".join(lines)


def _fact(fact: Fact) -> str:
    return f"({' '.join(fact)})"


def problem_text(problem: Problem, domain: str) -> str:
    """A grounded scene as a PDDL problem of ``domain``."""
    by_type: dict[str, list[str]] = {}
    for name, typ in problem.objects.items():
        by_type.setdefault(typ, []).append(name)
    lines = [
        f"(define (problem {problem.name})",
        f"  (:domain {domain})",
        "  (:objects",
        *(f"    {' '.join(names)} - {typ}" for typ, names in by_type.items()),
        "  )",
        "  (:init",
        *(f"    {_fact(f)}" for f in sorted(problem.init)),
        "  )",
        f"  (:goal {_conj([_fact(f) for f in problem.goal], '  ')})",
        ")",
        "",
    ]
    return "\n".join(lines)
