"""One scripted policy per operator of Σ: generators of OSC_POSE actions whose targets are read
off the current state (geom, body and site poses, joint axes and LIBERO's joint thresholds),
never hard-coded coordinates."""

from __future__ import annotations

import logging
from collections.abc import Callable, Generator, Iterator

import numpy as np

from aas_plan.options.control import (
    CLOSE,
    OPEN,
    Action,
    hold,
    move,
    nearest_yaw,
    rise_to,
    rotation_error,
    set_opening,
)
from aas_plan.options.geometry import (
    CLEARANCE,
    HAND_ABOVE_SITE,
    geom_points,
    height_map,
    plan_grasp,
)
from aas_plan.options.pushing import push
from aas_plan.options.world import World

Policy = Callable[..., Iterator[Action]]
log = logging.getLogger(__name__)

APPROACH = 0.06  # hover this far above what is to be grasped
LIFT = 0.15  # lift a grasped object this much: above On's 10 cm hover window over a table zone
RETREAT = 0.07  # rise this much after letting go
DESCENT = 0.015  # requested step (m) on the way down to a grasp: slow enough to stay on line
DROP = 0.012  # release a carried object this far above its support
PAST, PAST_ANGLE = 0.03, 0.25  # drive a slide (m) or hinge (rad) this far past LIBERO's threshold
FAR_REACH = 0.65  # carrying to a grip point this far (m, horizontally) from the base, come in slowly
SWEEP = 6  # steps of a door's sweep round its hinge
PULL = 0.7  # a hinged door is pulled this share of the way open by its handle, then pushed


def _pinch(
    w: World,
    geoms: np.ndarray,
    center: np.ndarray,
    half_open: float = 0.04,
    flip: bool = False,
    clearance: float = CLEARANCE,
    then: float = 0.0,
) -> Generator[Action, None, bool]:
    """Approach from above, descend and close the fingers on ``geoms`` (a grasp planned on the
    current height map, ``clearance`` kept round the fingers, the wrist left room to turn the
    yaw on by ``then``). False when the fingers were stopped on the way down (they did not close
    then)."""
    arm, m, d = w.arm, w.model, w.data
    pts = geom_points(m, d, geoms)
    lo, hi = pts.min(0), pts.max(0)
    hmap = height_map(m, d, lo - 0.11, hi + 0.11, geoms, arm.bodies, step=0.004)
    grasp = plan_grasp(
        hmap, center, lo[2] - 0.005, prefer_yaw=arm.yaw, half_open=half_open, clearance=clearance
    )
    yaw = nearest_yaw(grasp.yaw + (np.pi if flip else 0.0), arm.yaw, arm, then)
    log.debug("grasp at %s yaw %.2f depth %.3f width %.3f", grasp.pos.round(3), yaw, grasp.depth, grasp.width)
    above = np.array([*grasp.pos[:2], max(hi[2], grasp.pos[2]) + APPROACH])
    # on the way there the hand (a 20 cm bar above the grip site) must pass over everything
    start = arm.pos
    top = w.highest_between(start[:2], above[:2], 0.1, arm.bodies, step=0.008)
    travel = top - HAND_ABOVE_SITE + 0.02 if top is not None else 0.0
    if travel > above[2]:  # go over at that height, then straight down
        yield from rise_to(w.arm, travel, yaw, OPEN)
        yield from move(arm, np.array([*above[:2], travel]), yaw, OPEN, tol=0.015)
    yield from rise_to(w.arm, above[2], yaw, OPEN)
    yield from move(arm, above, yaw, OPEN, tol=0.006, settle=True)
    grip = OPEN
    if half_open < 0.039:
        yield from set_opening(arm, half_open, above, yaw)
        grip = 0.0  # keep that opening on the way down
    yield from move(arm, grasp.pos, yaw, grip, tol=0.005, max_step=DESCENT)
    if arm.pos[2] > grasp.pos[2] + 0.012:
        log.debug("stopped %.3f m above the grasp at %s", arm.pos[2] - grasp.pos[2], arm.pos.round(3))
        return False
    yield from hold(arm, grasp.pos, yaw, CLOSE, 8)
    return True


