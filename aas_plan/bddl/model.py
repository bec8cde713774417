"""The typed, immutable scene model that a BDDL file parses into: a `Scene` of the nodes in
`aas_plan.bddl.nodes`, checked by `aas_plan.bddl.check` when it is built."""

from __future__ import annotations

from pathlib import PurePath
from typing import Any, ClassVar, Literal

from pydantic import Field, PrivateAttr, field_validator, model_validator

from aas_plan.bddl.check import scene_issues
from aas_plan.bddl.nodes import WORD_RE, And, Atom, Formula, FrozenDict, Node, Region, Span, check_name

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
        if any(not WORD_RE.fullmatch(w) for w in words):
            raise ValueError("the language may not contain '(', ')' or ';'")
        return " ".join(words)

    @field_validator("problem", "domain")
    @classmethod
    def _valid_name(cls, value: str) -> str:
        return check_name(value)

    @field_validator("requirements")
    @classmethod
    def _valid_words(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        for word in value:
            if not WORD_RE.fullmatch(word):
                raise ValueError(f"{word!r} is not a valid requirement")
        return value

    @field_validator("fixtures", "objects", "obj_of_interest")
    @classmethod
    def _valid_declarations(cls, value: Any) -> Any:
        for name in value:
            check_name(name)
        if isinstance(value, dict):
            for category in value.values():
                check_name(category)
        return value

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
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
