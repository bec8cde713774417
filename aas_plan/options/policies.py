"""One scripted policy per operator of Σ: generators of OSC_POSE actions whose targets are read
off the current state (geom, body and site poses, joint axes and LIBERO's joint thresholds),
never hard-coded coordinates. Picking and placing live here; pushing, drawers, doors and knobs
in their own modules."""

from __future__ import annotations

import itertools
from collections.abc import Generator, Iterator

import numpy as np

from aas_plan.errors import OptionError
from aas_plan.options import placing, side, ways
from aas_plan.options.articulated import close_unit, open_unit, turn_off, turn_on
from aas_plan.options.control import (
    CLOSE,
    OPEN,
    STEP_CAREFUL,
    STEP_CREEP,
    TOL_ALIGN,
    TOL_CONTACT,
    TOL_FREE,
    TOL_HOVER,
    TOL_PINCH,
    TOL_PRESS,
    TOL_TOUCH,
    Action,
    Orientation,
    as_matrix,
    heading,
    hold,
    level,
    move,
    rise_to,
    top_down,
    wrap,
)
from aas_plan.options.geometry import CLEARANCE, HAND_HALF_LENGTH, height_map
from aas_plan.options.grasping import APPROACH, RETREAT, pinch
from aas_plan.options.placing import DROP
from aas_plan.options.pushing import push
from aas_plan.options.side import side_pinch
from aas_plan.options.world import World
from aas_plan.schema.domain import Policy

LIFT = 0.15  # lift a grasped object this much: above On's 10 cm hover window over a table zone
MAX_LIFT = 0.30  # and on, to this much, while it still counts as where it was
ASTRAY = 1.2  # a joint this far (rad) from the reset posture sends the arm back toward it first
FAR_REACH = 0.65  # carrying to a grip point this far (m, horizontally) from the base, come in slowly
SIDE_STEP = 0.03  # requested step (m) moving a held thing in under a roof, and the hand back out
MISSED = 0.03  # the carry ended this far (m) from above the place: the arm cannot get there
NUDGE_STEPS = 10  # frames the shift of a held object off a wall may take (pushing on, it drags)
SHORT = 0.002  # a thing carried in under a roof this far (m) short of its spot is moved on in
UPRIGHT = 0.1  # a held thing tilted less than this (rad) hangs upright
MOSTLY_COVERED = 0.5  # a roof over more than this share of a place's box covers most of it
# a searched way in is followed with requested steps of at most this (m), each pose to within
# this (m), where it leans in poses this far apart (m), taking at most so many frames each
PATH_MAX_STEP, PATH_TOL, PATH_STEP, PATH_STEPS = 0.02, 0.003, 0.02, 8
TOP_DOWN_STACK = 0.10  # a hand pointing down takes this much (m) over what it holds (fingers, hand)
TOL_BACK_HOME = 0.03  # a move back toward the reset posture ends this near (m) the reset grip site
LIFT_STEP = 0.05  # a thing still counting as where it was is lifted on in steps of this (m)
MAP_STEP = 0.02  # resolution (m) of the height map read for what lies on a carry's way
CARRY_CLEARANCE = 0.03  # a held thing is carried this far (m) over whatever lies on its way
ABOVE_PLACE = 0.04  # and the grip site at least this far (m) above its release height
FAR_SHORT = 0.06  # a far carry stops at most this far (m) short of above the place, then comes in
COME_IN_STEP = 0.015  # requested step (m) coming in from there
LEVEL_TURN = 0.6  # a level hand turned further than this (rad) about the vertical turns in joint space,
TURN_RISES, TURN_LEG, TURN_STEPS = (0.1, 0.2), 0.7, 4  # this much (m) higher, this far (rad) and frames a leg
MAX_TRIM = 0.015  # a way in under a roof is aimed at most this far (m) above where it is planned
SPOT_MAP = 0.15  # before a release, heights are read this far (m) round the spot, each way


