"""UP's sequential plan validator on a ground plan: every plan this package returns is checked
so, whichever planner made it."""

from __future__ import annotations

from typing import Any

from aas_plan.domain.facts import Problem
from aas_plan.domain.up import up_problem
from aas_plan.planning.memo import Memo, pddl_key
from aas_plan.planning.result import Validation
from aas_plan.schema.model import Schema

#: UP's verdicts by the problem's PDDL and the plan: the same plan on the same problem (the HTN
#: plan equal to the optimal one, another file of one task) is not simulated again.
_CHECKED: Memo[tuple[str, str, tuple[tuple[str, ...], ...]], Validation] = Memo(1024)


def check_plan(up: Any, ground_steps: list[tuple[str, ...]]) -> Validation:
    """Check a ground plan on the UP problem with UP's sequential plan validator."""
    from unified_planning.plans import ActionInstance, SequentialPlan
    from unified_planning.shortcuts import PlanValidator

    plan = SequentialPlan(
        [ActionInstance(up.action(s[0]), [up.object(a) for a in s[1:]]) for s in ground_steps]
    )
    with PlanValidator(name="sequential_plan_validator") as validator:
        # the problem's kind (typed STRIPS, built by `to_up`) is one the validator supports:
        # UP's check of that would recompute the kind, half the validation's time
        validator.skip_checks = True
        result = validator.validate(up, plan)
    reason = None if result.status.name == "VALID" else str(result.reason or result.status.name)
    return Validation(valid=reason is None, engine="up:sequential_plan_validator", reason=reason)


def check_problem_plan(schema: Schema, problem: Problem, ground_steps: list[tuple[str, ...]]) -> Validation:
    """`check_plan` on the UP view of ``problem``, answered from `_CHECKED` when this plan was
    checked on the same problem before."""
    key = (*pddl_key(schema, problem), tuple(ground_steps))
    return _CHECKED.get(key, lambda: check_plan(up_problem(schema, problem), ground_steps))
