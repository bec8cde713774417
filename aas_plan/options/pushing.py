"""The push option: slide a thing too flat to pinch (a plate) along the table into a zone.

The closed fingers go down into the object from above, just behind its centre, and press
into it while they move: friction and the rim carry it. The way there is planned on a height
map of everything else (the object's disc kept off what lies on the table, the hand's bar off
anything taller, within the arm's reach); the fingers follow it waypoint by waypoint and, when
the object stops, they lift a little and press in again behind it (re-planning first if it
hardly moved since the last time).
"""

from __future__ import annotations

import itertools
from collections.abc import Generator, Iterator

import numpy as np
from scipy.ndimage import distance_transform_edt

from aas_plan.options.control import (
    CLOSE,
    STEP_CAREFUL,
    TOL_ALIGN,
    TOL_HOVER,
    TOL_SEAT,
    TOL_TOUCH,
    Action,
    move,
    nearest_yaw,
    rise_to,
)
from aas_plan.options.geometry import HAND_ABOVE_SITE, HAND_HALF_LENGTH, TIP_BELOW_SITE, HeightMap, height_map
from aas_plan.options.grasping import APPROACH, PASS_MARGIN, PASS_OVER, RETREAT
from aas_plan.options.world import World

BEHIND = 0.02  # the fingers go down this far behind the object's centre
LEAD = 0.03  # and are driven toward a point this far ahead of where they are
PRESS = 0.010  # this far below the surface they touch: the friction that carries the object
STEP = 0.04  # requested motion per step while pushing
AIM = 0.02  # aim this far inside the zone's edges
STOP = 0.012  # stop once the origin is this far inside them
SETTLE = 0.003  # or, if it will go no further, once it is this far inside
REACH = 0.68  # keep the path this close (m, horizontally) to the arm's base
REGRIPS = 4  # how often the fingers may press in again after the object stopped
LOW, TALL = 0.006, 0.045  # what the object would hit, what the hand would hit (above its surface)
MAP_STEP = 0.01  # cell size (m) of the height maps the push is planned on
MAP_MARGIN = 0.12  # and they span the start and the zone and this much past the object's disc (m)
PATH_SAMPLE = 0.01  # a planned way is checked at points this far apart (m)
LOW_CLEARANCE = 0.015  # the object's disc keeps this far off what lies on the surface (m)
TALL_CLEARANCE = 0.01  # and the hand's bar this far off anything taller (m)
OVERLAP_COST, REACH_COST = 10, 10  # cost per metre of overlap, and (times that) past the reach
VIA_GRID, AIM_GRID = 7, 5  # via points per side of the map, aims per side of the zone
SPOT_HALF = 0.01  # the object's surface at the spot is read this far round it (m)
SPOT_CELL = 0.005  # on a height map with cells this size (m)
TOUCH_ABOVE = 0.003  # the fingertips come down to this far above that surface, then press (m)
REPRESS_LIFT = 0.02  # to press in again the fingers lift this far and come over the spot this far up (m)
VIA_REACHED = 0.02  # a via point is reached where the object's origin comes this near it (m)
STOPPED = 0.002  # the object and the hand together moving less than this in a step are still (m)
STILL_STEPS = 5  # the object has stopped after more steps than this still
HARDLY = 0.015  # an object that moved less than this since the fingers pressed in hardly moved (m)


def _obstacle_distance(hmap: HeightMap, above: float) -> np.ndarray:
    """(nx, ny): each cell's distance (m) to the nearest cell higher than ``above`` (inf if none),
    by scipy's exact Euclidean distance transform on the map's grid."""
    blocked = hmap.height > above
    if not blocked.any():
        return np.full(hmap.height.shape, np.inf)
    step = [float(a[1] - a[0]) if len(a) > 1 else 1.0 for a in (hmap.x, hmap.y)]
    distance: np.ndarray = distance_transform_edt(~blocked, sampling=step)
    return distance


