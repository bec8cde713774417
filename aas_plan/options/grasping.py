"""The top-down pinch every grasping policy shares: plan a grasp on the current height map,
go over whatever lies on the way, descend, close."""

from __future__ import annotations

import logging
from collections.abc import Generator

import numpy as np

from aas_plan.options.control import CLOSE, OPEN, Action, hold, move, nearest_yaw, rise_to, set_opening
from aas_plan.options.geometry import CLEARANCE, HAND_ABOVE_SITE, geom_points, height_map, plan_grasp
from aas_plan.options.world import World

log = logging.getLogger(__name__)

APPROACH = 0.06  # hover this far above what is to be grasped
RETREAT = 0.07  # rise this much after letting go
DESCENT = 0.015  # requested step (m) on the way down to a grasp: slow enough to stay on line


def pinch(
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
