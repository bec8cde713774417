"""Scene geometry read off a MuJoCo state: bodies' collision geoms, height maps by ray casting,
and top-down pinch grasps chosen from the height map (no per-object tables)."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

#: The Panda hand around its grip site (measured on robosuite's collision geoms), in metres.
HALF_OPEN = 0.04  # each finger's inner face from the centre, fully open
FINGER_DEPTH = 0.026  # a finger's extent along the closing direction
FINGER_WIDTH = 0.010  # a finger's half-width across it
TIP_BELOW_SITE = 0.009  # fingertips reach this far below the grip site
HAND_ABOVE_SITE = 0.031  # the hand's underside, above the grip site
HAND_HALF_LENGTH = 0.10  # the hand along the closing direction
HAND_HALF_WIDTH = 0.032  # and across it
CLEARANCE = 0.006  # kept between a finger and anything it must pass
SAMPLE = 0.004  # spacing of the points a finger's footprint is checked at
PER_YAW = 3  # grasp candidates kept per yaw
SPREAD = 0.015  # at least this far apart (m)
_GROUP0 = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)


def subtree(model: mujoco.MjModel, root: int) -> set[int]:
    """Body ``root`` and every body below it."""
    out = {root}
    for b in range(root + 1, model.nbody):
        if model.body_parentid[b] in out:
            out.add(b)
    return out


def collision_geoms(model: mujoco.MjModel, bodies: Collection[int]) -> np.ndarray:
    """The group-0 (colliding) geoms attached to ``bodies``."""
    mask = np.isin(model.geom_bodyid, list(bodies)) & (model.geom_group == 0)
    return np.flatnonzero(mask)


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


def height_map(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    lo: np.ndarray,
    hi: np.ndarray,
    mine: Collection[int],
    ignore: Collection[int],
    step: float = 0.004,
    top: float = 2.5,
) -> HeightMap:
    """Cast rays straight down over the box ``lo``–``hi`` (xy); geoms on bodies in ``ignore`` (the
    robot, a held object) are looked through. ``mine`` marks the geoms whose surface we want to know."""
    xs = np.arange(lo[0], hi[0] + step / 2, step)
    ys = np.arange(lo[1], hi[1] + step / 2, step)
    heights = np.full((len(xs), len(ys)), -np.inf)
    owned = np.zeros_like(heights, dtype=bool)
    mine_set, ignore_set = set(int(g) for g in mine), set(int(b) for b in ignore)
    alpha = model.geom_rgba[:, 3].copy()
    group = model.geom_group.copy()
    hidden = np.isin(model.geom_bodyid, list(ignore_set))
    # mj_ray skips transparent geoms (collision geoms often are) and geoms of disabled groups
    model.geom_rgba[:, 3] = 1.0
    model.geom_group[hidden] = 5
    try:
        down = np.array([0.0, 0.0, -1.0])
        hit = np.zeros(1, dtype=np.int32)
        for i, x in enumerate(xs):
            for j, y in enumerate(ys):
                dist = mujoco.mj_ray(model, data, np.array([x, y, top]), down, _GROUP0, 1, -1, hit)
                if dist >= 0:
                    heights[i, j] = top - dist
                    owned[i, j] = int(hit[0]) in mine_set
    finally:
        model.geom_rgba[:, 3] = alpha
        model.geom_group[:] = group
    return HeightMap(xs, ys, heights, owned)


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
    max_depth: float = 0.03,
    half_open: float = HALF_OPEN,
    yaws: Sequence[float] | None = None,
    clearance: float = CLEARANCE,
) -> Grasp:
    """The best top-down pinch of the chosen geoms on ``hmap`` (the first of `grasp_candidates`)."""
    found = grasp_candidates(hmap, center, floor, prefer_yaw, max_depth, half_open, yaws, clearance)
    if not found:
        raise ValueError("no top-down pinch fits the object")
    return found[0]


def grasp_candidates(
    hmap: HeightMap,
    center: np.ndarray,
    floor: float,
    prefer_yaw: float = 0.0,
    max_depth: float = 0.03,
    half_open: float = HALF_OPEN,
    yaws: Sequence[float] | None = None,
    clearance: float = CLEARANCE,
    per_yaw: int = PER_YAW,
) -> list[Grasp]:
    """Top-down pinches of the chosen geoms on ``hmap``, best first: fingers descend beside the
    object (clear of everything, above ``floor``), close across something of the object at that
    height. Scored by depth, closeness to ``center`` (the object's centre of mass) and to
    ``prefer_yaw``; the best ``per_yaw`` spots (at least ``SPREAD`` apart) of each yaw."""
    cells = np.stack(np.meshgrid(hmap.x, hmap.y, indexing="ij"), -1).reshape(-1, 2)
    own = hmap.mine.reshape(-1)
    if not own.any():
        raise ValueError("nothing of the object is visible from above")
    candidates = cells[own]
    s = np.arange(-half_open + 0.008, half_open - 0.007, 0.003)  # between the fingers
    # under a finger, with a margin on both sides, sampled no coarser than the height map so
    # that nothing thin slips between the samples
    f = np.arange(half_open - clearance, half_open + FINGER_DEPTH + clearance + 1e-9, SAMPLE)
    w = np.arange(-FINGER_WIDTH - clearance, FINGER_WIDTH + clearance + 1e-9, SAMPLE)
    hand = np.array(  # dense enough that a thin wall (a drawer side) is not missed
        [
            [a, b]
            for a in np.arange(-HAND_HALF_LENGTH, HAND_HALF_LENGTH + 1e-9, SAMPLE)
            for b in np.arange(-HAND_HALF_WIDTH, HAND_HALF_WIDTH + 1e-9, SAMPLE)
        ]
    )
    found: list[Grasp] = []
    for yaw in yaws if yaws is not None else np.arange(12) * np.pi / 12:
        d = np.array([np.cos(yaw), np.sin(yaw)])
        n = np.array([-d[1], d[0]])
        between = candidates[:, None, :] + s[None, :, None] * d  # (c, s, 2)
        h_between = hmap.at(between.reshape(-1, 2)).reshape(len(candidates), len(s))
        m_between = hmap.mine_at(between.reshape(-1, 2)).reshape(len(candidates), len(s))
        pads = (f[:, None, None] * d + w[None, :, None] * n).reshape(-1, 2)
        pad_pts = np.concatenate([pads, -pads])
        h_pad = hmap.at((candidates[:, None, :] + pad_pts[None]).reshape(-1, 2)).reshape(len(candidates), -1)
        pad_top = np.maximum(h_pad.max(1), floor)
        h_hand = hmap.at((candidates[:, None, :] + hand[None] @ np.stack([d, n])).reshape(-1, 2))
        hand_top = h_hand.reshape(len(candidates), -1).max(1)
        obj_top = np.where(m_between, h_between, -np.inf).max(1)
        # grip site height: max_depth below the object's top, but fingertips stay above the pads' ground
        # and the hand stays above whatever lies under it
        z = np.maximum.reduce(
            [obj_top - max_depth, pad_top + TIP_BELOW_SITE + 0.003, hand_top - HAND_ABOVE_SITE + 0.003]
        )
        depth = obj_top - z
        grasped = (m_between & (h_between > z[:, None] + 0.003)).sum(1)
        ok = (depth > 0.005) & (grasped > 0)
        if not ok.any():
            continue
        inside = m_between & (h_between > z[:, None])
        width = np.where(inside, s[None], -np.inf).max(1) - np.where(inside, s[None], np.inf).min(1)
        off = np.linalg.norm(candidates - center[:2], axis=1)
        turn = abs((yaw - prefer_yaw + np.pi / 2) % np.pi - np.pi / 2)
        score = np.where(ok, 10 * np.minimum(depth, 0.025) - 1.0 * off - 0.01 * turn, -np.inf)
        taken: list[np.ndarray] = []
        for i in np.argsort(-score):
            if not np.isfinite(score[i]) or len(taken) == per_yaw:
                break
            if any(np.linalg.norm(candidates[i] - t) < SPREAD for t in taken):
                continue
            taken.append(candidates[i])
            pos = np.array([*candidates[i], z[i]])
            found.append(Grasp(pos, float(yaw), float(depth[i]), float(width[i]), half_open, float(score[i])))
    found.sort(key=lambda g: -g.score)
    return found
