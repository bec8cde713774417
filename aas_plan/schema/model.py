"""The typed atomic-action schema Σ: predicates and operators with effects, termination,
duration bounds and language templates. Everything else (PDDL, UP, plans) is derived from it."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

#: LIBERO records demonstrations at 20 Hz; durations are in frames at that rate.
FRAME_RATE_HZ = 20


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Param(_Frozen):
    """A typed operator parameter. An ``implied`` one is fixed by static facts once the others
    are bound (e.g. the container behind a microwave's door), so plans and language omit it."""

    name: str = Field(pattern=r"^\?[a-z][a-z0-9_]*$")
    type: str
    implied: bool = False


class Lit(_Frozen):
    """A literal over parameter names, e.g. ``in(?o, ?c)`` or its negation."""

    predicate: str
    args: tuple[str, ...] = ()
    positive: bool = True

    def __str__(self) -> str:
        atom = f"{self.predicate}({', '.join(self.args)})"
        return atom if self.positive else f"¬{atom}"


class Predicate(_Frozen):
    """A predicate of the planning domain; ``static`` ones never change (scene capabilities)."""

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    params: tuple[Param, ...] = ()
    static: bool = False
    doc: str = ""


class Duration(_Frozen):
    """How long an option may run, in frames at 20 Hz (inclusive bounds)."""

    min_frames: int = Field(ge=1)
    max_frames: int

    @model_validator(mode="after")
    def _ordered(self) -> Duration:
        if self.max_frames < self.min_frames:
            raise ValueError(f"max_frames {self.max_frames} < min_frames {self.min_frames}")
        return self

    def contains(self, frames: int) -> bool:
        """Whether a span of ``frames`` frames lies within the bounds."""
        return self.min_frames <= frames <= self.max_frames


class Operator(_Frozen):
    """An option's symbolic part: initiation (``pre``), effects, span, language; its termination
    β is its effects (`termination`)."""

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    params: tuple[Param, ...]
    pre: tuple[Lit, ...]
    add: tuple[Lit, ...]
    delete: tuple[Lit, ...] = ()
    duration: Duration
    template: str
    doc: str = ""

    @property
    def termination(self) -> tuple[Lit, ...]:
        """β: the option has ended when every declared effect holds, the add list true and the
        delete list false, so a segment that ends at β shows exactly what the operator promises."""
        return (*self.add, *(lit.model_copy(update={"positive": False}) for lit in self.delete))

    @property
    def lets_go(self) -> bool:
        """Whether the option ends empty-handed (it adds no ``grasped``): it has ended only once
        the hand is clear of everything as well."""
        return not any(lit.predicate == "grasped" for lit in self.add)

    @property
    def visible_params(self) -> tuple[Param, ...]:
        """The parameters a plan step shows (all but the implied ones)."""
        return tuple(p for p in self.params if not p.implied)

    def signature(self) -> str:
        """``place_in(?o: movable, ?c: region)``: the operator as a user sees it."""
        return f"{self.name}({', '.join(f'{p.name}: {p.type}' for p in self.visible_params)})"


class Schema(_Frozen):
    """Types (each with its parent, None for a root), predicates and operators of a domain."""

    name: str
    types: dict[str, str | None]
    predicates: tuple[Predicate, ...]
    operators: tuple[Operator, ...]

    @model_validator(mode="after")
    def _consistent(self) -> Schema:
        preds = {p.name: p for p in self.predicates}
        for typ, parent in self.types.items():
            if parent is not None and parent not in self.types:
                raise ValueError(f"type {typ!r} has unknown parent {parent!r}")
        for p in self.predicates:
            self._check_types(p.params, f"predicate {p.name}")
        for op in self.operators:
            self._check_types(op.params, f"operator {op.name}")
            names = {p.name for p in op.params}
            for part in ("pre", "add", "delete"):
                for lit in getattr(op, part):
                    pred = preds.get(lit.predicate)
                    if pred is None:
                        raise ValueError(f"{op.name}.{part}: unknown predicate {lit.predicate!r}")
                    if len(lit.args) != len(pred.params):
                        raise ValueError(f"{op.name}.{part}: {lit} needs {len(pred.params)} arguments")
                    unknown = set(lit.args) - names
                    if unknown:
                        raise ValueError(f"{op.name}.{part}: {lit} uses undeclared {sorted(unknown)}")
            for lit in (*op.add, *op.delete):
                if preds[lit.predicate].static:
                    raise ValueError(f"{op.name} changes the static predicate {lit.predicate!r}")
        return self

    def _check_types(self, params: tuple[Param, ...], where: str) -> None:
        for p in params:
            if p.type not in self.types:
                raise ValueError(f"{where}: parameter {p.name} has unknown type {p.type!r}")

    def operator(self, name: str) -> Operator:
        """The operator called ``name`` (KeyError listing the known ones otherwise)."""
        for op in self.operators:
            if op.name == name:
                return op
        raise KeyError(f"unknown operator {name!r}; the schema has {[o.name for o in self.operators]}")

    def predicate(self, name: str) -> Predicate:
        """The predicate called ``name``."""
        for pred in self.predicates:
            if pred.name == name:
                return pred
        raise KeyError(f"unknown predicate {name!r}")

    def json_schema(self) -> dict[str, Any]:
        """A JSON Schema for one plan step ``{"op", "args"}`` over this schema's operators, with
        each operator's arity and documentation — what a constrained decoder can enforce."""
        variants = [
            {
                "type": "object",
                "description": f"{op.signature()}: {op.doc}".rstrip(": "),
                "properties": {
                    "op": {"const": op.name},
                    "args": {
                        "type": "array",
                        "items": {"type": "string"},
                        "minItems": len(op.visible_params),
                        "maxItems": len(op.visible_params),
                    },
                },
                "required": ["op", "args"],
                "x-duration-frames": [op.duration.min_frames, op.duration.max_frames],
            }
            for op in self.operators
        ]
        return {
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": f"{self.name} atomic action",
            "oneOf": variants,
        }