def pick(w: World, obj: str, *_: str) -> Iterator[Action]:
    """Approach above the object, descend, close, lift; if the hand was stopped on the way down,
    rise and try once more with a wider berth and the wrist turned the other way round."""
    arm = w.arm
    center = np.array(w.data.xipos[w.body(obj)])
    for attempt in range(2):
        # a retry turns the wrist the other way round: what stopped it may be the arm itself
        closed = yield from _pinch(
            w, w.geoms(obj), center, flip=attempt > 0, clearance=CLEARANCE * (1 + attempt)
        )
        if closed:
            w.held_offset[obj] = np.array(w.data.xpos[w.body(obj)]) - arm.pos
            break
        yield from move(arm, arm.pos + np.array([0.0, 0.0, APPROACH]), arm.yaw, OPEN, tol=0.02)
    yield from move(arm, arm.pos + np.array([0.0, 0.0, LIFT]), arm.yaw, CLOSE, tol=0.02)


def _spots(w: World, target: str, obj: str) -> tuple[np.ndarray, np.ndarray]:
    """Candidate xy for the held object's origin on or in ``target``, and the target's xy box:
    an object's or fixture's origin (LIBERO's On wants the origins within 3 cm), or a 5×5 grid
    over a region's box, kept off its edges by half the object."""
    if not w.is_region(target):
        c = np.array(w.data.xpos[w.body(target)][:2])
        return c[None], np.array([c - 0.01, c + 0.01])
    site = w.site(target)
    c = np.array(w.data.site_xpos[site])
    ext = np.abs(w.data.site_xmat[site].reshape(3, 3) @ w.model.site_size[site])
    obj_ext = np.ptp(w.points(obj)[:, :2], axis=0) / 2
    room = np.maximum(ext[:2] - np.minimum(obj_ext, ext[:2]) * 0.5 - 0.01, 0.0)
    grid = np.stack(np.meshgrid(*(np.linspace(-r, r, 5) for r in room), indexing="ij"), -1).reshape(-1, 2)
    return grid + c[:2], np.array([c[:2] - ext[:2], c[:2] + ext[:2]])


def _place(w: World, obj: str, target: str) -> Iterator[Action]:
    """Carry the held object above the lowest free spot of the target, lower it, let go, rise."""
    arm, m, d = w.arm, w.model, w.data
    yaw, grip = arm.yaw, arm.pos
    pts = w.points(obj)
    origin = np.array(d.xpos[w.body(obj)])
    foot = pts[:, :2] - origin[:2]  # the object's footprint around its origin
    base = _fill(pts[pts[:, 2] < pts[:, 2].min() + 0.01, :2]) - origin[:2]  # what it will stand on
    bottom = pts[:, 2].min() - grip[2]  # how far the object hangs below the grip site
    candidates, box = _spots(w, target, obj)
    reach = np.abs(foot).max(0) + 0.02
    ignore = arm.bodies | w.bodies(obj)
    hmap = height_map(m, d, box[0] - reach, box[1] + reach, [], ignore)
    support = np.array([hmap.at(base + c).max() for c in candidates])
    # the lowest free spot; among equals, the centre, unless the object takes more than half the
    # region: then an end of it (nearest where the object comes from), leaving room for another
    size = np.ptp(pts[:, :2], axis=0)
    crowded = bool(np.any(size > (box[1] - box[0]) / 2))
    from_centre = np.linalg.norm(candidates - box.mean(0), axis=1)
    from_origin = np.linalg.norm(candidates - origin[:2], axis=1)
    score = support + (0.1 * from_origin - 0.3 * from_centre if crowded else 0.3 * from_centre)
    best = int(np.argmin(score))
    offset = w.held_offset.get(obj, origin - grip)  # as the object lay when grasped
    grip_xy = candidates[best] - offset[:2]
    release_z = support[best] + DROP - bottom
    # carry high enough to clear whatever lies between here and there
    radius = float(np.abs(foot).max())
    top = w.highest_between(grip[:2], grip_xy, radius, ignore, step=0.02)
    clear = top if top is not None else support[best]
    travel = max(grip[2], release_z + 0.04, clear - bottom + 0.03)
    yield from rise_to(w.arm, travel, yaw, CLOSE)
    above = np.array([*grip_xy, travel])
    base_xy = np.array(d.xpos[m.body("robot0_base").id][:2])
    if np.linalg.norm(grip_xy - base_xy) > FAR_REACH:
        # near the arm's full stretch an overshoot straightens the elbow, and OSC cannot pull back
        # out of that: stop short, then come in slowly
        way = above - arm.pos
        way[2] = 0.0
        short = above - way / max(float(np.linalg.norm(way)), 1e-9) * min(0.06, float(np.linalg.norm(way)))
        yield from move(arm, short, yaw, CLOSE, tol=0.015)
        yield from move(arm, above, yaw, CLOSE, tol=0.01, max_step=0.015, settle=True)
    else:
        yield from move(arm, above, yaw, CLOSE, tol=0.01, settle=True)
    yield from move(arm, np.array([*grip_xy, release_z]), yaw, CLOSE, tol=0.006, max_step=0.03)
    yield from hold(arm, arm.pos, yaw, OPEN, 6)
    yield from move(arm, arm.pos + np.array([0.0, 0.0, RETREAT]), yaw, OPEN, tol=0.02)


