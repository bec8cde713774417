"""HDDL text from the same schema and methods: a hierarchical domain and a task-network problem."""

from __future__ import annotations

from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import Problem, scene_problem
from aas_plan.domain.pddl import domain_text
from aas_plan.htn.decompose import decompose_problem, goal_calls
from aas_plan.schema.domain import Domain
from aas_plan.schema.htn import Call, HTNDomain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN
from aas_plan.schema.model import Lit, Param


def _params(params: tuple[Param, ...]) -> str:
    return " ".join(f"{p.name} - {p.type}" for p in params)


def _lit(lit: Lit) -> str:
    atom = f"({' '.join((lit.predicate, *lit.args))})"
    return atom if lit.positive else f"(not {atom})"


def _call(call: Call) -> str:
    return f"({' '.join((call.name, *call.args))})"


def _ordered(calls: list[str], indent: str) -> str:
    if not calls:
        return "()"
    body = "".join(f"{indent}  (t{i} {c})\n" for i, c in enumerate(calls))
    return f"(and\n{body}{indent})"


def hddl_domain_text(domain: HTNDomain) -> str:
    """The HTN domain: the schema's types, predicates and actions plus tasks and methods."""
    flat = domain_text(domain.schema).splitlines()
    head_end = flat.index("  (:action " + domain.schema.operators[0].name)
    head = [line for line in flat[:head_end] if not line.startswith(";")]
    head[0] = f"(define (domain {domain.name})"
    head[1] = "  (:requirements :typing :hierarchy)"
    lines = [
        f"; Generated from aas_plan's {domain.schema.name} schema and HTN methods — do not edit;",
        "; regenerate with `aas-plan domain --hddl -o domains/libero.hddl` (a test checks it).",
        *head,
    ]
    for task in domain.tasks:
        lines.append(f"  (:task {task.name} :parameters ({_params(task.params)}))")
    for method in domain.methods:
        pre = [_lit(x) for x in method.pre]
        lines += [
            f"  (:method {method.name}",
            f"    :parameters ({_params(method.params)})",
            f"    :task {_call(method.task)}",
            *([f"    :precondition (and {' '.join(pre)})"] if pre else []),
            f"    :ordered-subtasks {_ordered([_call(c) for c in method.subtasks], '    ')}",
            "  )",
        ]
    lines += flat[head_end:]
    return "\n".join(lines)


def hddl_problem_text(domain: HTNDomain, problem: Problem) -> str:
    """The scene as an HDDL problem whose initial task network is the goal tasks, in the order
    the decomposer found to keep every goal achieved (the file's order when none works)."""
    calls = goal_calls(domain, problem)
    roots = decompose_problem(domain, problem)
    if roots is not None:
        calls = [(n.name, n.args) for n in roots]
    by_type: dict[str, list[str]] = {}
    for name, typ in problem.objects.items():
        by_type.setdefault(typ, []).append(name)
    network = [f"({' '.join((name, *args))})" for name, args in calls]
    lines = [
        f"(define (problem {problem.name})",
        f"  (:domain {domain.name})",
        "  (:objects",
        *(f"    {' '.join(names)} - {typ}" for typ, names in by_type.items()),
        "  )",
        f"  (:htn :parameters () :ordered-subtasks {_ordered(network, '  ')})",
        "  (:init",
        *(f"    ({' '.join(f)})" for f in sorted(problem.init)),
        "  )",
        ")",
        "",
    ]
    return "\n".join(lines)


def to_hddl(scene: Scene, domain: Domain = LIBERO_DOMAIN) -> tuple[str, str]:
    """``(domain_text, problem_text)`` in HDDL, from the domain's schema and HTN methods."""
    if domain.htn is None:
        raise ValueError(f"the {domain.name} domain has no HTN methods to write as HDDL")
    problem = scene_problem(scene, domain=domain)
    return hddl_domain_text(domain.htn), hddl_problem_text(domain.htn, problem)
