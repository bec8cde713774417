"""HTN decomposition over the schema's operators: methods as data, a backtracking decomposer,
task trees that flatten to the same `Plan` as classical planning, and HDDL generation."""

from aas_plan.htn.hddl import to_hddl
from aas_plan.htn.libero import LIBERO_HTN
from aas_plan.htn.model import Call, HTNDomain, Method, Task, TaskNode
from aas_plan.htn.tree import TaskTree, decompose

__all__ = [
    "LIBERO_HTN",
    "Call",
    "HTNDomain",
    "Method",
    "Task",
    "TaskNode",
    "TaskTree",
    "decompose",
    "to_hddl",
]
