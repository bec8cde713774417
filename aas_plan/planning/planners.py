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
from aas_plan.domain.facts import Problem
from aas_plan.domain.pddl import problem_text
from aas_plan.domain.up import up_problem
from aas_plan.errors import AASError
from aas_plan.planning.diagnose import reachable_problem
from aas_plan.planning.memo import Memo, pddl_key
from aas_plan.planning.result import NoPlan, Plan
from aas_plan.planning.steps import steps_of
from aas_plan.planning.tree import decompose
from aas_plan.planning.validation import check_problem_plan
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN

#: Seconds a search may take before it gives up with a `NoPlan`.
DEFAULT_TIME_LIMIT = 30.0

#: pyperplan's answers by the problem's PDDL (`pddl_key`). A search cut short by its time limit
#: raises, so it is not kept.
_SOLVED: Memo[tuple[str, str], tuple[tuple[str, ...], ...] | None] = Memo(1024)


class PlannerError(AASError, ValueError):
    """The planner asked for is unknown or not installed."""


class _OutOfTime(Exception):
    pass


def search_pyperplan(domain: str, problem: str, deadline: float) -> list[tuple[str, ...]] | None:
    """Optimal plan via pyperplan's public API (its file parser, grounding, A* with the
    admissible LM-cut heuristic); the PDDL goes through a temporary folder, removed after."""
    from pyperplan import grounding
    from pyperplan.heuristics.lm_cut import LmCutHeuristic
    from pyperplan.pddl.parser import Parser
    from pyperplan.search.a_star import astar_search

    with tempfile.TemporaryDirectory(prefix="aas-plan-") as folder:
        files = (os.path.join(folder, "domain.pddl"), os.path.join(folder, "problem.pddl"))
        for path, text in zip(files, (domain, problem), strict=True):
            with open(path, "w", encoding="utf-8") as out:
                out.write(text)
        parser = Parser(*files)
        parsed = parser.parse_problem(parser.parse_domain())
    task = grounding.ground(parsed)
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


def _frozen(ground: list[tuple[str, ...]] | None) -> tuple[tuple[str, ...], ...] | None:
    return None if ground is None else tuple(ground)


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


def plan(
    source: Scene | Problem | str | os.PathLike[str],
    planner: str = "pyperplan",
    *,
    time_limit: float = DEFAULT_TIME_LIMIT,
    domain: Domain = LIBERO_DOMAIN,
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
        tree = decompose(source, domain)
        return tree if isinstance(tree, NoPlan) else tree.plan
    schema = domain.schema
    problem = reachable_problem(source, planner, domain)
    if isinstance(problem, NoPlan):
        return problem
    task = problem.task
    try:
        if planner == "pyperplan":
            key = pddl_key(schema, problem)
            text, deadline = problem_text(problem, schema.name), time.monotonic() + time_limit
            found = _SOLVED.get(key, lambda: _frozen(search_pyperplan(key[0], text, deadline)))
            ground = None if found is None else list(found)
        else:
            ground = _up_engine(planner.removeprefix("up:"), up_problem(schema, problem), time_limit)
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
        validation=check_problem_plan(schema, problem, ground),
    )
