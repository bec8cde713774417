"""HTN decomposition over the schema's operators: a backtracking decomposer and HDDL generation.
The methods are data beside the schema (`aas_plan.schema.htn`, LIBERO's in
`aas_plan.schema.libero_methods`); `aas_plan.planning.decompose` turns a decomposition into a
validated `Plan`."""

from aas_plan.htn.decompose import TaskNode
from aas_plan.htn.hddl import to_hddl
from aas_plan.schema.htn import Call, HTNDomain, Method, Task
from aas_plan.schema.libero_methods import LIBERO_HTN

__all__ = [
    "LIBERO_HTN",
    "Call",
    "HTNDomain",
    "Method",
    "Task",
    "TaskNode",
    "to_hddl",
]
