"""Why a goal cannot be reached: each goal fact checked against what the scene makes possible."""

from __future__ import annotations

from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import Problem, scene_problem
from aas_plan.domain.literals import Fact
from aas_plan.planning.result import NoPlan
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN

_WHAT = {"movable": "an object", "fixture": "a fixture", "region": "a region"}


def _kind(problem: Problem, name: str) -> str:
    return f"{name} ({_WHAT.get(problem.objects.get(name, ''), 'unknown')})"


def _blocker(problem: Problem, fact: Fact) -> str | None:
    init = problem.init
    pred, args = fact[0], fact[1:]
    if pred in ("on", "in", "grasped"):
        thing = args[0]
        if problem.objects.get(thing) != "movable":
            return f"{_kind(problem, thing)} cannot be moved"
        held = ("grasped", thing) in init
        if not held and not any(f[0] == "at" and f[1] == thing for f in init):
            return f"{thing} has no initial place in :init, so it cannot be picked up"
        if pred == "on" and ("support", args[1]) not in init:
            return f"{_kind(problem, args[1])} is not a surface things can be put on"
        if pred == "in" and ("container", args[1]) not in init:
            return f"{_kind(problem, args[1])} is not a container things can be put in"
    if pred in ("opened", "closed") and ("openable", args[0]) not in init:
        return f"{_kind(problem, args[0])} does not open or close"
    if pred in ("turned_on", "turned_off") and ("switchable", args[0]) not in init:
        return f"{_kind(problem, args[0])} cannot be turned on or off"
    return None


def blocked_goals(problem: Problem) -> list[str]:
    """One line per unreachable goal atom: the LIBERO atom and what blocks it."""
    lines = []
    for fact, atom in problem.goal_sources:
        reason = _blocker(problem, fact)
        if reason is not None and fact not in problem.init:
            lines.append(f"{atom}: {reason}")
    return lines


def reachable_problem(
    source: Scene | Problem, planner: str, domain: Domain = LIBERO_DOMAIN
) -> Problem | NoPlan:
    """The planning problem of a scene (or ``source`` itself), or the `NoPlan` every planner
    answers before searching: a scene the schema cannot express, or a goal out of reach."""
    if isinstance(source, Problem):
        problem = source
    else:
        try:
            problem = scene_problem(source, domain=domain)
        except ValueError as err:  # a goal with or/not, or a category the catalog lacks
            return NoPlan(task=source.task_name, planner=planner, reason=str(err))
    blocked = blocked_goals(problem)
    if blocked:
        return NoPlan(task=problem.task, planner=planner, reason="goal out of reach", blocked=tuple(blocked))
    return problem
