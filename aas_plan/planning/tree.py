"""`decompose(scene)`: the HTN decomposition as a `TaskTree` that flattens to the same `Plan`."""

from __future__ import annotations

from dataclasses import dataclass

from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import Problem
from aas_plan.htn.decompose import TaskNode, decompose_problem, leaves
from aas_plan.planning.diagnose import reachable_problem
from aas_plan.planning.result import NoPlan, Plan
from aas_plan.planning.steps import steps_of
from aas_plan.planning.validation import check_problem_plan
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN


@dataclass(frozen=True)
class TaskTree:
    """Root → goal tasks → … → atomic steps. Each node knows the plan steps it covers, so a
    segmentation can be read per step or per compound task."""

    task: str
    roots: tuple[TaskNode, ...]
    plan: Plan

    def nodes(self) -> list[tuple[int, TaskNode]]:
        """Every node with its depth (goal tasks at 0), in document order."""
        out: list[tuple[int, TaskNode]] = []
        stack = [(0, n) for n in reversed(self.roots)]
        while stack:
            depth, node = stack.pop()
            out.append((depth, node))
            stack.extend((depth + 1, c) for c in reversed(node.children))
        return out

    def covering(self, step: int) -> list[TaskNode]:
        """The compound tasks, outermost first, that contain plan step ``step``."""
        return [n for _, n in self.nodes() if not n.primitive and step in n.steps]

    def render(self) -> str:
        """The tree as indented text: tasks with their method, steps with their instruction."""
        lines = [f"{self.task} ({len(self.plan)} step{'' if len(self.plan) == 1 else 's'})"]
        for depth, node in self.nodes():
            pad = "  " * (depth + 1)
            if node.primitive:
                step = self.plan.steps[node.first]
                lines.append(f"{pad}{node.first + 1}. {step} — {step.text}")
            else:
                count = node.stop - node.first
                span = {0: "already true", 1: f"step {node.stop}"}.get(
                    count, f"steps {node.first + 1}-{node.stop}"
                )
                lines.append(f"{pad}{node} via {node.method} [{span}]")
        return "\n".join(lines)


def decompose(source: Scene | Problem, domain: Domain = LIBERO_DOMAIN) -> TaskTree | NoPlan:
    """Decompose the goal of a scene (or of a `Problem`) into the domain's atomic steps by its
    HTN methods; the flat plan is UP-validated. A domain without methods gives a `NoPlan`."""
    problem = reachable_problem(source, "htn", domain)
    if isinstance(problem, NoPlan):
        return problem
    task = problem.task
    if domain.htn is None:
        return NoPlan(task=task, planner="htn", reason=f"the {domain.name} domain has no HTN methods")
    schema = domain.schema
    roots = decompose_problem(domain.htn, problem)
    if roots is None:
        return NoPlan(
            task=task, planner="htn", reason="no decomposition of the goal tasks keeps every goal achieved"
        )
    ground = [(n.name, *n.args) for n in leaves(roots)]
    plan = Plan(
        task=task,
        language=problem.language,
        planner="htn",
        steps=steps_of(schema, problem, ground),
        validation=check_problem_plan(schema, problem, ground),
    )
    return TaskTree(task=task, roots=roots, plan=plan)
