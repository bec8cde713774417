"""HTN data: compound tasks and methods over the schema's operators (the decomposer and the
HDDL writer are `aas_plan.htn`'s)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from aas_plan.schema.model import Lit, Param, Schema


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Task(_Frozen):
    """A compound task such as ``put_in(?o, ?c)``: something to achieve, not a motion."""

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    params: tuple[Param, ...]
    doc: str = ""


class Call(_Frozen):
    """A subtask in a method body: a task or operator name with parameter names as arguments."""

    name: str
    args: tuple[str, ...] = ()

    def __str__(self) -> str:
        return f"{self.name}({', '.join(self.args)})"


class Method(_Frozen):
    """One way to achieve a task: applicable when ``pre`` holds, it runs ``subtasks`` in order.
    Its parameters are the task's plus any bound by the precondition (e.g. the drawer ``?u``)."""

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    task: Call
    params: tuple[Param, ...]
    pre: tuple[Lit, ...] = ()
    subtasks: tuple[Call, ...] = ()
    doc: str = ""


@dataclass(frozen=True)
class HTNDomain:
    """Tasks and methods beside a schema, and which task achieves each kind of goal fact.
    Checked when built: every name resolves, arities match, every method variable is bound."""

    name: str
    schema: Schema
    tasks: tuple[Task, ...]
    methods: tuple[Method, ...]
    #: goal predicate → the task that achieves it (its arguments are the fact's).
    achieves: Mapping[str, str]

    def __post_init__(self) -> None:
        self._check()

    def _check(self) -> None:
        tasks = {t.name: t for t in self.tasks}
        ops = {o.name: o for o in self.schema.operators}
        preds = {p.name: p for p in self.schema.predicates}
        for method in self.methods:
            task = tasks.get(method.task.name)
            if task is None:
                raise ValueError(f"method {method.name}: unknown task {method.task.name!r}")
            names = {p.name for p in method.params}
            if list(method.task.args) != [p.name for p in task.params]:
                raise ValueError(f"method {method.name}: its task must be called with the task's parameters")
            if not set(method.task.args) <= names:
                raise ValueError(f"method {method.name}: task arguments are not among its parameters")
            bound = set(method.task.args) | {a for lit in method.pre if lit.positive for a in lit.args}
            if names - bound:
                raise ValueError(f"method {method.name}: {sorted(names - bound)} bound by no precondition")
            for lit in method.pre:
                if lit.predicate not in preds or len(lit.args) != len(preds[lit.predicate].params):
                    raise ValueError(f"method {method.name}: bad precondition {lit}")
                if not set(lit.args) <= names:
                    raise ValueError(f"method {method.name}: {lit} uses undeclared parameters")
            for call in method.subtasks:
                target = tasks.get(call.name) or ops.get(call.name)
                if target is None:
                    raise ValueError(f"method {method.name}: unknown subtask {call.name!r}")
                if len(call.args) != len(target.params) or not set(call.args) <= names:
                    raise ValueError(f"method {method.name}: bad subtask {call}")
        for predicate, task_name in self.achieves.items():
            if predicate not in preds or task_name not in tasks:
                raise ValueError(f"achieves: {predicate!r} → {task_name!r} names something unknown")

    def task(self, name: str) -> Task | None:
        """The compound task called ``name`` (None for an operator)."""
        return next((t for t in self.tasks if t.name == name), None)

    def methods_for(self, task: str) -> tuple[Method, ...]:
        """The methods of a task, in the order the decomposer tries them."""
        return tuple(m for m in self.methods if m.task.name == task)
