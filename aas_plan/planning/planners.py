"""Classical planning (Stage I): embedded pyperplan A* + LM-cut, or any installed UP engine.

Every plan is checked by UP's sequential plan validator before it is returned.
"""

from __future__ import annotations

import os
import tempfile
import time
from typing import Any

from aas_plan.bddl.model import Scene
from aas_plan.bddl.parser import load_bddl
from aas_plan.domain.facts import Problem, scene_problem
from aas_plan.domain.pddl import domain_text, problem_text
from aas_plan.domain.up import up_problem
from aas_plan.errors import AASError
from aas_plan.planning.diagnose import blocked_goals
from aas_plan.planning.result import NoPlan, Plan, Validation
from aas_plan.planning.steps import steps_of
from aas_plan.schema.libero import LIBERO_SCHEMA
from aas_plan.schema.model import Schema

#: Seconds a search may take before it gives up with a `NoPlan`.
DEFAULT_TIME_LIMIT = 30.0


class PlannerError(AASError, ValueError):
    """The planner asked for is unknown or not installed."""


class _OutOfTime(Exception):
    pass


def search_pyperplan(domain: str, problem: str, deadline: float) -> list[tuple[str, ...]] | None:
    """Optimal plan via pyperplan's Python API: A* with the admissible LM-cut heuristic."""
    from pyperplan import grounding
    from pyperplan.heuristics.lm_cut import LmCutHeuristic
    from pyperplan.pddl.parser import Parser
    from pyperplan.search.a_star import astar_search

    parser = Parser(None)
    parser.domInput = domain
    parsed_domain = parser.parse_domain(read_from_file=False)
    parser.probInput = problem
    task = grounding.ground(parser.parse_problem(parsed_domain, read_from_file=False))
    task.operators.sort(key=lambda op: op.name)  # grounding order follows set order: fix it

    class Timed(LmCutHeuristic):  # type: ignore[misc]
        def __call__(self, node: Any) -> Any:
            if time.monotonic() > deadline:
                raise _OutOfTime
            return super().__call__(node)

    solution = astar_search(task, Timed(task))
    if solution is None:
        return None
    return [tuple(op.name.strip("()").split()) for op in solution]


def _up_engine(engine: str, up: Any, time_limit: float) -> list[tuple[str, ...]] | None:
    from unified_planning.engines import PlanGenerationResultStatus as Status
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    try:
        planner = OneshotPlanner(name=engine)
    except Exception:  # UP raises its own error types for unknown engines
        factory = get_environment().factory
        known = [e for e in factory.engines if factory.engine(e).is_oneshot_planner()]
        raise PlannerError(f"UP engine {engine!r} is not installed; installed: {known}") from None
    # A real (temporary) file: some engines hand it to a subprocess; nothing is left behind.
    with planner, tempfile.TemporaryFile("w+") as log:
        try:
            result = planner.solve(up, timeout=time_limit, output_stream=log)
        except Exception as err:
            raise PlannerError(f"UP engine {engine!r} failed: {err}") from err
    if result.status == Status.TIMEOUT:
        raise _OutOfTime
    if result.plan is None:
        return None
    return [(a.action.name, *(str(p) for p in a.actual_parameters)) for a in result.plan.actions]


def validate(up: Any, ground_steps: list[tuple[str, ...]]) -> Validation:
    """Check a ground plan on the UP problem with UP's sequential plan validator."""
    from unified_planning.plans import ActionInstance, SequentialPlan
    from unified_planning.shortcuts import PlanValidator

    plan = SequentialPlan(
        [ActionInstance(up.action(s[0]), [up.object(a) for a in s[1:]]) for s in ground_steps]
    )
    with PlanValidator(name="sequential_plan_validator") as validator:
        result = validator.validate(up, plan)
    reason = None if result.status.name == "VALID" else str(result.reason or result.status.name)
    return Validation(valid=reason is None, engine="up:sequential_plan_validator", reason=reason)


def plan(
    source: Scene | Problem | str | os.PathLike[str],
    planner: str = "pyperplan",
    *,
    time_limit: float = DEFAULT_TIME_LIMIT,
    schema: Schema = LIBERO_SCHEMA,
) -> Plan | NoPlan:
    """Plan a scene's goal (or a `Problem`'s, e.g. one built from facts observed on a live sim
    with `Problem.at_state`) as atomic steps with ``"pyperplan"`` (optimal), ``"htn"`` (the HTN
    decomposer; `aas_plan.decompose` gives its tree) or ``"up:<engine>"``.

    Returns a `Plan` validated by UP, or a `NoPlan` naming the blocked goal atoms (or the time
    limit). An unknown or missing planner raises `PlannerError`. ``source`` may be a BDDL file's
    path.
    """
    if isinstance(source, (str, os.PathLike)):
        source = load_bddl(source)
    if planner not in ("pyperplan", "htn") and not planner.startswith("up:"):
        raise PlannerError(f"unknown planner {planner!r}: use 'pyperplan', 'htn' or 'up:<engine>'")
    if planner == "htn":  # one HTN path: the plan is the decomposition tree's
        from aas_plan.htn.tree import decompose

        tree = decompose(source)
        return tree if isinstance(tree, NoPlan) else tree.plan
    if isinstance(source, Problem):
        problem, task = source, source.task
    else:
        task = source.task_name
        try:
            problem = scene_problem(source)
        except ValueError as err:  # a goal with or/not, or a category the catalog lacks
            return NoPlan(task=task, planner=planner, reason=str(err))
    blocked = blocked_goals(problem)
    if blocked:
        return NoPlan(task=task, planner=planner, reason="goal out of reach", blocked=tuple(blocked))
    up = up_problem(schema, problem)
    try:
        if planner == "pyperplan":
            deadline = time.monotonic() + time_limit
            ground = search_pyperplan(domain_text(schema), problem_text(problem, schema.name), deadline)
        else:
            ground = _up_engine(planner.removeprefix("up:"), up, time_limit)
    except _OutOfTime:
        return NoPlan(task=task, planner=planner, reason=f"no plan found within {time_limit:g} s")
    if ground is None:
        reason = "no sequence of atomic actions reaches the goal (search space exhausted)"
        return NoPlan(task=task, planner=planner, reason=reason)
    return Plan(
        task=task,
        language=problem.language,
        planner=planner,
        steps=steps_of(schema, problem, ground),
        validation=validate(up, ground),
    )
