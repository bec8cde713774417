"""Plan steps from ground operator tuples: visible arguments and the instruction text."""

from __future__ import annotations

from aas_plan.domain.facts import Problem
from aas_plan.planning.result import Step
from aas_plan.schema.language import render
from aas_plan.schema.model import Schema


def steps_of(schema: Schema, problem: Problem, ground: list[tuple[str, ...]]) -> tuple[Step, ...]:
    """``[("open", "drawer", "drawer"), …]`` → steps showing ``open(drawer)`` and its language."""
    steps = []
    for op_name, *args in ground:
        op = schema.operator(op_name)
        visible = tuple(a for p, a in zip(op.params, args, strict=True) if not p.implied)
        text = render(op, args, problem.readable, problem.plain)
        steps.append(Step(op=op_name, args=visible, text=text, ground=tuple(args)))
    return tuple(steps)
