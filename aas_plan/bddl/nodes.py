"""The nodes a scene is made of: atoms, goal formulas and regions, with their source spans.

Every node is a frozen pydantic model. Source spans ride along for error reporting but are
left out of equality, hashing and JSON, so a scene written and parsed again compares equal.
Atoms and goal formulas serialise as nested lists (``["in", "bowl_1", "plate_1_region"]``,
``["and", …]``), the form LIBERO users know from ``robosuite_parse_problem``.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from typing import Annotated, Any, ClassVar, Generic, NamedTuple, NoReturn, TypeVar, get_args

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    GetCoreSchemaHandler,
    Tag,
    field_validator,
    model_serializer,
    model_validator,
)
from pydantic_core import core_schema

#: Predicates LIBERO evaluates, with their arity (canonical lowercase names).
PREDICATE_ARITY: Mapping[str, int] = {
    "in": 2,
    "on": 2,
    "up": 1,
    "open": 1,
    "close": 1,
    "turnon": 1,
    "turnoff": 1,
}

#: LIBERO's defaults for a region that omits ``:yaw_rotation`` or ``:rgba``.
DEFAULT_YAW: tuple[float, float] = (0.0, 0.0)
DEFAULT_RGBA: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 0.0)

#: A name as this dialect accepts it (after lowercasing): also a valid PDDL name.
NAME_PATTERN = r"[a-z_][a-z0-9_\-]*"
_NAME_RE = re.compile(NAME_PATTERN)
WORD_RE = re.compile(r"[^\s();]+")

K = TypeVar("K")
V = TypeVar("V")


class Span(NamedTuple):
    """Where a node came from: 1-based line and column of its first character, and of the one
    after its last. A named tuple: a parse makes one per word, so it must be cheap to build."""

    line: int
    column: int
    end_line: int
    end_column: int


class FrozenDict(dict[K, V], Generic[K, V]):
    """An insertion-ordered mapping that refuses mutation and hashes by content."""

    def _immutable(self, *args: Any, **kwargs: Any) -> NoReturn:
        raise TypeError("this mapping belongs to an immutable scene; build a new scene instead")

    __setitem__ = __delitem__ = _immutable
    clear = pop = popitem = setdefault = update = __ior__ = _immutable

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(frozenset(self.items()))

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (dict(self),))

    @classmethod
    def __get_pydantic_core_schema__(
        cls, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        key, value = get_args(source) or (Any, Any)
        return core_schema.no_info_after_validator_function(
            cls,
            handler.generate_schema(dict[key, value]),  # type: ignore[valid-type]
        )


class Node(BaseModel):
    """Base of every model node: frozen, strict about extra keys, equal by content only."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    _uncompared: ClassVar[frozenset[str]] = frozenset({"span"})

    span: Span | None = Field(default=None, exclude=True, repr=False)

    def _key(self) -> tuple[Any, ...]:
        skip = type(self)._uncompared
        return tuple(getattr(self, f) for f in type(self).model_fields if f not in skip)

    def __eq__(self, other: object) -> bool:
        if type(self) is not type(other):
            return NotImplemented
        assert isinstance(other, Node)
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash((type(self).__name__, self._key()))


def check_name(value: str) -> str:
    """``value`` when it is a name this dialect accepts (ValueError otherwise)."""
    if not _NAME_RE.fullmatch(value):
        raise ValueError(f"{value!r} is not a valid name (expected {NAME_PATTERN})")
    return value


