"""The schema's literals under bindings of their variables: matching them against a state,
grounding them into facts, and STRIPS progression by a ground operator — one meaning for the
planners, the HTN decomposer, verification, segmentation and execution."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator, Sequence

from aas_plan.schema.model import Lit, Operator

Fact = tuple[str, ...]


Binding = dict[str, str]


class FactIndex:
    """A state's facts by predicate, for matching literals with variables against it."""

    def __init__(self, state: frozenset[Fact]) -> None:
        self.state = state
        self.by_pred: dict[str, list[Fact]] = defaultdict(list)
        for fact in state:
            self.by_pred[fact[0]].append(fact)

    def matches(self, lits: tuple[Lit, ...], binding: Binding) -> Iterator[Binding]:
        """Every extension of ``binding`` under which all literals hold in the state."""
        if not lits:
            yield binding
            return
        lit, rest = lits[0], lits[1:]
        if not lit.positive:
            fact = (lit.predicate, *(binding.get(a, a) for a in lit.args))
            if fact not in self.state:
                yield from self.matches(rest, binding)
            return
        for fact in sorted(self.by_pred.get(lit.predicate, ())):
            new = dict(binding)
            if all(
                new.setdefault(var, value) == value for var, value in zip(lit.args, fact[1:], strict=True)
            ):
                yield from self.matches(rest, new)


def apply(op: Operator, args: Sequence[str], state: frozenset[Fact]) -> frozenset[Fact] | None:
    """The state after ground operator ``op(args)`` (all parameters, implied ones included), or
    None where its preconditions do not hold: STRIPS progression, the planners' own semantics."""
    bound = dict(zip((p.name for p in op.params), args, strict=True))

    def ground(lit: Lit) -> Fact:
        return (lit.predicate, *(bound[a] for a in lit.args))

    for lit in op.pre:
        if (ground(lit) in state) != lit.positive:
            return None
    return (state - {ground(x) for x in op.delete}) | {ground(x) for x in op.add}


def bind(op: Operator, args: Sequence[str], init: frozenset[Fact], static: frozenset[str]) -> Binding:
    """Visible arguments plus implied ones, found from the static facts (predicates in
    ``static``) of the initial state ``init``."""
    binding = dict(zip((p.name for p in op.visible_params), args, strict=True))
    statics = tuple(x for x in op.pre if x.predicate in static)
    for found in FactIndex(init).matches(statics, binding):
        return found
    return binding


def ground(lit: Lit, binding: Binding) -> Fact:
    """A schema literal's fact under a binding of its variables."""
    return (lit.predicate, *(binding[a] for a in lit.args))


def literal_checks(lits: Sequence[Lit], binding: Binding) -> list[tuple[Fact, bool]]:
    """Each literal as (ground fact, the truth value it asks for)."""
    return [(ground(lit, binding), lit.positive) for lit in lits]


def fact_text(fact: Fact) -> str:
    """``pred(a, b)``: how a report names a fact (`AtomCheck.atom`)."""
    return f"{fact[0]}({', '.join(fact[1:])})"
