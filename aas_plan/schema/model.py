"""The typed atomic-action schema Σ: predicates and operators with effects, termination,
duration bounds and language templates. Everything else (PDDL, UP, plans) is derived from it."""

from __future__ import annotations

from collections.abc import Callable
from enum import Enum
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


class Reading(str, Enum):
    """How the simulator decides a predicate on a replayed state (`aas_plan.sim.facts`)."""

    #: One of the simulator's tests, named by the predicate's ``sim`` (LIBERO's own formula).
    SIM = "sim"
    #: ``at(x, l)``: x is on l or in it (where a pick takes it from).
    AT = "at"
    #: ``clear(x)``: no movable thing is on x.
    CLEAR = "clear"
    #: ``accessible(l)``: the door in front of l is open (true without a door).
    ACCESSIBLE = "accessible"
    #: A scene capability, read from the scene and never checked on a state.
    STATIC = "static"
    #: The predicate's own ``evaluator``.
    CUSTOM = "custom"


#: ``evaluator(facts, *args) -> bool``: a `CUSTOM` predicate's test on the current replayed state;
#: ``facts`` is `aas_plan.sim.facts.SchemaFacts` (its ``replay`` has poses, contacts, joints).
Evaluator = Callable[..., bool]


class Predicate(_Frozen):
    """A predicate of the planning domain, and the one place that says how it is decided:
    ``static`` ones never change (scene capabilities); the others are read off the simulator as
    ``reading`` says (implied by ``static``, ``sim`` or ``evaluator``; with none of them the
    simulator cannot decide the predicate, which only planning then uses). ``libero`` names the
    LIBERO (BDDL) predicates whose atoms, in a task's goal, mean this one. ``complement`` is the
    predicate of the opposite state (opened/closed); a ``closed_world`` one is, as a
    precondition, "not its complement" (the state a scene starts in when its file says nothing,
    which LIBERO's test of it need not grant)."""

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    params: tuple[Param, ...] = ()
    static: bool = False
    doc: str = ""
    reading: Reading | None = None
    sim: str | None = None
    libero: tuple[str, ...] = ()
    complement: str | None = None
    closed_world: bool = False
    evaluator: Evaluator | None = Field(default=None, exclude=True, repr=False)

    @model_validator(mode="before")
    @classmethod
    def _implied_reading(cls, data: Any) -> Any:
        """Without a ``reading``: static, or the sim's test it names, or its evaluator's; else
        none (a planning-only predicate, which the simulator cannot decide)."""
        if isinstance(data, dict) and data.get("reading") is None:
            if data.get("static"):
                data = {**data, "reading": Reading.STATIC}
            elif data.get("sim"):
                data = {**data, "reading": Reading.SIM}
            elif data.get("evaluator") is not None:
                data = {**data, "reading": Reading.CUSTOM}
        return data

    @model_validator(mode="after")
    def _decidable(self) -> Predicate:
        if self.static != (self.reading is Reading.STATIC):
            raise ValueError(f"predicate {self.name}: static=True goes with reading=STATIC, and only with it")
        if self.reading is Reading.SIM and not self.sim:
            raise ValueError(f"predicate {self.name}: read by the simulator's test, but names none (sim=)")
        if (self.reading is Reading.CUSTOM) != (self.evaluator is not None):
            raise ValueError(f"predicate {self.name}: an evaluator goes with reading=CUSTOM, only with it")
        if self.closed_world and not self.complement:
            raise ValueError(f"predicate {self.name}: closed_world needs its complement")
        return self

    @property
    def arity(self) -> int:
        """How many arguments it takes."""
        return len(self.params)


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
    def visible_params(self) -> tuple[Param, ...]:
        """The parameters a plan step shows (all but the implied ones)."""
        return tuple(p for p in self.params if not p.implied)

    def signature(self) -> str:
        """``place_in(?o: movable, ?c: region)``: the operator as a user sees it."""
        return f"{self.name}({', '.join(f'{p.name}: {p.type}' for p in self.visible_params)})"


class Schema(_Frozen):
    """Types (each with its parent, None for a root), predicates and operators of a domain;
    ``holding`` is the predicate of the object in the hand (an option that adds none of it ends
    empty-handed, `lets_go`; with none, every option does)."""

    name: str
    types: dict[str, str | None]
    predicates: tuple[Predicate, ...]
    operators: tuple[Operator, ...]
    holding: str | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Schema:
        preds = {p.name: p for p in self.predicates}
        for typ, parent in self.types.items():
            if parent is not None and parent not in self.types:
                raise ValueError(f"type {typ!r} has unknown parent {parent!r}")
        if len(preds) != len(self.predicates):
            raise ValueError("two predicates share a name")
        claimed: dict[str, str] = {}
        for p in self.predicates:
            self._check_types(p.params, f"predicate {p.name}")
            if p.complement is not None:
                other = preds.get(p.complement)
                if other is None or other.complement != p.name:
                    raise ValueError(f"predicate {p.name}: its complement {p.complement!r} must name it back")
            for word in p.libero:
                if word in claimed:
                    raise ValueError(f"LIBERO's {word!r} reads as both {claimed[word]!r} and {p.name!r}")
                claimed[word] = p.name
        if self.holding is not None and (self.holding not in preds or len(preds[self.holding].params) != 1):
            raise ValueError(f"holding: {self.holding!r} must be a one-argument predicate of the schema")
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

    def is_a(self, typ: str | None, wanted: str) -> bool:
        """Whether type ``typ`` is ``wanted`` or one of its subtypes (None, an unknown object's
        type, is none)."""
        while typ is not None and typ != wanted:
            typ = self.types.get(typ)
        return typ == wanted

    def lets_go(self, op: Operator) -> bool:
        """Whether the option ends empty-handed (it adds no `holding`): it has ended only once
        the hand is clear of everything as well."""
        return not any(lit.predicate == self.holding for lit in op.add)

    def from_libero(self) -> dict[str, str]:
        """LIBERO predicate → the schema predicate its goal atoms read as."""
        return {word: p.name for p in self.predicates for word in p.libero}

    @property
    def static(self) -> frozenset[str]:
        """The static predicates' names (scene capabilities)."""
        return frozenset(p.name for p in self.predicates if p.static)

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
