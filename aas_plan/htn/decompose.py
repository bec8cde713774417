"""A total-order, depth-first, backtracking HTN decomposer (small, typed, no global state).

Goal facts become tasks (``in`` → ``put_in`` …). The decomposer tries the goal tasks in every
order, depth first, and keeps a goal achieved once it is: a later task that undoes an earlier
goal (closing a drawer before the bowl goes in would have to reopen it) fails that branch and
the search backtracks. Within a task it tries methods in the order written, and every binding of
a method's extra parameters that its precondition allows. Among the successful orders it keeps
the shortest plan.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from aas_plan.domain.facts import Problem
from aas_plan.domain.literals import Fact, FactIndex, apply
from aas_plan.schema.htn import HTNDomain

#: Nesting limit: LIBERO's methods nest four deep; a cyclic method set stops here.
MAX_DEPTH = 32
#: How many decompositions of one goal task are tried at one point before the next order.
ALTERNATIVES = 4


@dataclass(frozen=True)
class TaskNode:
    """A node of a decomposition: a compound task with the method chosen, or a primitive step.
    It covers plan steps ``first`` … ``stop - 1`` (none when ``first == stop``: already done)."""

    name: str
    args: tuple[str, ...]
    method: str | None  # None for a primitive step
    children: tuple[TaskNode, ...]
    first: int
    stop: int

    @property
    def steps(self) -> range:
        """Indices of the plan steps this node covers."""
        return range(self.first, self.stop)

    @property
    def primitive(self) -> bool:
        """Whether this node is an atomic step (an operator), not a compound task."""
        return self.method is None

    def __str__(self) -> str:
        return f"{self.name}({', '.join(self.args)})"


@dataclass(frozen=True)
class _Search:
    """Decomposition over one domain (immutable; all search state is in arguments)."""

    domain: HTNDomain

    def run(
        self, calls: tuple[tuple[str, tuple[str, ...]], ...], state: frozenset[Fact], step: int, depth: int
    ) -> Iterator[tuple[tuple[TaskNode, ...], frozenset[Fact]]]:
        """Decompose a sequence of ground calls, yielding (nodes, final state) depth first."""
        if not calls:
            yield (), state
            return
        if depth > MAX_DEPTH:
            return
        (name, args), rest = calls[0], calls[1:]
        if self.domain.task(name) is None:
            after = apply(self.domain.schema.operator(name), args, state)
            if after is None:
                return
            node = TaskNode(name, args, None, (), step, step + 1)
            for tail, final in self.run(rest, after, step + 1, depth):
                yield (node, *tail), final
            return
        index = FactIndex(state)
        for method in self.domain.methods_for(name):
            start = dict(zip(method.task.args, args, strict=True))
            for binding in index.matches(method.pre, start):
                body = tuple((c.name, tuple(binding[a] for a in c.args)) for c in method.subtasks)
                for children, mid in self.run(body, state, step, depth + 1):
                    stop = children[-1].stop if children else step
                    node = TaskNode(name, args, method.name, children, step, stop)
                    for tail, final in self.run(rest, mid, stop, depth):
                        yield (node, *tail), final


def goal_calls(domain: HTNDomain, problem: Problem) -> list[tuple[str, tuple[str, ...]]]:
    """The task that achieves each goal fact, e.g. ``("put_in", ("bowl_1", "drawer"))``."""
    calls = []
    for fact in problem.goal:
        task = domain.achieves.get(fact[0])
        if task is None:
            raise ValueError(f"no HTN task achieves {fact[0]!r} goals")
        calls.append((task, fact[1:]))
    return calls


def decompose_problem(domain: HTNDomain, problem: Problem) -> tuple[TaskNode, ...] | None:
    """The goal tasks' decomposition with the fewest steps (None when every order fails)."""
    search = _Search(domain)
    goals = goal_calls(domain, problem)
    best: list[tuple[TaskNode, ...]] = []

    def order(done: tuple[TaskNode, ...], todo: list[int], state: frozenset[Fact], step: int) -> None:
        if best and step >= sum(n.stop - n.first for n in best[0]):
            return  # cannot beat the best order found so far
        if not todo:
            best[:] = [done]
            return
        for i in todo:
            tried = 0
            for (node,), after in search.run((goals[i],), state, step, 0):
                if all(problem.goal[j] in after for j in (*_indices(done, goals), i)):
                    order((*done, node), [j for j in todo if j != i], after, node.stop)
                    tried += 1
                    if tried == ALTERNATIVES:
                        break

    order((), list(range(len(goals))), problem.init, 0)
    return best[0] if best else None


def _indices(done: tuple[TaskNode, ...], goals: list[tuple[str, tuple[str, ...]]]) -> list[int]:
    """Which goals the finished nodes achieve (a goal task appears once per goal)."""
    return [goals.index((n.name, n.args)) for n in done]


def leaves(nodes: tuple[TaskNode, ...]) -> list[TaskNode]:
    """The primitive steps under ``nodes``, in order (iterative)."""
    out, stack = [], list(reversed(nodes))
    while stack:
        node = stack.pop()
        if node.primitive:
            out.append(node)
        else:
            stack.extend(reversed(node.children))
    return out