def _fill(points: np.ndarray, step: float = 0.008) -> np.ndarray:
    """A grid over the xy box of ``points``: a mesh's few vertices would let a rim pass between them."""
    lo, hi = points.min(0), points.max(0)
    xs, ys = np.arange(lo[0], hi[0] + step, step), np.arange(lo[1], hi[1] + step, step)
    return np.stack(np.meshgrid(np.minimum(xs, hi[0]), np.minimum(ys, hi[1]), indexing="ij"), -1).reshape(
        -1, 2
    )


def place_on(w: World, obj: str, support: str, *_: str) -> Iterator[Action]:
    """Put the held object on a support (an object, a fixture or a region)."""
    yield from _place(w, obj, support)


def place_in(w: World, obj: str, container: str, *_: str) -> Iterator[Action]:
    """Put the held object into a container region."""
    yield from _place(w, obj, container)


def _goal_q(w: World, unit: str, joint: int, test: str) -> float:
    """A joint value just past LIBERO's threshold for ``test`` (e.g. q < -0.14 → -0.17), in range."""
    threshold = w.replay.thresholds(unit)[test]
    low, high = w.model.jnt_range[joint]
    past = PAST if w.model.jnt_type[joint] == 2 else PAST_ANGLE  # slide (m) or hinge (rad)
    beyond = -past if threshold.op.startswith("<") else past
    return float(np.clip(threshold.value + beyond, low + 1e-3, high - 1e-3))


def _handle(w: World, joint: int, direction: np.ndarray) -> np.ndarray:
    """The geoms of the moving part that stand out furthest along ``direction`` (its handle)."""
    m, d = w.model, w.data
    geoms = w.part_geoms(joint)
    reach = np.array([(geom_points(m, d, [g]) @ direction).max() for g in geoms])
    handle: np.ndarray = geoms[reach > reach.max() - 0.008]
    return handle


def _facing(out: np.ndarray, current: np.ndarray) -> np.ndarray:
    """The grip site's frame pointing along ``-out`` (head-on at a front), the fingers closing
    across a horizontal handle at 45° from the vertical (so the 20 cm hand spans only ±7 cm up
    and down, clear of the table and the handles above and below); of the four such frames,
    the one nearest the current orientation."""
    approach = -out / np.linalg.norm(out)
    up = np.array([0.0, 0.0, 1.0])
    side = np.cross(up, approach)
    side /= np.linalg.norm(side)
    frames = []
    for roll in (np.pi / 4, -np.pi / 4, 3 * np.pi / 4, -3 * np.pi / 4):
        closing = np.cos(roll) * up + np.sin(roll) * side
        frames.append(np.column_stack([closing, np.cross(approach, closing), approach]))
    return min(frames, key=lambda f: float(np.linalg.norm(rotation_error(f, current))))


