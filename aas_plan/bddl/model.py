"""The typed, immutable scene model that a BDDL file parses into.

Every node is a frozen pydantic model. Source spans ride along for error reporting but are
left out of equality, hashing and JSON, so a scene written and parsed again compares equal.
Atoms and goal formulas serialise as nested lists (``["in", "bowl_1", "plate_1_region"]``,
``["and", …]``), the form LIBERO users know from ``robosuite_parse_problem``.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import PurePath
from typing import Annotated, Any, ClassVar, Generic, Literal, NoReturn, TypeVar, get_args

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    GetCoreSchemaHandler,
    PrivateAttr,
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
_WORD_RE = re.compile(r"[^\s();]+")

K = TypeVar("K")
V = TypeVar("V")


@dataclass(frozen=True, slots=True)
class Span:
    """Where a node came from: 1-based line and column of its first and last character."""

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


def _check_name(value: str) -> str:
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
        return _check_name(value.lower())

    @field_validator("args")
    @classmethod
    def _valid_args(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(_check_name(a) for a in value)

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
        return _check_name(value)

    @property
    def key(self) -> str:
        """The name atoms use for this region: ``<target>_<name>``, as LIBERO builds it."""
        return f"{self.target}_{self.name}"


EntityKind = Literal["object", "fixture", "region"]


class Scene(Node):
    """A parsed LIBERO task: declarations, regions, initial atoms, goal and instruction."""

    _uncompared: ClassVar[frozenset[str]] = frozenset({"span", "source"})

    problem: str
    domain: str = "robosuite"
    language: str = ""
    requirements: tuple[str, ...] = ()
    regions: FrozenDict[str, Region] = Field(default_factory=lambda: FrozenDict())
    fixtures: FrozenDict[str, str] = Field(default_factory=lambda: FrozenDict())
    objects: FrozenDict[str, str] = Field(default_factory=lambda: FrozenDict())
    obj_of_interest: tuple[str, ...] = ()
    init: tuple[Atom, ...] = ()
    goal: Formula
    source: str | None = Field(default=None, exclude=True, repr=False)

    # Declaration spans by name, and obj_of_interest spans by position (for error messages).
    _name_spans: dict[str, Span] = PrivateAttr(default_factory=dict)
    _interest_spans: tuple[Span, ...] = PrivateAttr(default=())
    _domain_span: Span | None = PrivateAttr(default=None)

    @field_validator("language")
    @classmethod
    def _one_line_of_words(cls, value: str) -> str:
        words = value.lower().split()
        if any(not _WORD_RE.fullmatch(w) for w in words):
            raise ValueError("the language may not contain '(', ')' or ';'")
        return " ".join(words)

    @field_validator("problem", "domain")
    @classmethod
    def _valid_name(cls, value: str) -> str:
        return _check_name(value)

    @field_validator("requirements")
    @classmethod
    def _valid_words(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        for word in value:
            if not _WORD_RE.fullmatch(word):
                raise ValueError(f"{word!r} is not a valid requirement")
        return value

    @field_validator("fixtures", "objects", "obj_of_interest")
    @classmethod
    def _valid_declarations(cls, value: Any) -> Any:
        for name in value:
            _check_name(name)
        if isinstance(value, dict):
            for category in value.values():
                _check_name(category)
        return value

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
        from aas_plan.bddl.check import scene_issues

        for key, region in self.regions.items():
            if key != region.key:
                raise ValueError(f"region {key!r} must be keyed by its full name {region.key!r}")
        for issue in scene_issues(self):
            if not issue.doubtful:
                raise ValueError(issue.message)
        return self

    # -- queries -------------------------------------------------------------------------

    def kind_of(self, name: str) -> EntityKind | None:
        """Whether a name is an object, a fixture or a region key (None when unknown)."""
        if name in self.objects:
            return "object"
        if name in self.fixtures:
            return "fixture"
        if name in self.regions:
            return "region"
        return None

    def category_of(self, name: str) -> str:
        """The declared category (LIBERO type) of an object or fixture."""
        if name in self.objects:
            return self.objects[name]
        if name in self.fixtures:
            return self.fixtures[name]
        raise KeyError(f"{name!r} is neither an object nor a fixture of {self.problem}")

    def goal_atoms(self) -> tuple[Atom, ...]:
        """The goal's atoms when it is a conjunction of atoms (every LIBERO goal is)."""
        if isinstance(self.goal, Atom):
            return (self.goal,)
        if isinstance(self.goal, And) and all(isinstance(c, Atom) for c in self.goal.children):
            return tuple(c for c in self.goal.children if isinstance(c, Atom))
        raise ValueError(f"the goal of {self.problem} is not a conjunction of atoms")

    @property
    def task_name(self) -> str:
        """The task's name: its file's stem when it came from a file, else the problem name."""
        return PurePath(self.source).stem if self.source else self.problem

    def span_of(self, name: str) -> Span | None:
        """Where an object or fixture was declared, when the scene came from a file."""
        return self._name_spans.get(name)

    def to_bddl(self) -> str:
        """This scene as BDDL text in LIBERO's dialect (parses back to an equal scene)."""
        from aas_plan.bddl.writer import write_text

        return write_text(self)
