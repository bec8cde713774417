"""The pinch every grasping policy shares: candidates from the current height map, kept where
the fingers would close on the object (rays across the pads) and the model lets the arm come
down to them (the probe), upright or leaning; then go over whatever lies on the way, descend,
close."""

from __future__ import annotations

import logging
from collections.abc import Collection, Generator, Sequence
from dataclasses import replace

import mujoco
import numpy as np

from aas_plan.errors import OptionError
from aas_plan.options.control import (
    CLOSE,
    OPEN,
    TOL_CONTACT,
    TOL_HOVER,
    TOL_SEAT,
    Action,
    axis_rotation,
    hold,
    move,
    nearest_yaw,
    rise_to,
    set_opening,
    top_down,
)
from aas_plan.options.geometry import (
    CLEARANCE,
    DEPTH_CAP,
    DEPTH_SCORE,
    FINGER_WIDTH,
    HAND_ABOVE_SITE,
    MAP_CELL,
    MIN_DEPTH,
    RAY_TOP,
    Grasp,
    bite,
    geom_points,
    grasp_candidates,
    height_map,
)
from aas_plan.options.world import World

log = logging.getLogger(__name__)

APPROACH = 0.06  # hover this far above what is to be grasped
RETREAT = 0.07  # rise this much after letting go
DESCENT = 0.015  # requested step (m) on the way down to a grasp: slow enough to stay on line
OPENINGS = (0.04, 0.03, 0.022)  # finger openings (m, each from the centre) a pinch may descend with
CHECKED = 12  # grasp candidates checked on the model, best first, before the best is taken anyway
TILT_CHECKED = 8  # and of those, leaning at each tilt
MIN_BITE = 0.001  # the fingers must close on at least this much of the object at their pads (m)
ARM_CLEARANCE = 0.01  # the arm's links keep this far from everything on the way to a grasp (m)
OVERHANG = 0.04  # under an overhang (an open drawer), the object is looked at from this far above it (m)
MAP_MARGIN = 0.11  # the height map a grasp is planned on spans the object's box and this much round it (m)
FLOOR_BELOW = 0.005  # the fingers may go down to this far below the object's lowest point (m)
PROBE_STEP = 0.02  # poses checked on the model on the way down to a grasp, this far apart (m)
PASS_MARGIN = 0.1  # what the hand must pass over is read this far round its way there (m)
PASS_CELL = 0.008  # on a height map with cells this size (m)
PASS_OVER = 0.02  # the hand's underside passes this far over the highest thing on its way (m)
NARROW = 0.039  # an opening (m, from the centre) below this is set before the descent (fully open: 0.04)
STOPPED_ABOVE = 0.012  # the fingers were stopped on the way down when they end this far above the grasp (m)
CLOSE_STEPS = 8  # steps the pose is held while the fingers close
SEAT_STEP = 0.002  # a pinch whose pads meet air is raised along its approach in steps this long (m)


#: How a pinch may lean off the vertical when straight down is blocked (a bowl by a cabinet):
#: rotations about the grip frame's own y or x (closing) axis, the least first.
TILTS = tuple(
    axis_rotation(np.eye(3)[axis], angle)
    for angle in (0.26, -0.26, 0.52, -0.52, 0.79, -0.79)
    for axis in (1, 0)
)


def approach_start(grasp: Grasp, frame: np.ndarray, top: float) -> np.ndarray:
    """Where the descent to a grasp starts: back along the approach axis up to height ``top``."""
    approach = frame[:, 2]
    back = max(top - grasp.pos[2], APPROACH) / max(-float(approach[2]), 0.5)
    start: np.ndarray = grasp.pos - approach * back
    return start


def reachable(w: World, grasp: Grasp, frame: np.ndarray, top: float) -> bool:
    """Whether the arm can come down the approach axis from `approach_start` to the grasp in
    ``frame`` with the fingers open as the grasp has them, by the model: every pose on the way
    within reach and nothing of the robot touching anything (the arm's links with
    ``ARM_CLEARANCE`` to spare)."""
    opening = grasp.half_open
    probe = w.probe_now()
    start = w.solve(approach_start(grasp, frame, top), frame)
    if start is None:
        return False
    links = w.arm_links
    if probe.touches(start, opening, clearance=ARM_CLEARANCE, geoms=links):
        return False
    return (
        probe.free_path([(grasp.pos, frame)], start, opening, step=PROBE_STEP, links=(links, ARM_CLEARANCE))
        is not None
    )


def seated(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geoms: np.ndarray,
    grasp: Grasp,
    frame: np.ndarray,
    ignore: Collection[int] = (),
) -> Grasp | None:
    """``grasp`` in ``frame``, or raised back along its approach in ``SEAT_STEP`` steps (its
    depth and score less by as much) to where the fingers first close on the object (`bite`):
    a height map sees only tops, and under a thin part standing off the object (a pan's raised
    handle) is air. A grasp so raised holds a thin part: the fingers must close on it across the
    middle half of their pads' width too (not just past its end). None where no height down to
    ``MIN_DEPTH`` bites (``ignore``: bodies the rays pass through, the robot's)."""
    approach, across = frame[:, 2], frame[:, 1] * FINGER_WIDTH / 2

    def bites(pos: np.ndarray) -> bool:
        return bite(model, data, geoms, pos, frame, grasp.half_open, ignore) >= MIN_BITE

    if bites(grasp.pos):
        return grasp
    for up in np.arange(SEAT_STEP, grasp.depth - MIN_DEPTH, SEAT_STEP):
        pos = grasp.pos - approach * up
        if all(bites(pos + k * across) for k in (0, -1, 1)):
            depth = grasp.depth - up
            lost = DEPTH_SCORE * (min(grasp.depth, DEPTH_CAP) - min(depth, DEPTH_CAP))
            return replace(grasp, pos=pos, depth=float(depth), score=grasp.score - lost)
    return None