def _slide(w: World, unit: str, opening: bool) -> Iterator[Action]:
    """Open: take the handle head-on and pull it along the joint; close: push the front back
    with the closed fingers. Either way, drive the joint just past LIBERO's threshold."""
    arm = w.arm
    joint = w.joint(unit)
    goal = _goal_q(w, unit, joint, "open" if opening else "close")
    q = w.joint_q(joint)
    axis = w.joint_axis(joint)
    axis[2] = 0.0
    axis /= np.linalg.norm(axis)
    out = axis * np.sign(goal - q) if opening else -axis * np.sign(goal - q)  # the way the front comes out
    pts = geom_points(w.model, w.data, _handle(w, joint, out))
    centre = (pts.min(0) + pts.max(0)) / 2
    travel = abs(goal - q)
    if opening:
        facing = _facing(out, arm.mat)  # fingers above and below the handle
        yield from rise_to(w.arm, centre[2] + 0.05, arm.yaw, OPEN)
        yield from move(arm, centre + out * 0.10, facing, OPEN, tol=0.012)
        yield from move(arm, centre, facing, OPEN, tol=0.005, max_step=0.03)
        yield from hold(arm, centre, facing, CLOSE, 8)
        yield from move(arm, centre + out * travel, facing, CLOSE, tol=0.006, max_step=0.04)
        yield from hold(arm, arm.pos, facing, OPEN, 6)
        yield from move(arm, arm.pos + out * 0.06, facing, OPEN, tol=0.015)
        # back toward the reset posture: the head-on grasp leaves the joints far from it
        down = nearest_yaw(float(np.arctan2(out[1], out[0])), arm.yaw, arm)
        yield from move(arm, w.home, down, OPEN, tol=0.05, max_steps=25)
    else:
        yaw = nearest_yaw(float(np.arctan2(out[1], out[0])) + np.pi / 2, arm.yaw, arm)
        front = float((pts @ out).max())
        start = centre + out * (front - float(centre @ out) + 0.035)
        start[2] = pts[:, 2].min() + 0.006
        yield from rise_to(w.arm, start[2] + 0.10, yaw, CLOSE)
        yield from move(arm, np.array([*start[:2], start[2] + 0.10]), yaw, CLOSE, tol=0.012)
        yield from move(arm, start, yaw, CLOSE, tol=0.008, max_step=0.04)
        yield from move(arm, start - out * (travel + 0.035), yaw, CLOSE, tol=0.006, max_step=0.04)
        yield from move(arm, arm.pos + out * 0.04 + np.array([0, 0, 0.03]), yaw, CLOSE, tol=0.015)


def _door(w: World, joint: int, goal: float) -> tuple[np.ndarray, np.ndarray, float]:
    """A hinged door's hinge (xy), its free edge's tip (xy, from the hinge) and the yaw change
    that takes it to joint value ``goal``."""
    hinge = np.array(w.data.xanchor[joint][:2])
    pts = geom_points(w.model, w.data, w.part_geoms(joint))
    radial = pts[:, :2] - hinge
    tip = radial[int(np.argmax(np.linalg.norm(radial, axis=1)))]
    turn = (goal - w.joint_q(joint)) * float(np.sign(w.joint_axis(joint)[2]) or 1.0)
    return hinge, tip, turn


def _pull_open(w: World, joint: int, goal: float) -> Iterator[Action]:
    """Pull a hinged door part of the way open: pinch its handle from above and carry it round
    the hinge (the wrist turning with the door) through ``PULL`` of the turn, let go and rise.
    Further round, the handle (which stands out on the outside) leaves the arm's reach."""
    arm, m, d = w.arm, w.model, w.data
    hinge, tip, turn = _door(w, joint, goal)
    turn *= PULL
    away = np.sign(turn) * np.array([-tip[1], tip[0], 0.0]) / float(np.linalg.norm(tip))  # where it swings
    handle = _handle(w, joint, away)
    hp = geom_points(m, d, handle)
    closed = yield from _pinch(w, handle, (hp.min(0) + hp.max(0)) / 2, then=turn)
    if not closed:
        return
    start = arm.pos
    rel = start[:2] - hinge
    radius, angle0, yaw0 = float(np.linalg.norm(rel)), float(np.arctan2(rel[1], rel[0])), arm.yaw
    steps = max(int(abs(turn) / 0.08), 1)
    for frac in np.linspace(1.0 / steps, 1.0, steps):
        angle = angle0 + turn * frac
        target = np.array([*(hinge + radius * np.array([np.cos(angle), np.sin(angle)])), start[2]])
        yield from move(arm, target, yaw0 + turn * frac, CLOSE, tol=0.008, max_steps=6)
    yield from hold(arm, arm.pos, arm.yaw, OPEN, 6)
    yield from move(arm, arm.pos + np.array([0.0, 0.0, RETREAT]), arm.yaw, OPEN, tol=0.02)


