"""Policies for articulated units: drawers slide open by their handle and shut by their front,
hinged doors swing, stove knobs twist; each drives its joint just past LIBERO's threshold."""

from __future__ import annotations

from collections.abc import Generator, Iterator

import numpy as np

from aas_plan.options.control import (
    CLOSE,
    OPEN,
    STEP_CAREFUL,
    STEP_SLOW,
    STEP_STEADY,
    TOL_ALIGN,
    TOL_CONTACT,
    TOL_FREE,
    TOL_HOME,
    TOL_HOVER,
    TOL_LINE_UP,
    TOL_PRESS,
    TOL_SEAT,
    TOL_TOUCH,
    Action,
    axis_rotation,
    hold,
    level,
    move,
    nearest_yaw,
    rise_to,
    rotation_error,
    top_down,
)
from aas_plan.options.geometry import geom_points
from aas_plan.options.grasping import ARM_CLEARANCE, RETREAT, pinch
from aas_plan.options.world import World
from aas_plan.sim.mj import free_joints, is_hinge, is_slide, subtree

PAST, PAST_ANGLE = 0.03, 0.25  # drive a slide (m) or hinge (rad) this far past LIBERO's threshold
JOINT_MARGIN = 1e-3  # a clipped goal stays this far (m or rad) inside the joint's range
TWIST_STEPS = 45  # frames a knob's twist may take
SWEEP = 6  # steps of a door's sweep round its hinge
SWEEP_START = 0.1  # the sweep's first step takes the door this share of its turn
PULL = 0.7  # a hinged door is pulled this share of the way open by its handle, then pushed
DOOR_STEP = 0.08  # a pulled door is carried round in steps of about this much (rad)
DOOR_REACH = 0.8  # a door is pushed round at this share of its free edge's distance from the hinge
DOOR_AHEAD = 0.05  # the pushing fingers stand this far (m) behind the door's face, on the side it leaves
DOOR_OVER = 0.03  # and come in with their tips this far (m) above the door's top
HANDLE_DEPTH = 0.008  # geoms within this (m) of the furthest count as the handle
HANDLE_BACK = 0.10  # a hand taking a handle head-on lines up this far (m) back from it along its approach
HANDLE_RISE = 0.05  # first rising to this far (m) above the handle
HANDLE_LEAVE = 0.06  # and backs off this far (m) out along the pull after letting go
LEANS = (0.0, 0.26, -0.26, 0.52, -0.52)  # how far (rad) a pushing hand may lean off the vertical
PITCHES = (0.0, 0.35, 0.7)  # how far (rad) a hand taking a handle head-on may tip down over it
DRAG_TILT = 0.5  # a hand dragging a handle it cannot take leans out this much (rad) off the vertical
DRAG_PRESS = 0.04  # and is sent this far (m) below the handle's top: pressed on it, friction pulls
DRAG_OVER = 0.025  # it comes over the handle this far (m) above its top
DRAG_FRONT, DRAG_ABOVE = 0.12, 0.1  # from this far (m) out in front of it, first this far (m) higher
DRAG_EXTRA = 0.02  # it drags the handle this much (m) further than the joint's travel
DRAG_RISE = 0.06  # then rises this far (m)
PUSH_CLEARANCE = 0.005  # the arm keeps this far from all but the moving part while it pushes (m)
PUSH_STANDOFF = 0.035  # a drawer's push starts this far (m) out from its front (and covers it again)
PUSH_HEIGHT = 0.006  # with the grip site this far (m) above the front's lowest point
PUSH_OVER = 0.10  # coming down from this far (m) above the start
PUSH_SHORT = 0.015  # the push's path is checked this far (m) short of its end
PUSH_BACK, PUSH_LIFT = 0.04, 0.03  # after the push the hand backs this far out (m) and rises this far (m)


def _goal_q(w: World, unit: str, joint: int, test: str, clip: bool = True) -> float:
    """A joint value just past LIBERO's threshold for ``test`` (e.g. q < -0.14 → -0.17), in range
    (unclipped: past the range's end too, for a knob that slips in the fingers as it is twisted)."""
    threshold = w.replay.thresholds(unit)[test]
    low, high = w.model.jnt_range[joint]
    past = PAST if is_slide(w.model, joint) else PAST_ANGLE  # metres or radians
    beyond = -past if threshold.op.startswith("<") else past
    if not clip:
        return float(threshold.value + beyond)
    return float(np.clip(threshold.value + beyond, low + JOINT_MARGIN, high - JOINT_MARGIN))


