"""HTN decomposition over the schema's operators: methods as data, a backtracking decomposer and
HDDL generation. `aas_plan.planning.decompose` turns a decomposition into a validated `Plan`."""

from aas_plan.htn.hddl import to_hddl
from aas_plan.htn.libero import LIBERO_HTN
from aas_plan.htn.model import Call, HTNDomain, Method, Task, TaskNode

__all__ = [
    "LIBERO_HTN",
    "Call",
    "HTNDomain",
    "Method",
    "Task",
    "TaskNode",
    "to_hddl",
]
