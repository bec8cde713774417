"""Why a goal cannot be reached, read off the domain itself: the facts the operators can ever
make true from the scene's initial state (the delete relaxation, which never over-rejects), and,
for a goal fact outside them, what each of its achievers lacks."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator
from itertools import product

from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import Problem, scene_problem
from aas_plan.domain.literals import Binding, Fact, FactIndex, fact_text, ground
from aas_plan.planning.result import NoPlan
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN
from aas_plan.schema.model import Lit, Operator, Schema

#: How deep an explanation follows an unreachable precondition to its own achievers.
_DEPTH = 2


def _members(problem: Problem, schema: Schema) -> dict[str, frozenset[str]]:
    """Each type's objects, its subtypes' included."""
    return {
        typ: frozenset(name for name, of in problem.objects.items() if schema.is_a(of, typ))
        for typ in schema.types
    }


def _ground(problem: Problem, schema: Schema) -> Iterator[tuple[Operator, Binding]]:
    """Each operator under each binding its static preconditions allow in ``problem.init``, the
    parameters none of them fixes ranging over their type (the planners' grounding)."""
    init, static, members = FactIndex(problem.init), schema.static, _members(problem, schema)
    for op in schema.operators:
        statics = tuple(lit for lit in op.pre if lit.positive and lit.predicate in static)
        for found in init.matches(statics, {}):
            if all(found[p.name] in members[p.type] for p in op.params if p.name in found):
                free = [p for p in op.params if p.name not in found]
                for values in product(*(sorted(members[p.type]) for p in free)):
                    yield op, {**found, **{p.name: v for p, v in zip(free, values, strict=True)}}


def reachable_facts(problem: Problem, domain: Domain = LIBERO_DOMAIN) -> frozenset[Fact]:
    """Every fact some sequence of the domain's operators could make true from ``problem.init``
    when deletes are ignored: a fact outside it is out of reach of every plan. Each ground
    operator fires once its last positive precondition is reached (negative ones are relaxed)."""
    schema = domain.schema
    static, reached = schema.static, set(problem.init)
    waiting: dict[Fact, list[int]] = defaultdict(list)
    missing: list[int] = []
    adds: list[list[Fact]] = []
    ready: list[int] = []
    for i, (op, binding) in enumerate(_ground(problem, schema)):
        needs = {ground(lit, binding) for lit in op.pre if lit.positive and lit.predicate not in static}
        needs -= reached
        for fact in needs:
            waiting[fact].append(i)
        missing.append(len(needs))
        adds.append([ground(lit, binding) for lit in op.add])
        if not needs:
            ready.append(i)
    while ready:
        for fact in adds[ready.pop()]:
            if fact not in reached:
                reached.add(fact)
                for j in waiting.pop(fact, ()):
                    missing[j] -= 1
                    if not missing[j]:
                        ready.append(j)
    return frozenset(reached)


class _Why:
    """Explanations of unreachable facts for one problem, against its reachable facts."""

    def __init__(self, problem: Problem, domain: Domain) -> None:
        self.problem, self.schema = problem, domain.schema
        self.init = FactIndex(problem.init)
        self.reach = FactIndex(reachable_facts(problem, domain))

    def fact(self, fact: Fact, depth: int = 0) -> str:
        """Why ``fact`` is out of reach: what each achiever lacks, or that nothing adds it."""
        if depth >= _DEPTH:
            return ""
        achievers = [(op, lit) for op in self.schema.operators for lit in op.add if lit.predicate == fact[0]]
        if not achievers:
            return f"no action makes {fact[0]} true"
        reasons = [self._lacks(op, lit, fact, depth) for op, lit in achievers]
        return (
            "; ".join(r for r in reasons if r) or "no state reached has all of its achievers' preconditions"
        )

    def _lacks(self, op: Operator, lit: Lit, fact: Fact, depth: int) -> str | None:
        """What achiever ``op`` (adding ``lit``) lacks to make ``fact`` true (None: nothing alone)."""
        binding: Binding = {}
        for var, value in zip(lit.args, fact[1:], strict=True):
            if binding.setdefault(var, value) != value:
                return f"{op.name} makes {lit.predicate} true only with equal arguments"
        for param in op.params:
            if param.name in binding:
                typ = self.problem.objects.get(binding[param.name])
                if not self.schema.is_a(typ, param.type):
                    arg = binding[param.name]
                    return f"{op.name} takes a {param.type} as {param.name}, and {arg} is a {typ}"
        for pre in (p for p in op.pre if p.positive):
            static = self.schema.predicate(pre.predicate).static
            source = self.init if static else self.reach
            unbound = [a for a in pre.args if a not in binding]
            if unbound:
                if next(source.matches((pre,), binding), None) is None:
                    where = "in this scene" if static else "reachable"
                    need_text = fact_text((pre.predicate, *(binding.get(a, a) for a in pre.args)))
                    return f"{op.name} needs {need_text} for some {', '.join(unbound)}, and none is {where}"
                continue
            need = ground(pre, binding)
            if need in source.state:
                continue
            if static:
                doc = self.schema.predicate(pre.predicate).doc
                return f"{op.name} needs {fact_text(need)}, false in this scene ({pre.predicate}: {doc})"
            why = self.fact(need, depth + 1)
            return f"{op.name} needs {fact_text(need)}, out of reach" + (f": {why}" if why else "")
        return None


def blocked_goals(problem: Problem, domain: Domain = LIBERO_DOMAIN) -> list[str]:
    """One line per goal fact no plan can reach: the LIBERO atom it came from (or the fact) and
    what each action that could make it true lacks in this scene."""
    why, atoms = _Why(problem, domain), {fact: str(atom) for fact, atom in problem.goal_sources}
    return [
        f"{atoms.get(fact, fact_text(fact))}: {why.fact(fact)}"
        for fact in problem.goal
        if fact not in why.reach.state
    ]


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
    blocked = blocked_goals(problem, domain)
    if blocked:
        return NoPlan(task=problem.task, planner=planner, reason="goal out of reach", blocked=tuple(blocked))
    return problem
