"""The default LIBERO schema Σ: eight options for one Panda arm with one hand.

Preconditions keep plans executable: one hand (pick needs it empty, place needs the object held,
open/close/turn/push need it empty), nothing stacked on a picked or pushed object, and a container
behind a door (a drawer, the microwave) must be open to pick from or place into. A thing too flat
to pinch (a plate) is pushed from one zone of the table to another instead.
Negation is encoded with complementary predicates (opened/closed, turned_on/turned_off) so the
domain is positive STRIPS, which pyperplan accepts.
"""

from __future__ import annotations

from typing import Any

from aas_plan.schema.model import Duration, Operator, Predicate, Reading, Schema
from aas_plan.schema.notation import lits as _lits
from aas_plan.schema.notation import params as _params


def _pred(name: str, *params: str, doc: str, **how: Any) -> Predicate:
    return Predicate(name=name, params=_params(*params), doc=doc, **how)


def _static(name: str, *params: str, doc: str) -> Predicate:
    return _pred(name, *params, doc=doc, static=True)


def _states(on: str, off: str, tests: tuple[str, str], what: str) -> tuple[Predicate, Predicate]:
    """A unit's two states as complementary predicates, each LIBERO's test of it (``tests``, as
    LIBERO writes them); the "off" one is the closed world's (a unit its task file says nothing
    of starts there)."""
    test_on, test_off = (t.lower() for t in tests)
    return (
        _pred(
            on, "?u:thing", sim=test_on, libero=(test_on,), complement=off, doc=f"LIBERO {tests[0]} of {what}"
        ),
        _pred(
            off,
            "?u:thing",
            sim=test_off,
            libero=(test_off,),
            complement=on,
            closed_world=True,
            doc=f"LIBERO {tests[1]} of {what}",
        ),
    )


TYPES: dict[str, str | None] = {
    "thing": None,
    "movable": "thing",
    "fixture": "thing",
    "region": "thing",
}

#: Each predicate with how the simulator decides it: ``sim`` names the replay's test (LIBERO's
#: formula, `aas_plan.sim.replay`), ``libero`` the BDDL goal predicates that mean it.
PREDICATES = (
    _pred(
        "on",
        "?x:thing",
        "?y:thing",
        sim="on",
        libero=("on",),
        doc="LIBERO On: ?x rests on object, fixture or region ?y",
    ),
    _pred("in", "?x:thing", "?r:thing", sim="in", libero=("in",), doc="LIBERO In: ?x is inside region ?r"),
    _pred(
        "at",
        "?x:movable",
        "?l:thing",
        reading=Reading.AT,
        doc="?x is on or in ?l (where a pick takes it from)",
    ),
    # LIBERO's Up (lifted above 1 m) is only ever reached holding the thing: the schema reads it so
    _pred("grasped", "?x:movable", sim="grasped", libero=("up",), doc="the hand holds ?x"),
    _pred("hand_empty", sim="handempty", doc="the hand holds nothing"),
    _pred("clear", "?x:thing", reading=Reading.CLEAR, doc="nothing is stacked on ?x"),
    _pred(
        "accessible",
        "?l:thing",
        reading=Reading.ACCESSIBLE,
        doc="the hand can reach into ?l (no closed door in front)",
    ),
    *_states("opened", "closed", ("Open", "Close"), "an articulated unit"),
    *_states("turned_on", "turned_off", ("TurnOn", "TurnOff"), "a switchable fixture"),
    _static("support", "?l:thing", doc="things can be placed on ?l"),
    _static("container", "?r:region", doc="things can be placed in ?r"),
    _static("openable", "?u:thing", doc="?u opens and closes (a drawer, a microwave)"),
    _static("door_of", "?u:thing", "?c:thing", doc="opening ?u gives access to ?c"),
    _static("switchable", "?u:thing", doc="?u turns on and off (a stove)"),
    _static("slides", "?o:movable", doc="?o is too flat to pinch: it is pushed (a plate)"),
    _static("zone", "?r:region", doc="?r is an area of the table or floor itself"),
)