def _handle(w: World, joint: int, direction: np.ndarray) -> np.ndarray:
    """The geoms of the moving part that stand out furthest along ``direction`` (its handle)."""
    m, d = w.model, w.data
    geoms = w.part_geoms(joint)
    reach = np.array([(geom_points(m, d, [g]) @ direction).max() for g in geoms])
    handle: np.ndarray = geoms[reach > reach.max() - HANDLE_DEPTH]
    return handle


def _facing(out: np.ndarray, pitch: float = 0.0) -> list[np.ndarray]:
    """Grip-site frames taking a horizontal handle head-on, pointing along ``-out`` tipped
    ``pitch`` (rad) down, the fingers closing across the bar at 45° from the vertical (so the 20 cm
    hand spans only ±7 cm up and down, clear of the table and the handles above and below): the
    four such frames."""
    up = np.array([0.0, 0.0, 1.0])
    side = np.cross(up, -out)
    side /= np.linalg.norm(side)
    approach = -out / np.linalg.norm(out) * np.cos(pitch) - up * np.sin(pitch)
    lifted = np.cross(side, approach)  # square to the bar and the approach, upward
    frames = []
    for roll in (np.pi / 4, -np.pi / 4, 3 * np.pi / 4, -3 * np.pi / 4):
        closing = np.cos(roll) * lifted + np.sin(roll) * side
        frames.append(np.column_stack([closing, np.cross(approach, closing), approach]))
    return frames


def _handle_frame(
    w: World, joint: int, out: np.ndarray, centre: np.ndarray, travel: float
) -> np.ndarray | None:
    """How to take a drawer's handle: head-on or tipped down over it (a low drawer by the
    table), the first frame with which the model lets the open hand come in to the handle and
    pull it out ``travel`` touching neither the table nor any fixture but the handle (a thing
    in the way is nudged aside); nearest the hand's own frame first (a wrist turned far round
    does not always come to the frame it was sent to). None where the model admits none (a
    handle just above the table: every head-on hand meets the table)."""
    arm, m = w.arm, w.model
    part = subtree(m, int(m.jnt_bodyid[joint]))
    movable = {b for name in w.scene.objects for b in w.bodies(name)}
    handle = set(_handle(w, joint, out).tolist()) | set(np.flatnonzero(np.isin(m.geom_bodyid, list(movable))))
    links = w.arm_links
    tried: list[np.ndarray] = []
    for pitch in PITCHES:
        frames = sorted(_facing(out, pitch), key=lambda f: float(np.linalg.norm(rotation_error(f, arm.mat))))
        for frame in frames:
            tried.append(frame)
            probe = w.probe_now()
            back = centre - frame[:, 2] * HANDLE_BACK
            q = w.solve(back, frame)
            for k in range(1, 6):  # in to the handle: only the handle may be touched
                if q is None or any(t.other_geom not in handle for t in probe.touches(q)):
                    q = None
                    break
                q = probe.solve(back + (centre - back) * k / 5, frame, q)
            if q is None or any(t.other_geom not in handle for t in probe.touches(q)):
                continue
            way = [(centre + out * travel, frame)]
            if (
                probe.free_path(way, q, None, ignore=part | movable, links=(links, PUSH_CLEARANCE))
                is not None
            ):
                return frame
    return None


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
        facing = _handle_frame(w, joint, out, centre, travel)  # fingers above and below the handle
        if facing is None:
            yield from _drag(w, out, pts, travel)
            return
        yield from rise_to(w.arm, centre[2] + HANDLE_RISE, arm.yaw, OPEN)
        yield from move(arm, centre - facing[:, 2] * HANDLE_BACK, facing, OPEN, tol=TOL_LINE_UP)
        yield from move(arm, centre, facing, OPEN, tol=TOL_SEAT, max_step=STEP_CAREFUL)
        yield from hold(arm, centre, facing, CLOSE, 8)
        yield from move(arm, centre + out * travel, facing, CLOSE, tol=TOL_CONTACT, max_step=STEP_STEADY)
        yield from hold(arm, arm.pos, facing, OPEN, 6)
        yield from move(arm, arm.pos + out * HANDLE_LEAVE, facing, OPEN, tol=TOL_HOVER)
        # back toward the reset posture: the head-on grasp leaves the joints far from it
        down = nearest_yaw(float(np.arctan2(out[1], out[0])), arm.yaw, arm)
        yield from move(arm, w.home, down, OPEN, tol=TOL_HOME, max_steps=25)
    else:
        front = float((pts @ out).max())
        start = centre + out * (front - float(centre @ out) + PUSH_STANDOFF)
        start[2] = pts[:, 2].min() + PUSH_HEIGHT
        end = start - out * (travel + PUSH_STANDOFF)
        over = np.array([*start[:2], start[2] + PUSH_OVER])
        # checked short of the end, where the fingers come to the cabinet's face with the front
        frame = _push_frame(w, joint, out, [over, start, end + out * PUSH_SHORT])
        yield from rise_to(w.arm, over[2], frame, CLOSE)
        yield from move(arm, over, frame, CLOSE, tol=TOL_LINE_UP)
        yield from move(arm, start, frame, CLOSE, tol=TOL_TOUCH, max_step=STEP_STEADY)
        yield from move(arm, end, frame, CLOSE, tol=TOL_CONTACT, max_step=STEP_STEADY)
        yield from move(
            arm, arm.pos + out * PUSH_BACK + np.array([0, 0, PUSH_LIFT]), frame, CLOSE, tol=TOL_HOVER
        )