class Atom(Node):
    """A ground atom such as ``in(akita_black_bowl_1, wooden_cabinet_1_top_region)``."""

    _uncompared: ClassVar[frozenset[str]] = frozenset({"span", "arg_spans"})

    predicate: str
    args: tuple[str, ...] = ()
    arg_spans: tuple[Span, ...] = Field(default=(), exclude=True, repr=False)

    @model_validator(mode="before")
    @classmethod
    def _from_list(cls, value: Any) -> Any:
        if isinstance(value, list | tuple):
            if not value or not isinstance(value[0], str):
                raise ValueError("an atom is a list [predicate, arg, …]")
            return {"predicate": value[0], "args": tuple(value[1:])}
        return value

    @field_validator("predicate")
    @classmethod
    def _lower_predicate(cls, value: str) -> str:
        return check_name(value.lower())

    @field_validator("args")
    @classmethod
    def _valid_args(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(check_name(a) for a in value)

    @model_serializer(mode="plain")
    def as_list(self) -> list[str]:
        """The atom as ``[predicate, arg, …]``."""
        return [self.predicate, *self.args]

    def __str__(self) -> str:
        return f"({' '.join((self.predicate, *self.args))})"


class _Connective(Node):
    """An n-ary connective; written and read as ``[op, formula, …]``."""

    op: ClassVar[str]
    children: tuple[Formula, ...] = ()

    @model_validator(mode="before")
    @classmethod
    def _from_list(cls, value: Any) -> Any:
        if isinstance(value, list | tuple):
            if not value or str(value[0]).lower() != cls.op:
                raise ValueError(f"a {cls.op!r} formula is a list [{cls.op!r}, formula, …]")
            return {"children": tuple(value[1:])}
        return value

    @model_serializer(mode="plain")
    def as_list(self) -> list[Any]:
        """The formula as nested lists, e.g. ``["and", ["on", "a", "b"]]``."""
        return [self.op, *(c.as_list() for c in self.children)]


class And(_Connective):
    """Conjunction; LIBERO's goals are always ``(And atom …)``."""

    op: ClassVar[str] = "and"


class Or(_Connective):
    """Disjunction: accepted by the grammar, never used by LIBERO's files."""

    op: ClassVar[str] = "or"


class Not(Node):
    """Negation of one formula: accepted by the grammar, never used by LIBERO's files."""

    op: ClassVar[str] = "not"
    child: Formula

    @model_validator(mode="before")
    @classmethod
    def _from_list(cls, value: Any) -> Any:
        if isinstance(value, list | tuple):
            if len(value) != 2 or str(value[0]).lower() != "not":
                raise ValueError("a 'not' formula is a list ['not', formula]")
            return {"child": value[1]}
        return value

    @model_serializer(mode="plain")
    def as_list(self) -> list[Any]:
        """The formula as ``["not", formula]``."""
        return [self.op, self.child.as_list()]


def _formula_tag(value: Any) -> str:
    if isinstance(value, Node):
        return type(value).__name__.lower()
    if isinstance(value, list | tuple) and value and isinstance(value[0], str):
        head = value[0].lower()
        return head if head in ("and", "or", "not") else "atom"
    if isinstance(value, dict):
        return "not" if "child" in value else "and" if "children" in value else "atom"
    return "atom"


Formula = Annotated[
    Annotated[Atom, Tag("atom")]
    | Annotated[And, Tag("and")]
    | Annotated[Or, Tag("or")]
    | Annotated[Not, Tag("not")],
    Discriminator(_formula_tag),
]

And.model_rebuild()
Or.model_rebuild()
Not.model_rebuild()


def formula_atoms(formula: Formula) -> Iterator[Atom]:
    """Every atom in a formula, left to right (iterative: safe on deep nesting)."""
    stack: list[Formula] = [formula]
    while stack:
        node = stack.pop()
        if isinstance(node, Atom):
            yield node
        elif isinstance(node, Not):
            stack.append(node.child)
        else:
            stack.extend(reversed(node.children))


def formula_depth(formula: Formula) -> int:
    """Nesting depth of a formula (an atom has depth 1), computed without recursion."""
    deepest, stack = 0, [(formula, 1)]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        if isinstance(node, Not):
            stack.append((node.child, depth + 1))
        elif not isinstance(node, Atom):
            stack.extend((c, depth + 1) for c in node.children)
    return deepest


Range = tuple[float, float, float, float]


class Region(Node):
    """A named region: an xy box on a workspace, or a site of a fixture/object (no ranges)."""

    _uncompared: ClassVar[frozenset[str]] = frozenset({"span", "target_span", "range_spans"})

    name: str
    target: str
    ranges: tuple[Range, ...] = ()
    yaw_rotation: tuple[float, float] = DEFAULT_YAW
    rgba: tuple[float, float, float, float] = DEFAULT_RGBA
    target_span: Span | None = Field(default=None, exclude=True, repr=False)
    range_spans: tuple[Span, ...] = Field(default=(), exclude=True, repr=False)

    @field_validator("name", "target")
    @classmethod
    def _valid_name(cls, value: str) -> str:
        return check_name(value)

    @property
    def key(self) -> str:
        """The name atoms use for this region: ``<target>_<name>``, as LIBERO builds it."""
        return f"{self.target}_{self.name}"