OPERATORS = (
    Operator(
        name="pick",
        params=_params("?o:movable", "?l:thing"),
        pre=_lits("hand_empty", "at ?o ?l", "clear ?o", "accessible ?l"),
        add=_lits("grasped ?o", "clear ?l"),
        delete=_lits("hand_empty", "at ?o ?l", "on ?o ?l", "in ?o ?l"),
        duration=Duration(min_frames=20, max_frames=120),
        template="pick up the {o}[ from the {l}]",
        doc="approach, grasp and lift ?o from where it lies",
    ),
    Operator(
        name="place_on",
        params=_params("?o:movable", "?t:thing"),
        pre=_lits("grasped ?o", "support ?t", "accessible ?t"),
        add=_lits("on ?o ?t", "at ?o ?t", "hand_empty"),
        delete=_lits("grasped ?o", "clear ?t"),
        duration=Duration(min_frames=20, max_frames=120),
        template="put the {o} on the {t}",
        doc="carry ?o above ?t, lower it and release",
    ),
    Operator(
        name="place_in",
        params=_params("?o:movable", "?c:region"),
        pre=_lits("grasped ?o", "container ?c", "accessible ?c"),
        add=_lits("in ?o ?c", "at ?o ?c", "hand_empty"),
        delete=_lits("grasped ?o"),
        duration=Duration(min_frames=30, max_frames=120),
        template="put the {o} in the {c}",
        doc="carry ?o into the open container ?c and release",
    ),
    Operator(
        name="push",
        params=_params("?o:movable", "?f:region", "?t:region"),
        pre=_lits("hand_empty", "slides ?o", "at ?o ?f", "clear ?o", "zone ?f", "zone ?t"),
        add=_lits("on ?o ?t", "at ?o ?t", "clear ?f"),
        delete=_lits("at ?o ?f", "on ?o ?f", "clear ?t"),
        duration=Duration(min_frames=30, max_frames=300),
        template="push the {o}[ from the {f}] to the {t}",
        doc="press the closed fingers into ?o from above and slide it along the table into ?t",
    ),
    Operator(
        name="open",
        params=_params("?u:thing", "?c:thing:implied"),
        pre=_lits("hand_empty", "openable ?u", "closed ?u", "door_of ?u ?c"),
        add=_lits("opened ?u", "accessible ?c"),
        delete=_lits("closed ?u"),
        duration=Duration(min_frames=30, max_frames=250),
        template="open the {u}",
        doc="pull the drawer of ?u open by its handle, or swing its door open",
    ),
    Operator(
        name="close",
        params=_params("?u:thing", "?c:thing:implied"),
        pre=_lits("hand_empty", "openable ?u", "opened ?u", "door_of ?u ?c"),
        add=_lits("closed ?u"),
        delete=_lits("opened ?u", "accessible ?c"),
        duration=Duration(min_frames=20, max_frames=120),
        template="close the {u}",
        doc="push the drawer or door of ?u shut",
    ),
    Operator(
        name="turn_on",
        params=_params("?u:thing"),
        pre=_lits("hand_empty", "switchable ?u", "turned_off ?u"),
        add=_lits("turned_on ?u"),
        delete=_lits("turned_off ?u"),
        duration=Duration(min_frames=15, max_frames=120),
        template="turn on the {u}",
        doc="turn the knob of ?u on",
    ),
    Operator(
        name="turn_off",
        params=_params("?u:thing"),
        pre=_lits("hand_empty", "switchable ?u", "turned_on ?u"),
        add=_lits("turned_off ?u"),
        delete=_lits("turned_on ?u"),
        duration=Duration(min_frames=15, max_frames=120),
        template="turn off the {u}",
        doc="turn the knob of ?u off",
    ),
)

LIBERO_SCHEMA = Schema(
    name="libero", types=TYPES, predicates=PREDICATES, operators=OPERATORS, holding="grasped"
)