def _drag(w: World, out: np.ndarray, handle: np.ndarray, travel: float) -> Iterator[Action]:
    """Open a drawer no grasp of whose handle the model admits by friction: the closed fingers
    come in from the front over the handle, the hand leaning out (`DRAG_TILT`, its palm clear of
    the cabinet's face), press down on it (`DRAG_PRESS` below its top: OSC pushes that hard)
    and pull it out ``travel`` (a little more), then rise."""
    arm = w.arm
    along = np.cross([0.0, 0.0, 1.0], out)
    down = top_down(float(np.arctan2(along[1], along[0])))
    # of the two leans about the handle's length, the one with the palm out, the fingers toward the face
    leans = [axis_rotation(along / np.linalg.norm(along), a) @ down for a in (DRAG_TILT, -DRAG_TILT)]
    frame = min(leans, key=lambda f: float(f[:, 2] @ out))
    top = float(handle[:, 2].max())
    over = np.array([*((handle.min(0) + handle.max(0)) / 2)[:2], top + DRAG_OVER])
    front = over + out * DRAG_FRONT
    yield from rise_to(arm, front[2] + DRAG_ABOVE, frame, CLOSE)
    yield from move(arm, front + np.array([0.0, 0.0, DRAG_ABOVE]), frame, CLOSE, tol=TOL_LINE_UP)
    yield from move(arm, front, frame, CLOSE, tol=TOL_ALIGN)
    yield from move(arm, over, frame, CLOSE, tol=TOL_CONTACT, max_step=STEP_SLOW)
    pressed = np.array([*over[:2], top - DRAG_PRESS])
    yield from move(arm, pressed, frame, CLOSE, tol=TOL_PRESS, max_step=STEP_SLOW)
    yield from move(
        arm,
        pressed + out * (travel + DRAG_EXTRA),
        frame,
        CLOSE,
        tol=TOL_CONTACT,
        max_step=STEP_SLOW,
        max_steps=80,
    )
    yield from move(arm, arm.pos + np.array([0.0, 0.0, DRAG_RISE]), frame, CLOSE, tol=TOL_HOVER)


