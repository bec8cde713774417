"""LIBERO's object and fixture categories and what each can do, read from ``domains/``."""

from __future__ import annotations

import json
from functools import lru_cache
from importlib.resources import files
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

CATALOG_FILE = "libero_catalog.json"


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class RegionRole(_Frozen):
    """A named site of a category: what goes there and what door (if any) is in front of it."""

    role: Literal["support", "container"]
    door: Literal["region", "fixture"] | None = None
    name: str


Comparison = Literal["<", "<=", ">", ">="]


class Threshold(_Frozen):
    """LIBERO's joint test for one state of a class, e.g. ``q < -0.14`` for an open drawer."""

    op: Comparison
    value: float

    @classmethod
    def from_pair(cls, pair: object) -> Threshold:
        """Read ``["<", -0.14]``."""
        if isinstance(pair, Threshold):
            return pair
        if not isinstance(pair, list | tuple) or len(pair) != 2:
            raise ValueError(f"a threshold is [comparison, value], got {pair!r}")
        return cls.model_validate({"op": pair[0], "value": pair[1]})

    def test(self, q: float) -> bool:
        """Whether joint position ``q`` passes."""
        return {"<": q < self.value, "<=": q <= self.value, ">": q > self.value, ">=": q >= self.value}[
            self.op
        ]


class Category(_Frozen):
    """An object or fixture category (a LIBERO class, snake_case)."""

    name: str
    openable: bool = False
    switchable: bool = False
    #: Too flat to pinch from above (a plate): moved by pushing it along the table or floor.
    slides: bool = False
    regions: dict[str, RegionRole] = Field(default_factory=dict)
    #: LIBERO predicate (open, close, turnon, turnoff) → the joint test of this class.
    thresholds: dict[str, Threshold] = Field(default_factory=dict)

    @field_validator("thresholds", mode="before")
    @classmethod
    def _pairs(cls, value: object) -> object:
        if isinstance(value, dict):
            return {k: Threshold.from_pair(v) for k, v in value.items()}
        return value


class Workspace(_Frozen):
    """A table or floor: its regions are boxes things can be put on."""

    name: str
    fixture: str


class Catalog(_Frozen):
    """Every category used by LIBERO's 724 shipped tasks."""

    about: str = ""
    workspaces: dict[str, Workspace]
    fixtures: dict[str, Category]
    objects: dict[str, Category]

    def category(self, name: str) -> Category:
        """The fixture or object category ``name``; KeyError naming the catalog otherwise."""
        found = self.fixtures.get(name) or self.objects.get(name)
        if found is None:
            raise KeyError(f"category {name!r} is not in the catalog (domains/{CATALOG_FILE})")
        return found


@lru_cache(maxsize=1)
def load_catalog() -> Catalog:
    """The catalog shipped in ``domains/libero_catalog.json``."""
    text = files("aas_plan.domains").joinpath(CATALOG_FILE).read_text(encoding="utf-8")
    return Catalog.model_validate(json.loads(text))