def pick(w: World, obj: str, place: str = "", *_: str) -> Iterator[Action]:
    """Approach above the object, descend, close, lift; if the hand was stopped on the way down,
    rise and try once more with a wider berth and the wrist turned the other way round. A thing
    that still counts as on or in ``place`` after the lift (a pan hanging from its handle) is
    lifted on, to ``MAX_LIFT``."""
    arm = w.arm
    if np.abs(w.probe_now().q - w.home_q).max() > ASTRAY:
        # a posture far from the reset one (a failed reach for something that fell) can leave OSC
        # unable to come down again: back toward the reset posture first
        yield from move(arm, w.home, arm.yaw, OPEN, tol=TOL_BACK_HOME, max_steps=30)
    if _must_lie(w, obj) or _goes_in_level(w, obj):
        yield from _side_pick(w, obj, turn_down=_must_lie(w, obj))
        return
    center = np.array(w.data.xipos[w.body(obj)])
    outward = _hand_stays_out(w, obj)
    for attempt in range(2):
        # a retry turns the wrist the other way round: what stopped it may be the arm itself
        closed = yield from pinch(
            w,
            w.geoms(obj),
            center,
            flip=attempt > 0,
            clearance=CLEARANCE * (1 + attempt),
            body=w.body(obj),
            outward=outward,
        )
        if closed:
            w.held_offset[obj] = np.array(w.data.xpos[w.body(obj)]) - arm.pos
            break
        yield from move(arm, arm.pos + np.array([0.0, 0.0, APPROACH]), arm.yaw, OPEN, tol=TOL_FREE)
    yield from move(arm, arm.pos + np.array([0.0, 0.0, LIFT]), arm.yaw, CLOSE, tol=TOL_FREE)
    if not place:
        return
    lifted = LIFT
    while lifted < MAX_LIFT and (w.holds(("on", obj, place)) or w.holds(("in", obj, place))):
        lifted += LIFT_STEP
        yield from move(arm, arm.pos + np.array([0.0, 0.0, LIFT_STEP]), arm.yaw, CLOSE, tol=TOL_FREE)


def _next_place(w: World, obj: str) -> str | None:
    """Where the next step puts ``obj`` down (its support or container), None if it does not."""
    if not w.then:
        return None
    op, *args = w.then[0]
    return args[1] if op in ("place_in", "place_on") and args[:1] == [obj] else None


def _must_lie(w: World, obj: str) -> bool:
    """Whether ``obj`` stands taller than it is wide and the next step puts it into a container it
    cannot stand in (`placing.stands_in`): a bowl does not fit lying on its side either."""
    target = _next_place(w, obj)
    if target is None:
        return False
    pts = w.points(obj)
    tall = float(np.ptp(pts[:, 2])) > float(np.ptp(pts[:, :2], axis=0).max())
    return tall and not placing.stands_in(w, obj, target)


def _hand_stays_out(w: World, obj: str) -> bool:
    """Whether the next step puts ``obj`` under a roof over most of the place and too low for a
    hand pointing down over it (the microwave's cavity, a shelf's layer; not a drawer under the
    handle above it, open in front): the hand must stay outside, so the pick takes it where it
    stands out furthest from its centre (a mug's handle, a pan's)."""
    target = _next_place(w, obj)
    roof = None if target is None else placing.under_roof(w, obj, target)
    if roof is None:
        return False
    room, share = roof
    return share > MOSTLY_COVERED and room < float(np.ptp(w.points(obj)[:, 2])) + TOP_DOWN_STACK


def _goes_in_level(w: World, obj: str) -> bool:
    """Whether ``obj`` stands taller than it is wide and must go in under a low roof with the
    hand outside (`_hand_stays_out`: a book into a shelf's layer nearly as high as it is): held
    from above by its end it would go in only part way and tip over when let go, so a level hand
    takes it from the side and carries it in standing, the hand trailing it under the roof."""
    if not _hand_stays_out(w, obj):
        return False
    pts = w.points(obj)
    return float(np.ptp(pts[:, 2])) > float(np.ptp(pts[:, :2], axis=0).max())


