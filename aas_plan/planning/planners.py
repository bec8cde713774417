"""Classical planning (Stage I): embedded pyperplan A* + LM-cut, or any installed UP engine.

Every plan is checked by UP's sequential plan validator before it is returned.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections import OrderedDict
from typing import Any

from aas_plan.bddl.model import Scene
from aas_plan.bddl.parser import load_bddl
from aas_plan.domain.facts import Problem
from aas_plan.domain.pddl import domain_text, problem_text
from aas_plan.domain.up import up_problem
from aas_plan.errors import AASError
from aas_plan.planning.diagnose import reachable_problem
from aas_plan.planning.result import NoPlan, Plan
from aas_plan.planning.steps import steps_of
from aas_plan.planning.tree import decompose
from aas_plan.planning.validation import check_plan
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN

#: Seconds a search may take before it gives up with a `NoPlan`.
DEFAULT_TIME_LIMIT = 30.0

#: pyperplan's answers by their PDDL (the problem's name aside), the latest `_SOLVED_MAX`: a
#: problem planned again (another file of one task, a LIBERO-PRO language variant) is not
#: searched again. A search cut short by its time limit is not kept.
_SOLVED: OrderedDict[tuple[str, str], tuple[tuple[str, ...], ...] | None] = OrderedDict()
_SOLVED_MAX = 1024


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


def _search_once(domain: str, problem: str, deadline: float) -> list[tuple[str, ...]] | None:
    """`search_pyperplan`, answered from `_SOLVED` when the same problem was searched before."""
    key = (domain, problem.split("\n", 1)[-1])
    if key not in _SOLVED:
        found = search_pyperplan(domain, problem, deadline)
        _SOLVED[key] = None if found is None else tuple(found)
        if len(_SOLVED) > _SOLVED_MAX:
            _SOLVED.popitem(last=False)
    _SOLVED.move_to_end(key)
    answer = _SOLVED[key]
    return None if answer is None else list(answer)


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
    up = up_problem(schema, problem)
    try:
        if planner == "pyperplan":
            deadline = time.monotonic() + time_limit
            ground = _search_once(domain_text(schema), problem_text(problem, schema.name), deadline)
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
        validation=check_plan(up, ground),
    )
