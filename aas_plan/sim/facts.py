"""Schema facts (the planner's vocabulary) read off a replayed state, as preconditions and as
effects; `verify`, the state segmenter and the options' world all read them here.

Schema facts are read off the simulator: ``on``/``in``/``grasped``/``hand_empty``/``opened``/
``closed``/``turned_on``/``turned_off`` are LIBERO's predicates (plus Grasped and HandEmpty);
``at(o, l)`` is ``on(o, l)`` or ``in(o, l)``; ``clear(x)`` is "no object on x"; ``accessible(l)``
is "the door in front of l is open" (true without a door). Static facts (``support``,
``container``, ``door_of`` …) come from the scene and are not re-checked.

LIBERO leaves a drawer or knob that its ``:init`` does not mention at q = 0, which is neither
Open nor Close (Close needs q > 0) and neither TurnOn nor TurnOff. So as a *precondition*,
``closed(u)`` is read as "not Open" and ``turned_off(u)`` as "not TurnOn" (what the planner's
closed world means) — unless the goal names the unit's state: then that state is LIBERO's and
its complement its negation (a drawer the goal wants shut is "opened" until it is shut, so
closing it again is possible); as an *effect* they are LIBERO's Close and TurnOff, which goals use.

LIBERO's ``:init`` atoms only steer where reset places things; it never checks them, and objects
come to rest up to ~1 cm outside their 2 cm table zone (on libero_goal and libero_10 from LIBERO's
own init states, 281 of 660 ``(on obj zone)`` init atoms are false by LIBERO's On at frame 0). So as
a *precondition*, ``at``/``on`` of an object and a table zone allow ``ZONE_SETTLE_SLACK`` beyond
the zone's box in x and y: "it lies where the task put it"; and ``at`` of an object and an
object or fixture is "it rests on it" (touching it from above, LIBERO's On without its 3 cm
centring: a bowl dropped off the plate's centre is still where a pick must take it from). As an
effect or goal, On is LIBERO's.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import Problem, scene_problem
from aas_plan.domain.literals import Fact
from aas_plan.sim.demos import Demo
from aas_plan.sim.replay import Replay

#: Schema predicates that are LIBERO predicates, by their LIBERO names.
_DIRECT = {
    "on": "on",
    "in": "in",
    "grasped": "grasped",
    "hand_empty": "handempty",
    "opened": "open",
    "closed": "close",
    "turned_on": "turnon",
    "turned_off": "turnoff",
}
OBSERVABLE = (*_DIRECT, "at", "clear", "accessible")
#: How far (m) beyond a table zone's box an object may rest and, as a precondition, still be
#: "at" it: twice the largest settling offset measured (0.98 cm; see the module docstring).
ZONE_SETTLE_SLACK = 0.02
#: As preconditions, these are read as "not the opposite" (see the module docstring).
_NOT_THE_OTHER = {"closed": "open", "turned_off": "turnon"}
#: Complementary schema predicates of a unit's state.
_COMPLEMENT = {"opened": "closed", "closed": "opened", "turned_on": "turned_off", "turned_off": "turned_on"}


class SchemaFacts:
    """Schema facts (the planner's vocabulary) evaluated on the replay's current state."""

    def __init__(self, replay: Replay, problem: Problem) -> None:
        self.replay = replay
        self.problem = problem
        self.doors = {f[2]: f[1] for f in problem.init if f[0] == "door_of"}
        self.goal = frozenset(problem.goal)
        self.movable = [n for n, t in problem.objects.items() if t == "movable"]

    def decides(self, fact: Fact) -> bool:
        """Whether the sim says anything about ``fact``: not of the table itself being clear (it
        always has room; the planner's ``clear`` of it is bookkeeping only)."""
        return not (fact[0] == "clear" and fact[1] in self.replay.workspaces)

    def holds(self, fact: Fact, precondition: bool = False) -> bool:
        """Whether ``fact`` holds; ``precondition`` picks the closed-world reading of
        ``closed``/``turned_off`` (see the module docstring)."""
        pred, args = fact[0], fact[1:]
        rp = self.replay
        if pred in ("on", "at") and args[1] in rp.workspaces:
            return rp.on_workspace(args[0])  # LIBERO has no table entity: resting on it anywhere
        if precondition and pred in _COMPLEMENT:
            other = (_COMPLEMENT[pred], *args)
            if other in self.goal:  # the goal's state strictly, this one as its negation
                return not self.holds(other)
            if fact not in self.goal and pred in _NOT_THE_OTHER:
                return not rp.holds(_NOT_THE_OTHER[pred], *args)
        if precondition and pred in ("at", "on"):
            settled = rp.rests_in_zone(args[0], args[1], ZONE_SETTLE_SLACK)
            if settled is not None:
                return settled
        if precondition and pred == "at" and args[1] not in rp.scene.regions:
            resting = rp.rests_on(args[0], args[1])  # on an object or fixture, if off its centre
            if resting:
                return True
        if pred == "in" and args[1] not in rp.scene.regions:
            return False  # in(x, y) speaks of containers (regions); LIBERO's In would raise
        if pred in _DIRECT:
            return rp.holds(_DIRECT[pred], *args)
        if pred == "at":
            obj, place = args
            inside = place in self.replay.scene.regions and rp.holds("in", obj, place)
            return inside or rp.holds("on", obj, place)
        if pred == "clear":
            on = ("on", args[0])
            return not any(self.holds((on[0], m, on[1]), precondition) for m in self.movable if m != args[0])
        if pred == "accessible":
            door = self.doors.get(args[0])
            return True if door is None else rp.holds("open", door)
        raise KeyError(pred)

    def observe(self, candidates: Iterable[Fact]) -> frozenset[Fact]:
        """Which of ``candidates`` hold, read so that a planner can act on them again: units'
        states and ``at`` in the precondition reading (a drawer the goal wants shut reads as open
        until it is shut by LIBERO's test), the rest as LIBERO reads them."""
        out = {
            f
            for f in candidates
            if self.decides(f) and self.holds(f, precondition=f[0] in _COMPLEMENT or f[0] == "at")
        }
        # the table itself is where a thing is only when it is nowhere more particular
        placed = {f[1] for f in out if f[0] == "at" and f[2] not in self.replay.workspaces}
        return frozenset(
            f for f in out if not (f[0] in ("at", "on") and f[2] in self.replay.workspaces and f[1] in placed)
        )


def abstract_trace(
    demo: Demo, scene: Scene, frames: Sequence[int], replay: Replay | None = None
) -> list[frozenset[Fact]]:
    """The observable symbolic state (schema facts) at each of ``frames``, in the planner's
    closed-world reading (``closed`` = not Open, ``turned_off`` = not TurnOn), so that it can be
    compared step by step with the plan's own states."""
    replay = replay or Replay.from_demo(demo, scene)
    problem = scene_problem(scene)
    facts = SchemaFacts(replay, problem)
    # the plan's model does not track what rests on the table itself (only recovery reads it)
    candidates = sorted(
        f
        for f in observable_facts(problem)
        if all(replay.knows(a) and a not in replay.workspaces for a in f[1:])
    )
    out = []
    for state in demo.states_at(frames):
        replay.set_state(state)
        out.append(frozenset(f for f in candidates if facts.holds(f, precondition=True)))
    return out


def observable_facts(problem: Problem) -> set[Fact]:
    """Every ground observable fact the planner's model can speak of: things on supports, in
    containers (not "in" a table area, which LIBERO's box test also grants), held, and the
    units' and switches' states; plus whatever the initial state and goal name."""
    movable = [n for n, t in problem.objects.items() if t == "movable"]
    supports = {f[1] for f in problem.init if f[0] == "support"}
    containers = {f[1] for f in problem.init if f[0] == "container"}
    facts: set[Fact] = {("hand_empty",)}
    facts |= {("grasped", m) for m in movable}
    facts |= {("clear", n) for n in problem.objects} | {("accessible", n) for n in problem.objects}
    facts |= {("on", m, s) for m in movable for s in supports if s != m}
    facts |= {("in", m, c) for m in movable for c in containers}
    # where a pick may take a thing from: what it can be put on or in, and any fixture it rests on
    fixtures = {n for n, t in problem.objects.items() if t == "fixture"}
    facts |= {("at", m, place) for m in movable for place in supports | containers | fixtures if place != m}
    units = [f[1] for f in problem.init if f[0] == "openable"]
    facts |= {(p, u) for u in units for p in ("opened", "closed")}
    switches = [f[1] for f in problem.init if f[0] == "switchable"]
    facts |= {(p, u) for u in switches for p in ("turned_on", "turned_off")}
    facts |= {f for f in (*problem.init, *problem.goal) if f[0] in OBSERVABLE}
    return facts
