"""Scene geometry read off a MuJoCo state: bodies' collision geoms, height maps by ray casting,
top-down pinch candidates from the height map (no per-object tables), and what the fingers of a
pinch would close on (rays across the pads)."""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.ndimage import maximum_filter

from aas_plan.errors import OptionError
from aas_plan.sim.mj import COLLIDING

#: The Panda hand around its grip site (measured on robosuite's collision geoms), in metres.
HALF_OPEN = 0.04  # each finger's inner face from the centre, fully open
FINGER_DEPTH = 0.026  # a finger's extent along the closing direction
FINGER_WIDTH = 0.010  # a finger's half-width across it
TIP_BELOW_SITE = 0.009  # fingertips reach this far below the grip site
HAND_ABOVE_SITE = 0.031  # the hand's underside, above the grip site
PAD_HEIGHTS = (-0.004, 0.006)  # where the finger pads press, above the grip site (m)
HAND_HALF_LENGTH = 0.10  # the hand along the closing direction
HAND_HALF_WIDTH = 0.032  # and across it
CLEARANCE = 0.006  # kept between a finger and anything it must pass
PER_YAW = 3  # grasp candidates kept per yaw
SQUARE = 0.02  # score per radian a pinch closes off square to an elongated object's sides
SPREAD = 0.015  # at least this far apart (m)
YAW_STEPS = 12  # yaws tried over a half turn when none are given
MAP_CELL = 0.004  # a height map's cell size (m)
RAY_TOP = 2.5  # rays down start this high (m), over everything in a scene
MAX_DEPTH = 0.03  # a pinch holds at most this far (m) below the object's top
MIN_DEPTH = 0.005  # and at least this far
DEPTH_CAP = 0.025  # a pinch deeper than this (m) scores no better
DEPTH_SCORE = 10  # score per metre of depth (up to ``DEPTH_CAP``)
TURN_SCORE = 0.01  # score per radian of wrist turn off the preferred yaw
#: Between the fingers the object is sampled every ``BETWEEN_STEP`` (m), from ``BETWEEN_START``
#: inside one finger's face to ``BETWEEN_END`` inside the other's.
BETWEEN_START, BETWEEN_END, BETWEEN_STEP = 0.008, 0.007, 0.003
GROUND_GAP = 0.003  # the fingertips and the hand stay this far (m) above what lies under them
GRASPED_ABOVE = 0.003  # a sample counts as grasped where the object stands this far (m) over the grip site
#: The geom groups `mujoco.mj_ray` sees: the colliding one only.
_RAY_GROUPS = np.array([g == COLLIDING for g in range(mujoco.mjNGROUP)], dtype=np.uint8)
#: A group no ray sees, where `rays` puts the geoms it ignores for a while.
_UNSEEN = mujoco.mjNGROUP - 1


def geom_points(model: mujoco.MjModel, data: mujoco.MjData, geoms: Collection[int]) -> np.ndarray:
    """World points spanning the geoms: mesh vertices, or the corners of each primitive's box."""
    pts = []
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    for g in geoms:
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = model.geom_dataid[g]
            start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
            local = np.asarray(model.mesh_vert[start : start + count], dtype=float)
        else:
            aabb = model.geom_aabb[g]
            local = aabb[:3] + corners * aabb[3:]
        pts.append(local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g])
    return np.concatenate(pts) if pts else np.zeros((0, 3))