def _push_frame(w: World, joint: int, out: np.ndarray, way: list[np.ndarray]) -> np.ndarray:
    """How the closed fingers push a front along ``way`` (grip-site points): pointing down,
    across the push or along it, upright or leaning back off the front (the forearm kept off
    what stands above it), or level along the push; the first the model admits, touching nothing
    but the moving part and what rests on it (the arm's links ``ARM_CLEARANCE`` clear: OSC's
    posture strays from the probe's, and pushing low under a cabinet's top the forearm comes near
    it)."""
    arm = w.arm
    heading = float(np.arctan2(out[1], out[0]))
    side = np.cross(np.array([0.0, 0.0, 1.0]), out)
    side /= np.linalg.norm(side)
    upright = [top_down(nearest_yaw(heading + turn, arm.yaw, arm)) for turn in (np.pi / 2, 0.0)]
    frames: list[np.ndarray] = [axis_rotation(side, lean) @ f for lean in LEANS for f in upright]
    # last, the hand level, its fingertips first: all of it as low as the front (a bottom drawer
    # under the handles of the drawers above, where a hand pointing down meets them)
    frames.append(level(float(np.arctan2(-out[1], -out[0]))))
    part = subtree(w.model, int(w.model.jnt_bodyid[joint]))
    part |= _riding(w, part)
    probe = w.probe_now()
    links = (w.arm_links, ARM_CLEARANCE)
    for frame in frames:
        q = w.solve(way[0], frame)
        if q is None:
            continue
        path = [(p, frame) for p in way[1:]]
        if probe.free_path(path, q, 0.0, ignore=part, clearance=PUSH_CLEARANCE, links=links) is not None:
            return frame
    return frames[0]


def _riding(w: World, part: set[int]) -> set[int]:
    """The free bodies resting on ``part`` (a bowl in a drawer): they move with it, so a hand
    pushing the part on is not in their way."""
    m, d = w.model, w.data
    free = {int(m.jnt_bodyid[j]) for j in free_joints(m)}
    out: set[int] = set()
    for c in d.contact[: d.ncon]:
        a, b = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
        for mine, other in ((a, b), (b, a)):
            if mine in part and other in free:
                out |= subtree(m, other)
    return out


def _door(w: World, joint: int, goal: float) -> tuple[np.ndarray, np.ndarray, float]:
    """A hinged door's hinge (xy), its free edge's tip (xy, from the hinge) and the yaw change
    that takes it to joint value ``goal``."""
    hinge = np.array(w.data.xanchor[joint][:2])
    pts = geom_points(w.model, w.data, w.part_geoms(joint))
    radial = pts[:, :2] - hinge
    tip = radial[int(np.argmax(np.linalg.norm(radial, axis=1)))]
    return hinge, tip, _yaw_change(w, joint, goal)


def _yaw_change(w: World, joint: int, goal: float) -> float:
    """How far (rad, about the vertical) a door or knob on a hinge turns to reach ``goal``."""
    return (goal - w.joint_q(joint)) * float(np.sign(w.joint_axis(joint)[2]) or 1.0)


def _pull_open(w: World, joint: int, goal: float) -> Generator[Action, None, bool]:
    """Pull a hinged door part of the way open: pinch its handle from above and carry it round
    the hinge (the wrist turning with the door) through ``PULL`` of the turn, let go and rise.
    Further round, the handle (which stands out on the outside) leaves the arm's reach. False
    when the fingers could not close on the handle."""
    arm, m, d = w.arm, w.model, w.data
    hinge, tip, turn = _door(w, joint, goal)
    turn *= PULL
    away = np.sign(turn) * np.array([-tip[1], tip[0], 0.0]) / float(np.linalg.norm(tip))  # where it swings
    handle = _handle(w, joint, away)
    hp = geom_points(m, d, handle)
    closed = yield from pinch(w, handle, (hp.min(0) + hp.max(0)) / 2, then=turn)
    if not closed:
        return False
    start = arm.pos
    rel = start[:2] - hinge
    radius, angle0, yaw0 = float(np.linalg.norm(rel)), float(np.arctan2(rel[1], rel[0])), arm.yaw
    steps = max(int(abs(turn) / DOOR_STEP), 1)
    for frac in np.linspace(1.0 / steps, 1.0, steps):
        angle = angle0 + turn * frac
        target = np.array([*(hinge + radius * np.array([np.cos(angle), np.sin(angle)])), start[2]])
        yield from move(arm, target, yaw0 + turn * frac, CLOSE, tol=TOL_TOUCH, max_steps=6)
    yield from hold(arm, arm.pos, arm.yaw, OPEN, 6)
    yield from move(arm, arm.pos + np.array([0.0, 0.0, RETREAT]), arm.yaw, OPEN, tol=TOL_FREE)
    return True


