"""One scripted policy per operator of Σ: generators of OSC_POSE actions whose targets are read
off the current state (geom, body and site poses, joint axes and LIBERO's joint thresholds),
never hard-coded coordinates. Picking and placing live here; pushing, drawers, doors and knobs
in their own modules."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from aas_plan.options.articulated import close_unit, open_unit, turn_off, turn_on
from aas_plan.options.control import CLOSE, OPEN, Action, hold, move, rise_to
from aas_plan.options.geometry import CLEARANCE, HeightMap, height_map
from aas_plan.options.grasping import APPROACH, RETREAT, pinch
from aas_plan.options.pushing import push
from aas_plan.options.world import World

Policy = Callable[..., Iterator[Action]]

LIFT = 0.15  # lift a grasped object this much: above On's 10 cm hover window over a table zone
DROP = 0.012  # release a carried object this far above its support
FAR_REACH = 0.65  # carrying to a grip point this far (m, horizontally) from the base, come in slowly


def pick(w: World, obj: str, *_: str) -> Iterator[Action]:
    """Approach above the object, descend, close, lift; if the hand was stopped on the way down,
    rise and try once more with a wider berth and the wrist turned the other way round."""
    arm = w.arm
    center = np.array(w.data.xipos[w.body(obj)])
    for attempt in range(2):
        # a retry turns the wrist the other way round: what stopped it may be the arm itself
        closed = yield from pinch(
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
    base = _base(pts, origin)
    bottom = pts[:, 2].min() - grip[2]  # how far the object hangs below the grip site
    candidates, box = _spots(w, target, obj)
    reach = np.abs(foot).max(0) + 0.02
    ignore = arm.bodies | w.bodies(obj)
    hmap = height_map(m, d, box[0] - reach, box[1] + reach, [], ignore)
    support = _support(hmap, base, candidates)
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
    # the object may have tilted in the fingers on the way: if, as it hangs now, it would come down
    # on something higher (a wall), choose the spot again with its footprint as it is
    now = _support(hmap, _base(w.points(obj), np.array(d.xpos[w.body(obj)])), candidates)
    if now[best] > support[best] + 0.005:
        best = int(np.argmin(now + score - support))
        grip_xy, release_z = candidates[best] - offset[:2], now[best] + DROP - bottom
        yield from move(arm, np.array([*grip_xy, travel]), yaw, CLOSE, tol=0.01, settle=True)
    yield from move(arm, np.array([*grip_xy, release_z]), yaw, CLOSE, tol=0.006, max_step=0.03)
    yield from hold(arm, arm.pos, yaw, OPEN, 6)
    yield from move(arm, arm.pos + np.array([0.0, 0.0, RETREAT]), yaw, OPEN, tol=0.02)


def _base(pts: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """What an object will stand on: a grid under its lowest centimetre, around its origin (xy)."""
    base: np.ndarray = _fill(pts[pts[:, 2] < pts[:, 2].min() + 0.01, :2]) - origin[:2]
    return base


def _support(hmap: HeightMap, base: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """For each candidate spot of the origin, the highest surface under ``base`` there."""
    return np.array([hmap.at(base + c).max() for c in candidates])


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