def _push_round(w: World, joint: int, goal: float) -> Iterator[Action]:
    """Push a hinged door's free edge round the hinge with the closed fingers, from the side it
    must move away from, until the joint passes ``goal``'s side of LIBERO's threshold."""
    arm = w.arm
    hinge, tip, turn = _door(w, joint, goal)
    pts = geom_points(w.model, w.data, w.part_geoms(joint))
    radius = float(np.linalg.norm(tip)) * 0.8
    angle0 = float(np.arctan2(tip[1], tip[0]))
    z = float(pts[:, 2].min() + 0.5 * np.ptp(pts[:, 2]))
    ahead = -np.sign(turn) * 0.05  # stand behind the door's face, on the side it must move from

    def at(angle: float, offset: float) -> np.ndarray:
        r = np.array([np.cos(angle), np.sin(angle)])
        return np.array([*(hinge + radius * r + offset * np.array([-r[1], r[0]])), z])

    yaw = nearest_yaw(angle0, arm.yaw, arm)
    over = np.array([0.0, 0.0, float(pts[:, 2].max()) + 0.03 - z])  # fingertips clear of the door's top
    yield from rise_to(w.arm, z + over[2], yaw, CLOSE)
    yield from move(arm, at(angle0, ahead) + over, yaw, CLOSE, tol=0.015)
    yield from move(arm, at(angle0, ahead), yaw, CLOSE, tol=0.01)
    for frac in np.linspace(0.1, 1.0, SWEEP):
        angle = angle0 + turn * frac
        yield from move(arm, at(angle, 0.0), nearest_yaw(angle, arm.yaw, arm), CLOSE, tol=0.012, max_steps=8)
    yield from move(arm, arm.pos + np.array([0, 0, RETREAT]), arm.yaw, CLOSE, tol=0.02)


def _swing(w: World, unit: str, opening: bool) -> Iterator[Action]:
    """Open a hinged door: pull it part of the way by its handle, then push it on from inside;
    close one by pushing its free edge round the hinge."""
    joint = w.joint(unit)
    goal = _goal_q(w, unit, joint, "open" if opening else "close")
    if opening:
        yield from _pull_open(w, joint, goal)
    yield from _push_round(w, joint, goal)


def open_unit(w: World, unit: str, *_: str) -> Iterator[Action]:
    """Open a drawer (or a hinged door)."""
    hinged = w.model.jnt_type[w.joint(unit)] == 3
    yield from (_swing if hinged else _slide)(w, unit, True)


def close_unit(w: World, unit: str, *_: str) -> Iterator[Action]:
    """Close a drawer (or a hinged door)."""
    hinged = w.model.jnt_type[w.joint(unit)] == 3
    yield from (_swing if hinged else _slide)(w, unit, False)


def _turn(w: World, unit: str, on: bool) -> Iterator[Action]:
    """Pinch the knob and twist it about its axis just past LIBERO's threshold, then let go."""
    arm = w.arm
    joint = w.joint(unit)
    knob = w.part_geoms(joint)
    goal = _goal_q(w, unit, joint, "turnon" if on else "turnoff")
    yield from _pinch(w, knob, np.array(w.data.xanchor[joint]))
    twist = (goal - w.joint_q(joint)) * float(np.sign(w.joint_axis(joint)[2]) or 1.0)
    yield from move(arm, arm.pos, arm.yaw + twist, CLOSE, tol=0.01, max_steps=30)
    yield from hold(arm, arm.pos, arm.yaw, OPEN, 5)
    yield from move(arm, arm.pos + np.array([0, 0, RETREAT]), arm.yaw, OPEN, tol=0.02)


def turn_on(w: World, unit: str, *_: str) -> Iterator[Action]:
    """Turn a stove knob on."""
    yield from _turn(w, unit, on=True)


def turn_off(w: World, unit: str, *_: str) -> Iterator[Action]:
    """Turn a stove knob off."""
    yield from _turn(w, unit, on=False)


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
