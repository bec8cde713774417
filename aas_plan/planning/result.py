"""Planning results: a validated `Plan` of atomic steps, or a `NoPlan` that says why."""

from __future__ import annotations

from typing import ClassVar

from pydantic import BaseModel, ConfigDict, Field


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Step(_Frozen):
    """One atomic action: operator, the arguments a user sees, and its instruction."""

    op: str
    args: tuple[str, ...]
    text: str
    #: All PDDL arguments, implied ones included (what the validator and PDDL tools see).
    ground: tuple[str, ...] = Field(default=(), exclude=True, repr=False)

    def __str__(self) -> str:
        return f"{self.op}({', '.join(self.args)})"


class Validation(_Frozen):
    """The verdict of UP's sequential plan validator on the classical problem."""

    valid: bool
    engine: str
    reason: str | None = None


class Plan(_Frozen):
    """An ordered plan of atomic steps for a task, checked before it is returned."""

    task: str
    language: str
    planner: str
    steps: tuple[Step, ...]
    validation: Validation

    @property
    def valid(self) -> bool:
        """Whether UP's validator accepted the plan."""
        return self.validation.valid

    @property
    def ok(self) -> bool:
        """A plan came out and it is valid (`NoPlan.ok` is always False)."""
        return self.validation.valid

    def __len__(self) -> int:
        return len(self.steps)

    def to_json_dict(self) -> dict[str, object]:
        """``{"task", "language", "planner", "steps": [{"op", "args", "text"}], "valid"}``."""
        return {
            "task": self.task,
            "language": self.language,
            "planner": self.planner,
            "steps": [{"op": s.op, "args": list(s.args), "text": s.text} for s in self.steps],
            "valid": self.valid,
        }


class NoPlan(_Frozen):
    """No plan: which goal atoms are out of reach and what blocks each, or why the search ended."""

    task: str
    planner: str
    reason: str
    blocked: tuple[str, ...] = ()

    ok: ClassVar[bool] = False

    @property
    def message(self) -> str:
        """The reason, then each blocked goal atom: one line for a person."""
        return self.reason + (f": {'; '.join(self.blocked)}" if self.blocked else "")

    def __bool__(self) -> bool:
        return False
