"""UP's sequential plan validator on a ground plan: every plan this package returns is checked
so, whichever planner made it."""

from __future__ import annotations

from typing import Any

from aas_plan.planning.result import Validation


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
