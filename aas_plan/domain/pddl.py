"""PDDL text: the domain generated from the schema, the problem from a grounded scene. The parts
(types, predicates, actions, objects, literals) are public so that HDDL is built from the same."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from aas_plan.domain.facts import Problem
from aas_plan.domain.literals import Fact
from aas_plan.schema.model import Lit, Param, Schema


def pddl_params(params: tuple[Param, ...]) -> str:
    """``?o - movable ?l - thing``."""
    return " ".join(f"{p.name} - {p.type}" for p in params)


def pddl_lit(lit: Lit) -> str:
    """``(in ?o ?c)`` or ``(not (grasped ?o))``."""
    atom = f"({' '.join((lit.predicate, *lit.args))})"
    return atom if lit.positive else f"(not {atom})"


def pddl_fact(fact: Fact) -> str:
    """``(on bowl_1 plate_1)``."""
    return f"({' '.join(fact)})"


def pddl_and(items: list[str], indent: str) -> str:
    """``(and …)`` over ``items``, one a line under ``indent``; ``()`` for none."""
    if not items:
        return "()"
    return "(and\n" + "".join(f"{indent}  {x}\n" for x in items) + f"{indent})"


def types_lines(schema: Schema) -> list[str]:
    """The ``(:types …)`` block, children grouped under each parent."""
    types: dict[str, list[str]] = {}
    for typ, parent in schema.types.items():
        types.setdefault(parent or "object", []).append(typ)
    return [
        "  (:types",
        *(f"    {' '.join(children)} - {parent}" for parent, children in types.items()),
        "  )",
    ]


def predicates_lines(schema: Schema) -> list[str]:
    """The ``(:predicates …)`` block."""
    return [
        "  (:predicates",
        *(f"    ({' '.join((p.name, pddl_params(p.params))).strip()})" for p in schema.predicates),
        "  )",
    ]


def actions_lines(schema: Schema) -> list[str]:
    """One ``(:action …)`` block per operator: its preconditions, and its add and delete lists."""
    lines = []
    for op in schema.operators:
        effects = [pddl_lit(x) for x in op.add] + [
            pddl_lit(x.model_copy(update={"positive": False})) for x in op.delete
        ]
        lines += [
            f"  (:action {op.name}",
            f"    :parameters ({pddl_params(op.params)})",
            f"    :precondition {pddl_and([pddl_lit(x) for x in op.pre], '    ')}",
            f"    :effect {pddl_and(effects, '    ')}",
            "  )",
        ]
    return lines


def objects_lines(objects: Mapping[str, str]) -> list[str]:
    """The ``(:objects …)`` block, names grouped by type."""
    by_type: dict[str, list[str]] = {}
    for name, typ in objects.items():
        by_type.setdefault(typ, []).append(name)
    return ["  (:objects", *(f"    {' '.join(names)} - {typ}" for typ, names in by_type.items()), "  )"]


def init_lines(facts: Iterable[Fact]) -> list[str]:
    """The ``(:init …)`` block, facts sorted."""
    return ["  (:init", *(f"    {pddl_fact(f)}" for f in sorted(facts)), "  )"]


def domain_text(schema: Schema) -> str:
    """The schema as a typed STRIPS PDDL domain (positive preconditions only)."""
    lines = [
        f"; Generated from aas_plan's {schema.name} schema — do not edit; regenerate with",
        "; `aas-plan domain -o domains/libero.pddl` (a test fails when it drifts from the schema).",
        f"(define (domain {schema.name})",
        "  (:requirements :strips :typing)",
        *types_lines(schema),
        *predicates_lines(schema),
        *actions_lines(schema),
        ")",
        "",
    ]
    return "\n".join(lines)


def problem_text(problem: Problem, domain: str) -> str:
    """A grounded scene as a PDDL problem of ``domain``."""
    lines = [
        f"(define (problem {problem.name})",
        f"  (:domain {domain})",
        *objects_lines(problem.objects),
        *init_lines(problem.init),
        f"  (:goal {pddl_and([pddl_fact(f) for f in problem.goal], '  ')})",
        ")",
        "",
    ]
    return "\n".join(lines)