def _choose(
    w: World, geoms: np.ndarray, found: list[Grasp], yaws: list[float], top: float
) -> tuple[Grasp, np.ndarray]:
    """The best grasp whose fingers close on the object (`seated`, re-ranked by its score once
    seated) and that the model admits straight down; else, leaning, the best that it admits so;
    else the best by the height map."""
    upright = [top_down(y) for y in yaws]
    seats = [(i, seated(w.model, w.data, geoms, g, upright[i], w.arm.bodies)) for i, g in enumerate(found)]
    biting = [(i, g) for i, g in seats if g is not None]
    biting.sort(key=lambda t: -t[1].score)  # stable: ties keep the height map's order
    biting = biting[:CHECKED]
    if not biting:  # nothing bites by the rays (a thin part between them): the height map's best
        biting = [(i, found[i]) for i in range(min(CHECKED, len(found)))]
    for i, g in biting:
        if reachable(w, g, upright[i], top):
            return g, upright[i]
    for tilt in TILTS:
        for i, _ in biting[:TILT_CHECKED]:
            frame = upright[i] @ tilt
            leaning = seated(w.model, w.data, geoms, found[i], frame, w.arm.bodies)
            if leaning is not None and reachable(w, leaning, frame, top):
                return leaning, frame
    log.debug("no grasp of %d checked is clear by the model: taking the best as it is", len(biting))
    i, g = biting[0]
    return g, upright[i]


def pinch(
    w: World,
    geoms: np.ndarray,
    center: np.ndarray,
    openings: Sequence[float] = OPENINGS,
    flip: bool = False,
    clearance: float = CLEARANCE,
    then: float = 0.0,
    body: int | None = None,
    outward: bool = False,
) -> Generator[Action, None, bool]:
    """Approach from above, descend and close the fingers on ``geoms`` (a grasp planned on the
    current height map, ``clearance`` kept round the fingers, the wrist left room to turn the
    yaw on by ``then``). With the ``body`` the geoms belong to, a grasp already tried on it (in
    its own frame: it may have moved since) is not tried again. False when the fingers were
    stopped on the way down (they did not close then). ``outward``: far from ``center`` is better
    (the hand is to stay out of where the object goes)."""
    arm, m, d = w.arm, w.model, w.data
    pts = geom_points(m, d, geoms)
    lo, hi = pts.min(0), pts.max(0)
    found: list[Grasp] = []
    for top in (RAY_TOP, hi[2] + OVERHANG):  # and where nothing shows from above, from under what overhangs
        hmap = height_map(m, d, lo - MAP_MARGIN, hi + MAP_MARGIN, geoms, arm.bodies, step=MAP_CELL, top=top)
        found = grasp_candidates(
            hmap,
            center,
            lo[2] - FLOOR_BELOW,
            prefer_yaw=arm.yaw,
            openings=openings,
            clearance=clearance,
            outward=outward,
        )
        if found:
            break
    if body is not None:
        found = [g for g in found if not w.tried(body, g)] or found
    if not found:
        raise OptionError("no top-down pinch fits the object")
    top = max(hi[2], max(g.pos[2] for g in found[:CHECKED])) + APPROACH
    turned = [nearest_yaw(g.yaw + (np.pi if flip else 0.0), arm.yaw, arm, then) for g in found]
    grasp, frame = _choose(w, geoms, found, turned, top)
    if body is not None:
        w.remember(body, grasp)
    log.debug(
        "grasp at %s depth %.3f width %.3f frame %s", grasp.pos.round(3), grasp.depth, grasp.width, frame
    )
    above = approach_start(grasp, frame, max(hi[2], grasp.pos[2]) + APPROACH)
    # on the way there the hand (a 20 cm bar above the grip site) must pass over everything
    start = arm.pos
    highest = w.highest_between(start[:2], above[:2], PASS_MARGIN, arm.bodies, step=PASS_CELL)
    travel = highest - HAND_ABOVE_SITE + PASS_OVER if highest is not None else 0.0
    if travel > above[2]:  # go over at that height, then straight down
        yield from rise_to(w.arm, travel, frame, OPEN)
        yield from move(arm, np.array([*above[:2], travel]), frame, OPEN, tol=TOL_HOVER)
    yield from rise_to(w.arm, above[2], frame, OPEN)
    yield from move(arm, above, frame, OPEN, tol=TOL_CONTACT, settle=True)
    grip = OPEN
    if grasp.half_open < NARROW:
        yield from set_opening(arm, grasp.half_open, above, frame)
        grip = 0.0  # keep that opening on the way down
    yield from move(arm, grasp.pos, frame, grip, tol=TOL_SEAT, max_step=DESCENT)
    if arm.pos[2] > grasp.pos[2] + STOPPED_ABOVE:
        log.debug("stopped %.3f m above the grasp at %s", arm.pos[2] - grasp.pos[2], arm.pos.round(3))
        return False
    yield from hold(arm, grasp.pos, frame, CLOSE, CLOSE_STEPS)
    return True