@dataclass(frozen=True)
class HeightMap:
    """Top surface heights on a regular xy grid, and which of them belong to a chosen set of geoms."""

    x: np.ndarray  # (nx,) cell centres
    y: np.ndarray  # (ny,)
    height: np.ndarray  # (nx, ny) highest surface, robot and ignored geoms excluded
    mine: np.ndarray  # (nx, ny) bool: that surface belongs to the chosen geoms

    def at(self, xy: np.ndarray) -> np.ndarray:
        """Heights at world points ``xy`` (n, 2), nearest cell; off the map is -inf."""
        i = np.rint((xy[:, 0] - self.x[0]) / (self.x[1] - self.x[0])).astype(int)
        j = np.rint((xy[:, 1] - self.y[0]) / (self.y[1] - self.y[0])).astype(int)
        ok = (i >= 0) & (i < len(self.x)) & (j >= 0) & (j < len(self.y))
        out = np.full(len(xy), -np.inf)
        out[ok] = self.height[i[ok], j[ok]]
        return out

    def mine_at(self, xy: np.ndarray) -> np.ndarray:
        """Whether the surface at each point belongs to the chosen geoms."""
        i = np.rint((xy[:, 0] - self.x[0]) / (self.x[1] - self.x[0])).astype(int)
        j = np.rint((xy[:, 1] - self.y[0]) / (self.y[1] - self.y[0])).astype(int)
        ok = (i >= 0) & (i < len(self.x)) & (j >= 0) & (j < len(self.y))
        out = np.zeros(len(xy), dtype=bool)
        out[ok] = self.mine[i[ok], j[ok]]
        return out


