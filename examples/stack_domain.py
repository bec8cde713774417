"""A domain of one's own, in one module outside the package: LIBERO's, plus ``stack(?a, ?b)``
(put a held object on another loose object) and the predicate ``stacked(?a, ?b)`` it makes
true, decided on replayed states by an evaluator written here.

Everything else comes with it, with no edit inside ``aas_plan/``: PDDL (`aas_plan.to_pddl`),
HDDL (`aas_plan.to_hddl`), classical and HTN plans (`aas_plan.plan`, `aas_plan.decompose`),
verification (`aas_plan.verify`) and segmentation (`aas_plan.StateSegmenter`), each given
``domain=STACK_DOMAIN``. `docs/extending.md` walks through it; `tests/test_extending.py` runs it.
"""

from __future__ import annotations

from typing import Any

from aas_plan.options.policies import POLICIES
from aas_plan.schema import (
    LIBERO_HTN,
    LIBERO_SCHEMA,
    Domain,
    Duration,
    HTNDomain,
    Method,
    Operator,
    Predicate,
    Schema,
    Task,
)
from aas_plan.schema.htn import Call
from aas_plan.schema.notation import lits, params


def stacked(facts: Any, a: str, b: str) -> bool:
    """``a`` rests on ``b`` by LIBERO's own On (centred within 3 cm, touching, above), and both
    are loose objects. ``facts`` is the verifier's `aas_plan.sim.facts.SchemaFacts`."""
    return a in facts.movable and b in facts.movable and facts.replay.holds("on", a, b)


STACKED = Predicate(
    name="stacked",
    params=params("?a:movable", "?b:movable"),
    evaluator=stacked,
    doc="?a rests on the loose object ?b",
)

STACK = Operator(
    name="stack",
    params=params("?a:movable", "?b:movable"),
    pre=lits("grasped ?a", "clear ?b"),
    add=lits("stacked ?a ?b", "on ?a ?b", "at ?a ?b", "hand_empty"),
    delete=lits("grasped ?a", "clear ?b"),
    duration=Duration(min_frames=20, max_frames=120),
    template="stack the {a} on the {b}",
    doc="carry ?a above the loose object ?b, lower it onto it and release",
)

STACK_SCHEMA = Schema(
    name="libero_stack",
    types=LIBERO_SCHEMA.types,
    predicates=(*LIBERO_SCHEMA.predicates, STACKED),
    operators=(*LIBERO_SCHEMA.operators, STACK),
    holding=LIBERO_SCHEMA.holding,
)


def _call(text: str) -> Call:
    name, *args = text.split()
    return Call(name=name, args=tuple(args))


STACK_HTN = HTNDomain(
    name="libero_stack_htn",
    schema=STACK_SCHEMA,
    tasks=(*LIBERO_HTN.tasks, Task(name="put_stacked", params=params("?a:movable", "?b:movable"))),
    methods=(
        *LIBERO_HTN.methods,
        Method(
            name="put_stacked_done",
            task=_call("put_stacked ?a ?b"),
            params=params("?a:movable", "?b:movable"),
            pre=lits("stacked ?a ?b"),
        ),
        Method(
            name="put_stacked_from_hand",
            task=_call("put_stacked ?a ?b"),
            params=params("?a:movable", "?b:movable"),
            pre=lits("grasped ?a"),
            subtasks=(_call("stack ?a ?b"),),
        ),
        Method(
            name="put_stacked_fetch",
            task=_call("put_stacked ?a ?b"),
            params=params("?a:movable", "?b:movable"),
            pre=lits("hand_empty"),
            subtasks=(_call("fetch ?a"), _call("stack ?a ?b")),
        ),
    ),
    achieves={**LIBERO_HTN.achieves, "stacked": "put_stacked"},
)

#: LIBERO's options, and stack's: place_on's motion, onto a loose object.
STACK_POLICIES = {**POLICIES, "stack": POLICIES["place_on"]}

STACK_DOMAIN = Domain(schema=STACK_SCHEMA, htn=STACK_HTN, policies=STACK_POLICIES)