def _push_round(w: World, joint: int, goal: float) -> Iterator[Action]:
    """Push a hinged door's free edge round the hinge with the closed fingers, from the side it
    must move away from, until the joint passes ``goal``'s side of LIBERO's threshold."""
    arm = w.arm
    hinge, tip, turn = _door(w, joint, goal)
    pts = geom_points(w.model, w.data, w.part_geoms(joint))
    radius = float(np.linalg.norm(tip)) * DOOR_REACH
    angle0 = float(np.arctan2(tip[1], tip[0]))
    z = float(pts[:, 2].min() + 0.5 * np.ptp(pts[:, 2]))
    ahead = -np.sign(turn) * DOOR_AHEAD  # stand behind the door's face, on the side it must move from

    def at(angle: float, offset: float) -> np.ndarray:
        r = np.array([np.cos(angle), np.sin(angle)])
        return np.array([*(hinge + radius * r + offset * np.array([-r[1], r[0]])), z])

    yaw = nearest_yaw(angle0, arm.yaw, arm)
    over = np.array([0.0, 0.0, float(pts[:, 2].max()) + DOOR_OVER - z])  # fingertips clear of the door's top
    yield from rise_to(w.arm, z + over[2], yaw, CLOSE)
    yield from move(arm, at(angle0, ahead) + over, yaw, CLOSE, tol=TOL_HOVER)
    yield from move(arm, at(angle0, ahead), yaw, CLOSE, tol=TOL_ALIGN)
    for frac in np.linspace(SWEEP_START, 1.0, SWEEP):
        angle = angle0 + turn * frac
        yield from move(
            arm, at(angle, 0.0), nearest_yaw(angle, arm.yaw, arm), CLOSE, tol=TOL_LINE_UP, max_steps=8
        )
    yield from move(arm, arm.pos + np.array([0, 0, RETREAT]), arm.yaw, CLOSE, tol=TOL_FREE)


def _swing(w: World, unit: str, opening: bool) -> Iterator[Action]:
    """Open a hinged door: pull it part of the way by its handle, then push it on from inside;
    close one by pushing its free edge round the hinge."""
    joint = w.joint(unit)
    goal = _goal_q(w, unit, joint, "open" if opening else "close")
    if opening and not (yield from _pull_open(w, joint, goal)):
        return  # the door is still shut: there is no inside to push from
    yield from _push_round(w, joint, goal)


def open_unit(w: World, unit: str, *_: str) -> Iterator[Action]:
    """Open a drawer (or a hinged door)."""
    hinged = is_hinge(w.model, w.joint(unit))
    yield from (_swing if hinged else _slide)(w, unit, True)


def close_unit(w: World, unit: str, *_: str) -> Iterator[Action]:
    """Close a drawer (or a hinged door)."""
    hinged = is_hinge(w.model, w.joint(unit))
    yield from (_swing if hinged else _slide)(w, unit, False)


def _turn(w: World, unit: str, on: bool) -> Iterator[Action]:
    """Pinch the knob and twist it about its axis just past LIBERO's threshold, then let go."""
    arm = w.arm
    joint = w.joint(unit)
    knob = w.part_geoms(joint)
    goal = _goal_q(w, unit, joint, "turnon" if on else "turnoff", clip=False)
    yield from pinch(w, knob, np.array(w.data.xanchor[joint]))
    twist = _yaw_change(w, joint, goal)
    yield from move(arm, arm.pos, arm.yaw + twist, CLOSE, tol=TOL_ALIGN, max_steps=TWIST_STEPS)
    yield from hold(arm, arm.pos, arm.yaw, OPEN, 5)
    yield from move(arm, arm.pos + np.array([0, 0, RETREAT]), arm.yaw, OPEN, tol=TOL_FREE)


def turn_on(w: World, unit: str, *_: str) -> Iterator[Action]:
    """Turn a stove knob on."""
    yield from _turn(w, unit, on=True)


def turn_off(w: World, unit: str, *_: str) -> Iterator[Action]:
    """Turn a stove knob off."""
    yield from _turn(w, unit, on=False)