def _samples(a: np.ndarray, b: np.ndarray) -> int:
    """How many points sample the segment ``a``–``b`` every centimetre (both ends included)."""
    return max(int(np.linalg.norm(b - a) / PATH_SAMPLE), 1) + 1


def plan_push(
    hmap: HeightMap,
    start: np.ndarray,
    radius: float,
    surface: float,
    aims: np.ndarray,
    base: np.ndarray,
    reach: float = REACH,
) -> list[np.ndarray]:
    """Waypoints (xy of the object's origin, after ``start``) ending at one of ``aims``: a
    straight line or one detour through a 7×7 grid of via points, whichever keeps the object's
    disc (``radius``) off what lies on the ``surface``, the 20 cm hand off anything taller and
    the path within ``reach`` of ``base`` (or no further than it starts) at the least length.
    ``hmap`` must leave out the object itself and the robot."""
    # distances to the nearest obstacle, on the map's grid (read like heights: nearest cell)
    low = HeightMap(hmap.x, hmap.y, _obstacle_distance(hmap, surface + LOW), hmap.mine)
    tall = HeightMap(hmap.x, hmap.y, _obstacle_distance(hmap, surface + TALL), hmap.mine)
    limit = max(float(np.linalg.norm(start - base)), reach)

    def cost(way: list[np.ndarray]) -> float:
        """Length, plus 10 × the overlaps (m) summed over 1 cm samples, 100 × what lies beyond the reach."""
        legs = list(itertools.pairwise(way))
        s = np.concatenate([a + (b - a) * np.linspace(0, 1, _samples(a, b))[1:, None] for a, b in legs])
        hit = np.maximum(radius + LOW_CLEARANCE - low.at(s), 0).sum()
        hit += np.maximum(HAND_HALF_LENGTH + TALL_CLEARANCE - tall.at(s), 0).sum()
        hit += REACH_COST * np.maximum(np.linalg.norm(s - base, axis=1) - limit, 0).sum()
        return float(OVERLAP_COST * hit + sum(np.linalg.norm(b - a) for a, b in legs))

    lo = np.array([hmap.x[0], hmap.y[0]]) + radius
    hi = np.array([hmap.x[-1], hmap.y[-1]]) - radius
    grid = np.stack(np.meshgrid(*(np.linspace(lo[i], hi[i], VIA_GRID) for i in range(2)), indexing="ij"), -1)
    vias: list[np.ndarray | None] = [None, *grid.reshape(-1, 2)]
    ways = [[start, a] if v is None else [start, v, a] for a in aims for v in vias]
    best = min(ways, key=cost)
    return best[1:]


def _zone(w: World, zone: str) -> tuple[np.ndarray, np.ndarray]:
    """A zone's xy centre and half-size (TargetZones are axis-aligned boxes)."""
    site = w.site(zone)
    return np.array(w.data.site_xpos[site][:2]), np.array(w.model.site_size[site][:2])


def _path(w: World, obj: str, zone: str) -> list[np.ndarray]:
    """`plan_push` on the current state, aiming at a 5×5 grid over the zone's box kept ``AIM``
    inside its edges."""
    m, d, arm = w.model, w.data, w.arm
    start = np.array(d.xpos[w.body(obj)][:2])
    pts = w.points(obj)
    radius = float(np.linalg.norm(pts[:, :2] - start, axis=1).max())
    centre, half = _zone(w, zone)
    inner = np.maximum(half - AIM, 0.0)
    aims = np.stack(np.meshgrid(*(np.linspace(-r, r, AIM_GRID) for r in inner), indexing="ij"), -1).reshape(
        -1, 2
    )
    margin = radius + MAP_MARGIN
    lo, hi = np.minimum(start, centre - half) - margin, np.maximum(start, centre + half) + margin
    hmap = height_map(m, d, lo, hi, [], arm.bodies | w.bodies(obj), step=MAP_STEP)
    return plan_push(hmap, start, radius, float(pts[:, 2].min()), aims + centre, arm.base_xy)


