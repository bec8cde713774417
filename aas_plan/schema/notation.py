"""A compact text notation for schema data: ``"in ?o ?c"``, ``"not grasped ?o"``, ``"?o:movable"``."""

from __future__ import annotations

from aas_plan.schema.model import Lit, Param


def lit(text: str) -> Lit:
    """``"in ?o ?c"`` or ``"not grasped ?o"`` → `Lit`."""
    words = text.split()
    positive = words[0] != "not"
    words = words if positive else words[1:]
    return Lit(predicate=words[0], args=tuple(words[1:]), positive=positive)


def lits(*texts: str) -> tuple[Lit, ...]:
    return tuple(lit(t) for t in texts)


def params(*specs: str) -> tuple[Param, ...]:
    """``"?o:movable"``, ``"?c:thing:implied"`` → params."""
    out = []
    for spec in specs:
        name, typ, *flag = spec.split(":")
        out.append(Param(name=name, type=typ, implied=flag == ["implied"]))
    return tuple(out)