def _side_pick(w: World, obj: str, turn_down: bool) -> Iterator[Action]:
    """Take a standing thing with a level side pinch and lift it; with ``turn_down``, turning
    the hand down about its closing axis on the way up: the thing lies under the hand, as the
    place to come wants it (else it is carried standing, the hand level). Stopped on the way in,
    the hand backs out level (the pick's β then fails, and recovery tries again)."""
    arm = w.arm
    target = _next_place(w, obj)
    # carried in level, it is taken approaching along the way in: the hand turns little on the way
    heading = None if turn_down or target is None else placing.open_sides(w, obj, target)[0]
    closed = yield from side_pinch(w, obj, heading)
    if not closed:
        back = arm.pos - arm.mat[:, 2] * side.BACK
        yield from move(arm, back, arm.mat, OPEN, tol=TOL_FREE)
        return
    w.held_offset[obj] = np.array(w.data.xpos[w.body(obj)]) - arm.pos
    lifted = arm.pos + np.array([0.0, 0.0, LIFT])
    frame = _squared(arm.mat)  # as the pinch closed
    yield from move(arm, arm.pos + np.array([0.0, 0.0, side.CLEAR]), arm.mat, CLOSE, tol=TOL_HOVER)
    # on up with the same closing axis, the approach turning from level to down (or staying level)
    yield from move(arm, lifted, top_down(arm.yaw) if turn_down else frame, CLOSE, tol=TOL_FREE)
    w.held_offset[obj] = np.array(w.data.xpos[w.body(obj)]) - arm.pos


def _squared(hand: np.ndarray) -> np.ndarray:
    """The level frame nearest a level hand's: its approach kept, its closing axis level, taken
    either way up (`SidePinch.turned`)."""
    frame = level(heading(hand))
    return frame if frame[:, 1] @ hand[:, 1] >= 0 else frame @ side.HALF_TURN


def _turning(w: World, obj: str, target: np.ndarray, frame: np.ndarray) -> Generator[Action, None, bool]:
    """Toward ``target`` in ``frame`` (a level hand's) where that turns it further than
    ``LEVEL_TURN`` about the vertical: up, through the grip poses of a straight joint-space
    path between postures the probe solves there (`_turn_path`), to above ``target``. Asked to
    turn a level hand so at once, OSC runs the wrist into its joint limits. Whether it turned
    so (where the probe finds no such path clear, the carry goes on as asked)."""
    arm = w.arm
    now = arm.mat
    if abs(float(wrap(np.array(heading(frame) - heading(now))))) <= LEVEL_TURN:
        return False
    poses = _turn_path(w, obj, target, frame)
    if poses is None:
        return False
    yield from move(arm, poses[0][0], now, CLOSE, tol=TOL_HOVER, max_steps=30)
    for pos, leg in poses[1:]:
        yield from move(arm, pos, leg, CLOSE, tol=TOL_HOVER, max_steps=TURN_STEPS)
    return True


