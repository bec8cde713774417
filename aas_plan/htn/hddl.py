"""HDDL text from the same schema and methods: a hierarchical domain and a task-network problem,
built from the PDDL writer's parts (`aas_plan.domain.pddl`)."""

from __future__ import annotations

from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import Problem, scene_problem
from aas_plan.domain.pddl import (
    actions_lines,
    init_lines,
    objects_lines,
    pddl_fact,
    pddl_lit,
    pddl_params,
    predicates_lines,
    types_lines,
)
from aas_plan.htn.decompose import decompose_problem, goal_calls
from aas_plan.schema.domain import Domain
from aas_plan.schema.htn import Call, HTNDomain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN


def _call(call: Call) -> str:
    return pddl_fact((call.name, *call.args))


def _ordered(calls: list[str], indent: str) -> str:
    if not calls:
        return "()"
    body = "".join(f"{indent}  (t{i} {c})\n" for i, c in enumerate(calls))
    return f"(and\n{body}{indent})"


def hddl_domain_text(domain: HTNDomain) -> str:
    """The HTN domain: the schema's types, predicates and actions plus tasks and methods."""
    schema = domain.schema
    lines = [
        f"; Generated from aas_plan's {schema.name} schema and HTN methods — do not edit;",
        "; regenerate with `aas-plan domain --hddl -o domains/libero.hddl` (a test checks it).",
        f"(define (domain {domain.name})",
        "  (:requirements :typing :hierarchy)",
        *types_lines(schema),
        *predicates_lines(schema),
    ]
    for task in domain.tasks:
        lines.append(f"  (:task {task.name} :parameters ({pddl_params(task.params)}))")
    for method in domain.methods:
        pre = [pddl_lit(x) for x in method.pre]
        lines += [
            f"  (:method {method.name}",
            f"    :parameters ({pddl_params(method.params)})",
            f"    :task {_call(method.task)}",
            *([f"    :precondition (and {' '.join(pre)})"] if pre else []),
            f"    :ordered-subtasks {_ordered([_call(c) for c in method.subtasks], '    ')}",
            "  )",
        ]
    lines += [*actions_lines(schema), ")", ""]
    return "\n".join(lines)


def hddl_problem_text(domain: HTNDomain, problem: Problem) -> str:
    """The scene as an HDDL problem whose initial task network is the goal tasks, in the order
    the decomposer found to keep every goal achieved (the file's order when none works)."""
    calls = goal_calls(domain, problem)
    roots = decompose_problem(domain, problem)
    if roots is not None:
        calls = [(n.name, n.args) for n in roots]
    network = [pddl_fact((name, *args)) for name, args in calls]
    lines = [
        f"(define (problem {problem.name})",
        f"  (:domain {domain.name})",
        *objects_lines(problem.objects),
        f"  (:htn :parameters () :ordered-subtasks {_ordered(network, '  ')})",
        *init_lines(problem.init),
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
