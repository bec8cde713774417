"""Stage I: a validated plan of atomic steps for a scene's goal (pyperplan or any UP engine)."""

from aas_plan.planning.planners import DEFAULT_TIME_LIMIT, PlannerError, plan, validate
from aas_plan.planning.result import NoPlan, Plan, Step, Validation

__all__ = ["DEFAULT_TIME_LIMIT", "NoPlan", "Plan", "PlannerError", "Step", "Validation", "plan", "validate"]