def _axes(lo: np.ndarray, hi: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """The cell centres of a map over the box ``lo``–``hi`` (xy), ``step`` apart, ends included."""
    return np.arange(lo[0], hi[0] + step / 2, step), np.arange(lo[1], hi[1] + step / 2, step)


def _cast(
    model: mujoco.MjModel, data: mujoco.MjData, starts: np.ndarray, direction: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """`mujoco.mj_ray` (group 0) from each of ``starts`` (n, 3) along ``direction``: the distance
    to the first geom met (-1 where none is) and that geom; inside `rays`, which sets what counts."""
    dist = np.full(len(starts), -1.0)
    geom = np.full(len(starts), -1, dtype=int)
    hit = np.zeros(1, dtype=np.int32)
    way = np.asarray(direction, dtype=float)
    for k, start in enumerate(np.asarray(starts, dtype=float)):
        dist[k] = mujoco.mj_ray(model, data, start, way, _RAY_GROUPS, 1, -1, hit)
        geom[k] = int(hit[0])
    return dist, geom


def _grid(lo: np.ndarray, hi: np.ndarray, step: float, z: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cell centres of a map over ``lo``–``hi`` (`_axes`) and a start point at height ``z`` over
    each, in row order (n, 3)."""
    xs, ys = _axes(lo, hi, step)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return xs, ys, np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)


def height_map(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    lo: np.ndarray,
    hi: np.ndarray,
    mine: Collection[int],
    ignore: Collection[int],
    step: float = MAP_CELL,
    top: float = RAY_TOP,
) -> HeightMap:
    """Cast rays straight down over the box ``lo``–``hi`` (xy); geoms on bodies in ``ignore`` (the
    robot, a held object) are looked through. ``mine`` marks the geoms whose surface we want to know."""
    xs, ys, starts = _grid(lo, hi, step, top)
    with rays(model, ignore):
        dist, geom = _cast(model, data, starts, np.array([0.0, 0.0, -1.0]))
    hit = dist >= 0
    heights = np.where(hit, top - dist, -np.inf).reshape(len(xs), len(ys))
    owned = (hit & np.isin(geom, [int(g) for g in mine])).reshape(len(xs), len(ys))
    return HeightMap(xs, ys, heights, owned)


def floor_map(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    lo: np.ndarray,
    hi: np.ndarray,
    ignore: Collection[int],
    level: float,
    step: float = MAP_CELL,
) -> HeightMap:
    """What a thing let down from height ``level`` would come down on, under whatever is above
    it (a shelf's layer, the microwave's cavity, a drawer under the handles above it): rays down
    from ``level``, and where ``level`` lies inside a solid (a drawer's wall) the top of that."""
    xs, ys, starts = _grid(lo, hi, step, level)
    with rays(model, ignore):
        down, _ = _cast(model, data, starts, np.array([0.0, 0.0, -1.0]))
        rise, above = _cast(model, data, starts, np.array([0.0, 0.0, 1.0]))
    inside = np.array(
        [r >= 0 and _within(model, data, int(g), p) for r, g, p in zip(rise, above, starts, strict=True)],
        dtype=bool,
    )
    heights = np.where(inside, level + rise, level - down)
    heights = np.where(down >= 0, heights, -np.inf).reshape(len(xs), len(ys))
    return HeightMap(xs, ys, heights, np.zeros_like(heights, dtype=bool))


def headroom(
    model: mujoco.MjModel, data: mujoco.MjData, points: np.ndarray, ignore: Collection[int]
) -> np.ndarray:
    """How far (m) one can rise straight up from each world point before meeting something (a
    shelf's or the microwave's roof); inf where nothing is above."""
    return free_run(model, data, points, np.array([0.0, 0.0, 1.0]), ignore)


def free_run(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    points: np.ndarray,
    direction: np.ndarray,
    ignore: Collection[int],
) -> np.ndarray:
    """How far (m) one can go from each world point along ``direction`` (unit) before meeting
    something; inf where nothing is met."""
    with rays(model, ignore):
        starts = np.asarray(points, dtype=float).reshape(-1, 3)
        dist, _ = _cast(model, data, starts, np.asarray(direction, dtype=float))
    out: np.ndarray = np.where(dist >= 0, dist, np.inf)
    return out


def _within(model: mujoco.MjModel, data: mujoco.MjData, geom: int, point: np.ndarray) -> bool:
    """Whether ``point`` lies inside the geom's bounding box in its own frame (exact for boxes)."""
    aabb = model.geom_aabb[geom]
    local = data.geom_xmat[geom].reshape(3, 3).T @ (point - data.geom_xpos[geom]) - aabb[:3]
    return bool(np.all(np.abs(local) <= aabb[3:]))


@contextmanager
def rays(model: mujoco.MjModel, ignore: Collection[int]) -> Iterator[None]:
    """For a while, let `mujoco.mj_ray` (the colliding group only) see every colliding geom — it skips
    transparent ones, and collision geoms often are — but those on bodies in ``ignore``."""
    alpha = model.geom_rgba[:, 3].copy()
    group = model.geom_group.copy()
    model.geom_rgba[:, 3] = 1.0
    model.geom_group[np.isin(model.geom_bodyid, [int(b) for b in ignore])] = _UNSEEN
    try:
        yield
    finally:
        model.geom_rgba[:, 3] = alpha
        model.geom_group[:] = group


def bite(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geoms: Collection[int],
    pos: np.ndarray,
    frame: np.ndarray,
    half_open: float,
    ignore: Collection[int],
    pads: Sequence[float] = PAD_HEIGHTS,
) -> float:
    """How much of ``geoms`` the fingers would close on at a grasp (grip site ``pos``, ``frame``
    with its x axis the closing direction): rays cast from each open finger's face toward the
    other, at heights across the pads (``pads``, back from the site along the approach), must
    each meet the object first; the least the two rays leave between them (m; 0 where any ray
    meets air or something else). A height map sees only tops: under a bowl's wide lip there is
    nothing to pinch."""
    closing, approach = frame[:, 0], frame[:, 2]
    owned = set(int(g) for g in geoms)
    hit = np.zeros(1, dtype=np.int32)
    least = np.inf
    with rays(model, ignore):
        for up in pads:
            level = pos - approach * up
            reached = []
            for side in (1.0, -1.0):
                start = level + side * closing * half_open
                dist = mujoco.mj_ray(model, data, start, -side * closing, _RAY_GROUPS, 1, -1, hit)
                if dist < 0 or dist > 2 * half_open or int(hit[0]) not in owned:
                    return 0.0
                reached.append(dist)
            least = min(least, 2 * half_open - sum(reached))
    return float(max(least, 0.0))


@dataclass(frozen=True)
class Grasp:
    """A top-down pinch: grip-site position, yaw of the closing direction, how deep it holds, how
    wide a part the fingers close on, how far each finger stands open on the way down, and its
    score (higher is better)."""

    pos: np.ndarray
    yaw: float
    depth: float
    width: float
    half_open: float = HALF_OPEN
    score: float = 0.0


def plan_grasp(
    hmap: HeightMap,
    center: np.ndarray,
    floor: float,
    prefer_yaw: float = 0.0,
    max_depth: float = MAX_DEPTH,
    half_open: float = HALF_OPEN,
    yaws: Sequence[float] | None = None,
    clearance: float = CLEARANCE,
) -> Grasp:
    """The best top-down pinch of the chosen geoms on ``hmap`` (the first of `grasp_candidates`)."""
    found = grasp_candidates(hmap, center, floor, prefer_yaw, max_depth, (half_open,), yaws, clearance)
    if not found:
        raise OptionError("no top-down pinch fits the object")
    return found[0]


def rect_max(
    hmap: HeightMap, yaw: float, half_u: float, half_v: float
) -> tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]:
    """The highest surface over a rectangle turned to ``yaw`` (half-extents ``half_u`` along the
    yaw and ``half_v`` across it), for every centre at once: the map resampled on a grid turned so,
    then a separable max filter. Returns the filtered grid and a lookup from world xy (n, 2)."""
    step = float(hmap.x[1] - hmap.x[0])
    d = np.array([np.cos(yaw), np.sin(yaw)])
    n = np.array([-d[1], d[0]])
    centre = np.array([hmap.x.mean(), hmap.y.mean()])
    radius = 0.5 * float(np.hypot(np.ptp(hmap.x), np.ptp(hmap.y))) + max(half_u, half_v)
    ticks = np.arange(-radius, radius + step / 2, step)
    grid = centre + ticks[:, None, None] * d + ticks[None, :, None] * n
    heights = hmap.at(grid.reshape(-1, 2)).reshape(len(ticks), len(ticks))
    size = (2 * round(half_u / step) + 1, 2 * round(half_v / step) + 1)
    filtered = maximum_filter(heights, size=size, mode="constant", cval=-np.inf)

    def lookup(xy: np.ndarray) -> np.ndarray:
        rel = xy - centre
        i = np.clip(np.rint((rel @ d + radius) / step).astype(int), 0, len(ticks) - 1)
        j = np.clip(np.rint((rel @ n + radius) / step).astype(int), 0, len(ticks) - 1)
        out: np.ndarray = filtered[i, j]
        return out

    return filtered, lookup


def _principal_axis(points: np.ndarray) -> tuple[float, float]:
    """The direction (rad) of the longest extent of ``points`` (xy) and how elongated they are
    (0 round, toward 1 long and thin)."""
    cov = np.cov((points - points.mean(0)).T) if len(points) > 2 else np.eye(2)
    values, vectors = np.linalg.eigh(cov)
    major = vectors[:, 1]
    return float(np.arctan2(major[1], major[0])), float(1.0 - values[0] / max(values[1], 1e-12))


def grasp_candidates(
    hmap: HeightMap,
    center: np.ndarray,
    floor: float,
    prefer_yaw: float = 0.0,
    max_depth: float = MAX_DEPTH,
    openings: Sequence[float] = (HALF_OPEN,),
    yaws: Sequence[float] | None = None,
    clearance: float = CLEARANCE,
    per_yaw: int = PER_YAW,
    outward: bool = False,
) -> list[Grasp]:
    """Top-down pinches of the chosen geoms on ``hmap``, best first, for each finger opening in
    ``openings``: fingers descend beside the object (clear of everything, above ``floor``), close
    across something of the object at that height. Scored by depth, closeness to ``center`` (the
    object's centre of mass), closing square to its sides (when it is longer one way) and
    closeness to ``prefer_yaw`` (``outward``: far from ``center`` scores instead, a handle that
    stands out); the best ``per_yaw`` spots (at least
    ``SPREAD`` apart) of each yaw and opening. What lies under the hand and the fingers is read
    as the highest surface over each one's rectangle (`rect_max`), so nothing thin slips between."""
    cells = np.stack(np.meshgrid(hmap.x, hmap.y, indexing="ij"), -1).reshape(-1, 2)
    own = hmap.mine.reshape(-1)
    if not own.any():
        raise OptionError("nothing of the object is visible from above")
    candidates = cells[own]
    off = np.linalg.norm(candidates - center[:2], axis=1)
    axis, skew = _principal_axis(candidates)
    found: list[Grasp] = []
    for yaw in yaws if yaws is not None else np.arange(YAW_STEPS) * np.pi / YAW_STEPS:
        d = np.array([np.cos(yaw), np.sin(yaw)])
        _, hand_max = rect_max(hmap, float(yaw), HAND_HALF_LENGTH, HAND_HALF_WIDTH)
        _, pad_max = rect_max(hmap, float(yaw), FINGER_DEPTH / 2 + clearance, FINGER_WIDTH + clearance)
        hand_top = hand_max(candidates)
        turn = abs((yaw - prefer_yaw + np.pi / 2) % np.pi - np.pi / 2)
        for half_open in openings:
            # between the fingers
            s = np.arange(-half_open + BETWEEN_START, half_open - BETWEEN_END, BETWEEN_STEP)
            between = (candidates[:, None, :] + s[None, :, None] * d).reshape(-1, 2)
            h_between = hmap.at(between).reshape(len(candidates), len(s))
            m_between = hmap.mine_at(between).reshape(len(candidates), len(s))
            reach = (half_open + FINGER_DEPTH / 2) * d
            pad_top = np.maximum.reduce(
                [pad_max(candidates + reach), pad_max(candidates - reach), floor + 0 * off]
            )
            obj_top = np.where(m_between, h_between, -np.inf).max(1)
            # grip site height: max_depth below the object's top, but fingertips stay above the
            # pads' ground and the hand stays above whatever lies under it
            z = np.maximum.reduce(
                [
                    obj_top - max_depth,
                    pad_top + TIP_BELOW_SITE + GROUND_GAP,
                    hand_top - HAND_ABOVE_SITE + GROUND_GAP,
                ]
            )
            depth = obj_top - z
            grasped = (m_between & (h_between > z[:, None] + GRASPED_ABOVE)).sum(1)
            ok = (depth > MIN_DEPTH) & (grasped > 0)
            if not ok.any():
                continue
            inside = m_between & (h_between > z[:, None])
            width = np.where(inside, s[None], -np.inf).max(1) - np.where(inside, s[None], np.inf).min(1)
            # deep, near the centre of mass, square to the object's sides, little wrist turn
            square = SQUARE * skew * abs((yaw - axis + np.pi / 4) % (np.pi / 2) - np.pi / 4)
            # (and open wide on the way down: a narrower opening is for where a wide one misses)
            centred = off if outward else -off
            quality = (
                DEPTH_SCORE * np.minimum(depth, DEPTH_CAP) + centred - square - TURN_SCORE * turn + half_open
            )
            score = np.where(ok, quality, -np.inf)
            taken: list[np.ndarray] = []
            for i in np.argsort(-score):
                if not np.isfinite(score[i]) or len(taken) == per_yaw:
                    break
                if any(np.linalg.norm(candidates[i] - t) < SPREAD for t in taken):
                    continue
                taken.append(candidates[i])
                pos = np.array([*candidates[i], z[i]])
                grasp = Grasp(pos, float(yaw), float(depth[i]), float(width[i]), half_open, float(score[i]))
                found.append(grasp)
    found.sort(key=lambda g: -g.score)
    return found
