"""The symbolic states a plan passes through, from UP's sequential simulator (the validator's
own semantics), to compare step by step with states read off a demonstration."""

from __future__ import annotations

from collections.abc import Iterable

from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import scene_problem
from aas_plan.domain.literals import Fact
from aas_plan.domain.up import up_problem
from aas_plan.planning.result import Plan
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN


def plan_states(
    scene: Scene, plan: Plan, facts: Iterable[Fact], domain: Domain = LIBERO_DOMAIN
) -> list[frozenset[Fact]]:
    """Which of ``facts`` hold before the first step and after each step (K + 1 states)."""
    from unified_planning.plans import ActionInstance
    from unified_planning.shortcuts import SequentialSimulator

    problem = up_problem(domain.schema, scene_problem(scene, domain=domain))
    wanted = sorted(set(facts))
    expressions = [problem.fluent(f[0])(*(problem.object(a) for a in f[1:])) for f in wanted]
    out = []
    with SequentialSimulator(problem=problem) as simulator:
        state = simulator.get_initial_state()

        def holding() -> frozenset[Fact]:
            return frozenset(
                f
                for f, e in zip(wanted, expressions, strict=True)
                if state.get_value(e).bool_constant_value()
            )

        out.append(holding())
        for step in plan.steps:
            action = ActionInstance(problem.action(step.op), [problem.object(a) for a in step.ground])
            next_state = simulator.apply(state, action)
            if next_state is None:
                raise ValueError(f"step {step} is not applicable in the plan's state")
            state = next_state
            out.append(holding())
    return out