def _press_in(
    w: World, obj: str, way: np.ndarray, approach: bool
) -> Generator[Action, None, tuple[float, float]]:
    """Put the closed fingers down into the object ``BEHIND`` its centre, seen from the next
    waypoint ``way``, closing across the way ahead; from high above on the first approach, else
    from just above. Returns the grip-site height to push at and the wrist yaw."""
    arm, m, d = w.arm, w.model, w.data
    p = np.array(d.xpos[w.body(obj)][:2])
    ahead = (way - p) / max(float(np.linalg.norm(way - p)), 1e-9)
    spot = p - ahead * BEHIND
    own = height_map(m, d, spot - SPOT_HALF, spot + SPOT_HALF, w.geoms(obj), arm.bodies, step=SPOT_CELL)
    z = float(own.at(spot[None])[0]) + TOUCH_ABOVE + TIP_BELOW_SITE
    yaw = nearest_yaw(float(np.arctan2(ahead[1], ahead[0])) + np.pi / 2, arm.yaw, arm)
    if approach:
        top = w.highest_between(arm.pos[:2], spot, PASS_MARGIN, arm.bodies, step=MAP_STEP)
        travel = max(z + APPROACH, (top if top is not None else z) - HAND_ABOVE_SITE + PASS_OVER)
        yield from rise_to(arm, travel, yaw, CLOSE)
        yield from move(arm, np.array([*spot, travel]), yaw, CLOSE, tol=TOL_ALIGN)
    else:
        yield from move(
            arm, arm.pos + np.array([0.0, 0.0, REPRESS_LIFT]), yaw, CLOSE, tol=TOL_TOUCH, max_steps=10
        )
        yield from move(arm, np.array([*spot, z + REPRESS_LIFT]), yaw, CLOSE, tol=TOL_TOUCH, max_steps=20)
    yield from move(arm, np.array([*spot, z]), yaw, CLOSE, tol=TOL_SEAT, max_step=STEP_CAREFUL, max_steps=30)
    return z, yaw


def push(w: World, obj: str, start: str, zone: str, *_: str) -> Iterator[Action]:
    """Slide ``obj`` from ``start`` into ``zone`` (see the module's docstring)."""
    arm, d = w.arm, w.data
    body = w.body(obj)
    centre, half = _zone(w, zone)

    def where() -> np.ndarray:
        return np.array(d.xpos[body][:2])

    def arrived(margin: float = STOP) -> bool:
        return bool(np.all(np.abs(where() - centre) < half - margin))

    way = _path(w, obj, zone)
    z, yaw = yield from _press_in(w, obj, way[0], approach=True)
    for attempt in range(REGRIPS + 1):
        began, still = where(), 0
        while not arrived() and still <= STILL_STEPS:
            p = where()
            if len(way) > 1 and np.linalg.norm(way[0] - p) < VIA_REACHED:
                way = way[1:]  # a via point reached: on to the next
            ahead = (way[0] - p) / max(float(np.linalg.norm(way[0] - p)), 1e-9)
            hand = arm.pos
            yield arm.action(np.array([*(p + ahead * (LEAD - BEHIND)), z - PRESS]), yaw, CLOSE, max_step=STEP)
            moved = float(np.linalg.norm(where() - p)) + float(np.linalg.norm(arm.pos - hand))
            still = still + 1 if moved < STOPPED else 0
        if arrived(SETTLE) or attempt == REGRIPS:
            break  # in, if not by much: pressing on would more likely jam what it pushes
        if float(np.linalg.norm(where() - began)) < HARDLY:
            way = _path(w, obj, zone)  # pressing in again did not help: the way may be blocked
        z, yaw = yield from _press_in(w, obj, way[0], approach=False)
    yield from move(arm, arm.pos + np.array([0.0, 0.0, RETREAT]), yaw, CLOSE, tol=TOL_HOVER, max_steps=20)