def _turn_path(
    w: World, obj: str, target: np.ndarray, frame: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """Grip poses from straight above the hand to straight above ``target``, each of
    ``TURN_RISES`` higher in turn, along a straight joint-space path between postures the probe
    solves there, the end one from the reset posture (``TURN_LEG`` of the joint that turns most
    per leg): the first on which the robot and the held object are clear of everything at every
    leg; None where none is."""
    arm = w.arm
    for rise in TURN_RISES:
        high = np.array([0.0, 0.0, rise])
        start = w.solve(arm.pos + high, arm.mat)
        # the end as OSC would come to it (its null space pulls toward the reset posture)
        end = w.probe_now().solve(target + high, frame, w.home_q, rest=w.home_q)
        if start is None or end is None:
            continue
        legs = int(np.ceil(float(np.abs(end - start).max()) / TURN_LEG))
        path = [start + (end - start) * k / legs for k in range(legs + 1)]
        with w.holding(obj) as probe:
            if not any(probe.touches(q, ignore=w.bodies(obj), clearance=CLEARANCE) for q in path):
                return [probe.pose(q) for q in path]
    return None


def _above(w: World, above: np.ndarray, yaw: Orientation, target: str) -> Iterator[Action]:
    """To ``above`` the place (near the arm's full stretch, short of it first, then slowly);
    ValueError where the arm stops short of it: never set it down somewhere else."""
    arm = w.arm
    if arm.reach(above) > FAR_REACH:
        # near the arm's full stretch an overshoot straightens the elbow, and OSC cannot pull back
        # out of that: stop short, then come in slowly
        leg = above - arm.pos
        leg[2] = 0.0
        short = above - leg / max(float(np.linalg.norm(leg)), 1e-9) * min(
            FAR_SHORT, float(np.linalg.norm(leg))
        )
        yield from move(arm, short, yaw, CLOSE, tol=TOL_HOVER)
        yield from move(arm, above, yaw, CLOSE, tol=TOL_ALIGN, max_step=COME_IN_STEP, settle=True)
    else:
        yield from move(arm, above, yaw, CLOSE, tol=TOL_ALIGN, settle=True)
    short_by = float(np.linalg.norm(arm.pos - above))
    if short_by > MISSED:
        raise OptionError(f"the arm cannot get above the place on {target} (stopped {short_by:.2f} m short)")


def _place(w: World, obj: str, target: str) -> Iterator[Action]:
    """Carry the held object above the best release pose (`placing.choose`), turning the wrist on
    the way as it asks, lower it (under a roof: outside it, then in along the side), let go, rise."""
    arm, m, d = w.arm, w.model, w.data
    grip = arm.pos
    pts = w.points(obj)
    hang = pts[:, 2].min() - grip[2]  # how far the object hangs below the grip site
    _, box = placing.spots(w, target, obj)
    radius = float(np.abs(pts[:, :2] - np.array(d.xpos[w.body(obj)][:2])).max())
    levelled = placing.is_level(arm.mat)  # carried by a level side pinch (`_goes_in_level`)
    if levelled:  # a level hand's bar reaches out sideways at the object's height
        radius = max(radius, HAND_HALF_LENGTH)
    ignore = arm.bodies | w.bodies(obj)
    # carry high enough to clear whatever lies between here and anywhere on the target
    corners = np.array([box[0], box[1], [box[0][0], box[1][1]], [box[1][0], box[0][1]]])
    tops = [w.highest_between(grip[:2], c, radius, ignore, step=MAP_STEP) for c in corners]
    clear = max((t for t in tops if t is not None), default=grip[2])
    place = placing.choose(w, obj, target, max(grip[2], clear - hang + CARRY_CLEARANCE))
    travel = max(grip[2], place.grip[2] + ABOVE_PLACE, clear - hang + CARRY_CLEARANCE)
    # only what lies between here and the top of the way in matters: a searched way, or a level
    # hand's way in from the side (its turn on the way rises on a path the probe checks)
    if place.path or (place.side is not None and levelled):
        top = place.path[0][0] if place.path else place.way_in(0.0)[1]
        between = w.highest_between(grip[:2], top[:2], radius, ignore, step=MAP_STEP)
        travel = max(grip[2], top[2], (between if between is not None else grip[2]) - hang + CARRY_CLEARANCE)
    yaw = place.orientation
    way = place.way_in(travel)
    yield from rise_to(w.arm, travel, arm.mat if levelled else arm.yaw, CLOSE)  # the hand kept as it is
    above = way[0]
    # a level hand turning a long way to a way in from the side turns in legs (OSC strays),
    # straight to the start of the way in
    turned = False
    if levelled and place.side is not None and not place.path:
        turned = yield from _turning(w, obj, way[1], as_matrix(yaw))
    if not turned:
        yield from _above(w, above, yaw, target)
    if place.path:  # a way in found by search: slowly along it, leaning as it does, and back out
        poses = place.poses(travel)
        yield from move(
            arm, poses[1][0], poses[1][1], CLOSE, tol=TOL_CONTACT, max_step=STEP_CAREFUL, settle=True
        )
        for (a, turn_from), (b, frame) in itertools.pairwise(poses[1:]):
            if np.allclose(turn_from, frame):  # a straight run: straight along it
                yield from move(arm, b, frame, CLOSE, tol=PATH_TOL, max_step=PATH_MAX_STEP, max_steps=30)
                continue
            for point, lean in ways.dense([(a, turn_from), (b, frame)], PATH_STEP)[1:]:  # leaning evenly
                yield from move(
                    arm, point, lean, CLOSE, tol=PATH_TOL, max_step=PATH_MAX_STEP, max_steps=PATH_STEPS
                )
        yield from hold(arm, arm.pos, poses[-1][1], OPEN, 6)
        for point, frame in ways.way_out(w, poses[1:], RETREAT):  # it ends rising RETREAT
            yield from move(arm, point, frame, OPEN, tol=TOL_HOVER, max_step=STEP_CAREFUL)
        return
    if place.side is not None:  # under a roof: down outside it, in along the side, down to the release
        yield from move(arm, way[1], yaw, CLOSE, tol=TOL_TOUCH, max_step=STEP_CAREFUL, settle=True)
        # OSC holds a loaded hand a little low: the way in is aimed as far above as the hand
        # settled below the start of it (under a roof millimetres count)
        trim = np.array([0.0, 0.0, float(np.clip(way[1][2] - arm.pos[2], 0.0, MAX_TRIM))])
        for point in way[2:]:
            in_ = point + trim
            yield from move(
                arm, in_, yaw, CLOSE, tol=TOL_TOUCH, max_step=SIDE_STEP, max_steps=80, level_first=True
            )
        # a thing hanging upright from a handle comes in short of where it was planned: on in
        # after it (one that hangs tilted rights itself when let go, and its origin moves)
        short = float((place.spot - np.array(d.xpos[w.body(obj)][:2])) @ place.side[:2])
        upright = float(d.xmat[w.body(obj)][8]) > np.cos(UPRIGHT)
        if short > SHORT and upright:
            ahead = place.side * min(short + SHORT, placing.NUDGE)
            on_in = arm.pos + ahead
            yield from move(arm, on_in, yaw, CLOSE, tol=TOL_PRESS, max_step=SIDE_STEP, max_steps=NUDGE_STEPS)
        yield from hold(arm, arm.pos, yaw, OPEN, 6)
        for point in reversed(way[1:-1]):  # out the way it came
            yield from move(arm, point, yaw, OPEN, tol=TOL_HOVER, max_step=SIDE_STEP)
        yield from move(arm, arm.pos + np.array([0.0, 0.0, RETREAT]), yaw, OPEN, tol=TOL_FREE)
        return
    # the object may have turned or tilted in the fingers on the way: if, as it hangs now, it would
    # come down on something higher (a wall), shift it the least that clears that, else lower it
    # only to that
    origin = np.array(d.xpos[w.body(obj)])
    foot = placing.base(w.points(obj), origin)
    hmap = height_map(m, d, place.spot - SPOT_MAP, place.spot + SPOT_MAP, [], ignore)
    shift = placing.nudge(hmap, foot, place.spot, place.support)
    spot = place.spot
    if shift is not None and float(np.linalg.norm(shift)) > 0.0:
        over = np.array([*(place.spot + shift - origin[:2]), 0.0])
        yield from move(arm, arm.pos + over, yaw, CLOSE, tol=TOL_PRESS, max_steps=NUDGE_STEPS)
        spot = place.spot + (np.array(d.xpos[w.body(obj)][:2]) - origin[:2])  # as far as it went
    now = float(placing.support_under(hmap, foot, spot[None])[0])  # turned as it hangs now
    release_z = place.grip[2] + max(0.0, now - place.support)
    yield from move(
        arm, np.array([*arm.pos[:2], release_z]), yaw, CLOSE, tol=TOL_CONTACT, max_step=STEP_CAREFUL
    )
    # on down until it rests on something (a tall thin thing let go above its support tips over)
    for action in move(
        arm, arm.pos - np.array([0.0, 0.0, 2 * DROP]), yaw, CLOSE, tol=TOL_PINCH, max_step=STEP_CREEP
    ):
        if w.set_down(obj):
            break
        yield action
    yield from hold(arm, arm.pos, yaw, OPEN, 6)
    yield from move(arm, arm.pos + np.array([0.0, 0.0, RETREAT]), yaw, OPEN, tol=TOL_FREE)


def place_on(w: World, obj: str, support: str, *_: str) -> Iterator[Action]:
    """Put the held object on a support (an object, a fixture or a region)."""
    yield from _place(w, obj, support)


def place_in(w: World, obj: str, container: str, *_: str) -> Iterator[Action]:
    """Put the held object into a container region."""
    yield from _place(w, obj, container)


POLICIES: dict[str, Policy] = {
    "pick": pick,
    "place_on": place_on,
    "place_in": place_in,
    "push": push,
    "open": open_unit,
    "close": close_unit,
    "turn_on": turn_on,
    "turn_off": turn_off,
}
