"""Semantic checks of a scene: name resolution, predicates, arity, region targets and ranges.

One implementation serves both the parser (which turns each issue into a located `BDDLError`)
and `Scene`'s own validator (which refuses an inconsistent scene built in code).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Protocol

from aas_plan.bddl.nodes import PREDICATE_ARITY, Atom, Formula, Range, Region, Span, formula_atoms

#: The only domain LIBERO accepts.
LIBERO_DOMAIN = "robosuite"


@dataclass(frozen=True)
class Issue:
    """One thing wrong with a scene, with where it is (when known) and what was expected."""

    message: str
    span: Span | None = None
    expected: tuple[str, ...] = ()
    #: Doubtful but runnable in LIBERO (which accepts it): an error only when parsing strictly.
    doubtful: bool = False


class _SceneParts(Protocol):
    """What the checks read of a scene (`Scene` has it; the checks never import the model)."""

    @property
    def domain(self) -> str: ...
    @property
    def span(self) -> Span | None: ...
    @property
    def regions(self) -> Mapping[str, Region]: ...
    @property
    def fixtures(self) -> Mapping[str, str]: ...
    @property
    def objects(self) -> Mapping[str, str]: ...
    @property
    def obj_of_interest(self) -> tuple[str, ...]: ...
    @property
    def init(self) -> tuple[Atom, ...]: ...
    @property
    def goal(self) -> Formula: ...
    @property
    def _domain_span(self) -> Span | None: ...
    @property
    def _interest_spans(self) -> tuple[Span, ...]: ...


def range_problem(values: Range) -> str | None:
    """Why a region range ``(x_min y_min x_max y_max)`` is unusable, or None when it is fine."""
    x0, y0, x1, y1 = values
    if x0 > x1 or y0 > y1:
        axis = "x" if x0 > x1 else "y"
        lo, hi = (x0, x1) if axis == "x" else (y0, y1)
        return f"inverted range: {axis}_min {lo!r} > {axis}_max {hi!r} (expected x_min y_min x_max y_max)"
    return None


def _suggest(name: str, known: list[str]) -> tuple[str, ...]:
    return tuple(difflib.get_close_matches(name, known, n=3, cutoff=0.6))


def _atom_issues(
    atom: Atom, where: str, names: list[str], known: set[str], dangling: dict[str, str]
) -> Iterator[Issue]:
    arity = PREDICATE_ARITY.get(atom.predicate)
    if arity is None:
        yield Issue(
            f"unknown predicate {atom.predicate!r} in {where}",
            atom.span,
            tuple(PREDICATE_ARITY),
        )
        return
    if len(atom.args) != arity:
        plural = "s" if arity != 1 else ""
        yield Issue(
            f"{atom.predicate!r} takes {arity} argument{plural}, got {len(atom.args)} in {atom}",
            atom.span,
            (f"{arity} argument{plural}",),
        )
        return
    for i, arg in enumerate(atom.args):
        span = atom.arg_spans[i] if i < len(atom.arg_spans) else atom.span
        if arg in dangling:
            yield Issue(
                f"{where} atom {atom} uses region {arg!r}, whose target {dangling[arg]!r} is not declared",
                span,
                ("a region of a declared fixture or object",),
            )
        elif arg not in known:
            hint = _suggest(arg, names)
            yield Issue(
                f"unknown name {arg!r} in {where} atom {atom}"
                + (f" (did you mean {hint[0]!r}?)" if hint else ""),
                span,
                hint or ("an object, fixture or region",),
            )


def scene_issues(scene: _SceneParts) -> Iterator[Issue]:
    """Every semantic issue of a scene, in file order.

    Two kinds of fault are only ``doubtful``, because LIBERO runs them and its own files have
    them: a region whose target is not declared (LIBERO drops it; 50 shipped files, all of
    libero_goal among them, have one) and an inverted range (LIBERO samples it all the same).
    Using such a region in an atom is always an error.
    """
    if scene.domain != LIBERO_DOMAIN:
        span = scene._domain_span or scene.span
        yield Issue(f"unknown domain {scene.domain!r}", span, (LIBERO_DOMAIN,))
    entities = set(scene.objects) | set(scene.fixtures)
    dangling: dict[str, str] = {}
    for region in scene.regions.values():
        if region.target not in entities:
            dangling[region.key] = region.target
            hint = _suggest(region.target, sorted(entities))
            yield Issue(
                f"region {region.name!r} targets {region.target!r}, which is not a declared "
                "fixture or object (LIBERO drops such a region)",
                region.target_span or region.span,
                hint or ("a fixture or object name",),
                doubtful=True,
            )
        for i, values in enumerate(region.ranges):
            problem = range_problem(values)
            if problem:
                span = region.range_spans[i] if i < len(region.range_spans) else region.span
                yield Issue(f"region {region.key!r}: {problem}", span, doubtful=True)
    known = entities | (set(scene.regions) - set(dangling))
    names = sorted(known)
    for i, name in enumerate(scene.obj_of_interest):
        if name not in known:
            spans = scene._interest_spans
            hint = _suggest(name, names)
            yield Issue(
                f"unknown name {name!r} in :obj_of_interest"
                + (f" (did you mean {hint[0]!r}?)" if hint else ""),
                spans[i] if i < len(spans) else None,
                hint or ("an object, fixture or region",),
            )
    for atom in scene.init:
        yield from _atom_issues(atom, ":init", names, known, dangling)
    for atom in formula_atoms(scene.goal):
        yield from _atom_issues(atom, ":goal", names, known, dangling)
