"""unified-planning views of the schema and a scene: a `Problem` built directly (not via text)."""

from __future__ import annotations

from typing import Any

from aas_plan.domain.facts import Problem
from aas_plan.schema.model import Lit, Schema


def _quiet() -> None:
    """UP prints engine credits on first use; a library must not."""
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None


def up_problem(schema: Schema, problem: Problem) -> Any:
    """A ``unified_planning.model.Problem`` equal to what UP's PDDLReader reads from our PDDL."""
    from unified_planning.model import Fluent, InstantaneousAction, Object
    from unified_planning.model import Problem as UPProblem
    from unified_planning.shortcuts import And, BoolType, Not, UserType

    _quiet()
    types: dict[str, Any] = {}
    for name, parent in schema.types.items():  # parents are declared before children
        types[name] = UserType(name, types[parent] if parent else None)
    fluents = {
        p.name: Fluent(p.name, BoolType(), **{q.name.lstrip("?"): types[q.type] for q in p.params})
        for p in schema.predicates
    }
    up = UPProblem(problem.name)
    for fluent in fluents.values():
        up.add_fluent(fluent, default_initial_value=False)
    for op in schema.operators:
        action = InstantaneousAction(op.name, **{p.name.lstrip("?"): types[p.type] for p in op.params})

        def term(lit: Lit, action: InstantaneousAction = action) -> Any:
            return fluents[lit.predicate](*(action.parameter(a.lstrip("?")) for a in lit.args))

        # One conjunction, as UP's PDDLReader builds it, so that the two problems compare equal.
        action.add_precondition(And(*(term(x) if x.positive else Not(term(x)) for x in op.pre)))
        for lit in op.add:
            action.add_effect(term(lit), True)
        for lit in op.delete:
            action.add_effect(term(lit), False)
        up.add_action(action)
    objects = {name: Object(name, types[typ]) for name, typ in problem.objects.items()}
    up.add_objects(objects.values())
    for fact in sorted(problem.init):
        up.set_initial_value(fluents[fact[0]](*(objects[a] for a in fact[1:])), True)
    up.add_goal(And(*(fluents[f[0]](*(objects[a] for a in f[1:])) for f in problem.goal)))
    return up
