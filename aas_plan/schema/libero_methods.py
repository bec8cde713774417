"""LIBERO's HTN methods, written as data beside the schema Σ.

Every goal kind has a task (`put_in`, `put_on`, `make_open`, `make_closed`, `switch_on`,
`switch_off`, `hold`) and two helper tasks do the fetching and reaching: `reach(?l)` opens the
door in front of ?l when there is one, `fetch(?o)` gets ?o into the hand. Each task's first
method is "already done"; the decomposer tries methods in the order written here.
"""

from __future__ import annotations

from aas_plan.schema.htn import Call, HTNDomain, Method, Task
from aas_plan.schema.libero import LIBERO_SCHEMA
from aas_plan.schema.notation import lits as _lits
from aas_plan.schema.notation import params as _params


def _call(text: str) -> Call:
    name, *args = text.split()
    return Call(name=name, args=tuple(args))


def _task(name: str, *params: str, doc: str = "") -> Task:
    return Task(name=name, params=_params(*params), doc=doc)


def _method(
    name: str, task: str, params: tuple[str, ...], pre: tuple[str, ...], *subtasks: str, doc: str = ""
) -> Method:
    return Method(
        name=name,
        task=_call(task),
        params=_params(*params),
        pre=_lits(*pre),
        subtasks=tuple(_call(s) for s in subtasks),
        doc=doc,
    )


TASKS = (
    _task("put_in", "?o:movable", "?c:thing", doc="?o ends up in container ?c"),
    _task("put_on", "?o:movable", "?t:thing", doc="?o ends up on ?t"),
    _task("make_open", "?u:thing", doc="the unit ?u ends up open"),
    _task("make_closed", "?u:thing", doc="the unit ?u ends up closed"),
    _task("switch_on", "?u:thing", doc="?u ends up on"),
    _task("switch_off", "?u:thing", doc="?u ends up off"),
    _task("hold", "?o:movable", doc="?o ends up in the hand (LIBERO's Up)"),
    _task("fetch", "?o:movable", doc="get ?o into the hand, from wherever it is"),
    _task("reach", "?l:thing", doc="make ?l reachable: open the door in front of it if closed"),
)

METHODS = (
    _method("put_in_done", "put_in ?o ?c", ("?o:movable", "?c:thing"), ("in ?o ?c",)),
    _method(
        "put_in_from_hand",
        "put_in ?o ?c",
        ("?o:movable", "?c:thing"),
        ("grasped ?o",),
        "reach ?c",
        "place_in ?o ?c",
    ),
    _method(
        "put_in_fetch_place",
        "put_in ?o ?c",
        ("?o:movable", "?c:thing"),
        ("hand_empty",),
        "reach ?c",
        "fetch ?o",
        "place_in ?o ?c",
        doc="reach the container first: the hand is free",
    ),
    _method("put_on_done", "put_on ?o ?t", ("?o:movable", "?t:thing"), ("on ?o ?t",)),
    _method(
        "put_on_from_hand",
        "put_on ?o ?t",
        ("?o:movable", "?t:thing"),
        ("grasped ?o",),
        "reach ?t",
        "place_on ?o ?t",
    ),
    _method(
        "put_on_by_pushing",
        "put_on ?o ?t",
        ("?o:movable", "?f:region", "?t:region"),
        ("hand_empty", "slides ?o", "at ?o ?f", "zone ?f", "zone ?t"),
        "push ?o ?f ?t",
        doc="a thing too flat to pinch slides from one zone of the table to another",
    ),
    _method(
        "put_on_fetch_place",
        "put_on ?o ?t",
        ("?o:movable", "?t:thing"),
        ("hand_empty",),
        "reach ?t",
        "fetch ?o",
        "place_on ?o ?t",
    ),
    _method("make_open_done", "make_open ?u", ("?u:thing",), ("opened ?u",)),
    _method(
        "open_it", "make_open ?u", ("?u:thing", "?c:thing"), ("closed ?u", "door_of ?u ?c"), "open ?u ?c"
    ),
    _method("make_closed_done", "make_closed ?u", ("?u:thing",), ("closed ?u",)),
    _method(
        "close_it", "make_closed ?u", ("?u:thing", "?c:thing"), ("opened ?u", "door_of ?u ?c"), "close ?u ?c"
    ),
    _method("switch_on_done", "switch_on ?u", ("?u:thing",), ("turned_on ?u",)),
    _method("turn_it_on", "switch_on ?u", ("?u:thing",), ("turned_off ?u",), "turn_on ?u"),
    _method("switch_off_done", "switch_off ?u", ("?u:thing",), ("turned_off ?u",)),
    _method("turn_it_off", "switch_off ?u", ("?u:thing",), ("turned_on ?u",), "turn_off ?u"),
    _method("hold_by_fetching", "hold ?o", ("?o:movable",), (), "fetch ?o"),
    _method("fetch_done", "fetch ?o", ("?o:movable",), ("grasped ?o",)),
    _method(
        "fetch_by_picking",
        "fetch ?o",
        ("?o:movable", "?l:thing"),
        ("at ?o ?l",),
        "reach ?l",
        "pick ?o ?l",
        doc="open what ?o lies behind, then pick it up",
    ),
    _method("reach_done", "reach ?l", ("?l:thing",), ("accessible ?l",)),
    _method(
        "reach_through_door",
        "reach ?l",
        ("?l:thing", "?u:thing"),
        ("door_of ?u ?l", "closed ?u"),
        "open ?u ?l",
    ),
)

#: Which task achieves a goal fact of each predicate.
ACHIEVES = {
    "in": "put_in",
    "on": "put_on",
    "opened": "make_open",
    "closed": "make_closed",
    "turned_on": "switch_on",
    "turned_off": "switch_off",
    "grasped": "hold",
}

LIBERO_HTN = HTNDomain(
    name="libero_htn", schema=LIBERO_SCHEMA, tasks=TASKS, methods=METHODS, achieves=ACHIEVES
)
