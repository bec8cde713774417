"""Side pinches: the hand level, coming in along the table, its fingers closing level across a
standing thing (a bottle) at some height. Used where the thing must end up lying down (LIBERO's
In tests a tray's or a drawer's box, height included, and a standing bottle's origin is above
it): after the lift the hand turns down about its closing axis and the thing lies under it.
Candidates are approach directions round the object times grip heights, kept where the fingers
would close on it (rays across the pads) and the model lets the arm come in level to them."""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, replace

import numpy as np

from aas_plan.errors import OptionError
from aas_plan.options.control import (
    CLOSE,
    OPEN,
    TOL_CONTACT,
    TOL_HOVER,
    TOL_SEAT,
    Action,
    hold,
    level,
    move,
    rise_to,
    set_opening,
    wrap,
)
from aas_plan.options.geometry import HALF_OPEN, HAND_ABOVE_SITE, bite, geom_points
from aas_plan.options.grasping import APPROACH, ARM_CLEARANCE, MIN_BITE
from aas_plan.options.world import World

DIRECTIONS = 16  # approach directions tried round the object (and its own axes), those ahead first
ELONGATED = 2.0  # a section spread this many times more one way than across is a slab
HEIGHTS = (0.55, 0.7, 0.4)  # grip heights tried, as a share of the object's height above its foot
PADS = (-0.003, 0.003)  # where the pads must meet the object, back from the grip site (a thin handle)
FRONT = 0.015  # the part the hand meets first: this deep (m) along its approach
BAND = 0.02  # the object's extent across the fingers is read within this much (m) of the grip height
MARGIN = 0.012  # each finger stands this much (m) off the part it closes on, on the way in
BACK = 0.10  # the hand comes in level from this far (m) back along its approach
CHECKED = 48  # candidates checked on the model, best first (each is a few IK solves)
IN_STEP = 0.03  # requested step (m) coming in level to the grasp
CLEAR = 0.04  # lift this much (m) before turning the hand down: a long thing swings through below
REACHED = 0.012  # the hand stopped this far (m) short of the grasp: something is in the way
DEEP = HAND_ABOVE_SITE - 0.006  # the grip site at most this far (m) past the front: the palm stays off
PAD_BITE = 0.001  # taking the part the hand meets first, the pads start this far (m) inside its front
PROBE_STEP = 0.02  # the way in is checked on the model in straight steps of at most this (m)
# what lies on the way to the start is read this far (m) round it, on a height map this fine (m)
OVER_MARGIN, OVER_MAP_STEP = 0.1, 0.008
OVER_CLEARANCE = 0.1  # the hand goes over it this far (m) above
HALF_TURN = np.diag([-1.0, -1.0, 1.0])  # a grip frame turned half round about its approach
OPENING_SLACK = 0.001  # fingers opened less than full by more than this (m) are set before coming in


@dataclass(frozen=True)
class SidePinch:
    """A level pinch: grip-site position, the frame (`control.level`), each finger's opening."""

    pos: np.ndarray
    frame: np.ndarray
    half_open: float

    @property
    def turned(self) -> SidePinch:
        """The same pinch, the hand turned half round about its approach (the fingers are alike,
        and the arm reaches one of the two where it does not reach the other)."""
        return replace(self, frame=self.frame @ HALF_TURN)

    @property
    def start(self) -> np.ndarray:
        """Where the hand starts coming in level: ``BACK`` back along the approach."""
        out: np.ndarray = self.pos - self.frame[:, 2] * BACK
        return out


def _section(w: World, geoms: np.ndarray, z: float) -> np.ndarray:
    """Points spanning the object within ``BAND`` of height ``z``: of each geom that reaches
    there, its vertices in the band (a mesh) or all its corners (a box standing through it)."""
    out = []
    for g in geoms:
        pts = geom_points(w.model, w.data, [g])
        if pts[:, 2].max() < z - BAND or pts[:, 2].min() > z + BAND:
            continue
        inside = pts[np.abs(pts[:, 2] - z) < BAND]
        out.append(inside if len(inside) >= 3 else pts)
    return np.concatenate(out) if out else geom_points(w.model, w.data, geoms)


def _across(
    band: np.ndarray, along: np.ndarray, depth: float, closing: np.ndarray, approach: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The part of ``band`` the fingers close on with the grip site ``depth`` along the
    approach (what lies within ``FRONT`` past it), and the grip site's xy across its middle."""
    part = band[along < depth + FRONT]
    across = (part[:, :2].min(0) + part[:, :2].max(0)) / 2 @ closing
    return part, closing * across + approach * depth


def _turns(band: np.ndarray, away: float, own: bool = True) -> np.ndarray:
    """Approach directions (rad, from ``away``), nearest ``away`` first: ``DIRECTIONS`` round;
    with ``own``, a section longer one way than the other (``ELONGATED``: a slab) along and
    across its own axes first (its principal axes), which take it square to its faces."""
    turns = np.arange(DIRECTIONS) * 2 * np.pi / DIRECTIONS
    if not own:
        return _nearest_first(turns)
    flat = band[:, :2] - band[:, :2].mean(0)
    _, spread, axes = np.linalg.svd(flat, full_matrices=False)
    if len(spread) == 2 and spread[1] * ELONGATED < spread[0]:
        square = np.array([float(np.arctan2(v[1], v[0])) + k * np.pi for v in axes for k in (0, 1)]) - away
        return np.concatenate([_nearest_first(square), _nearest_first(turns)])
    return _nearest_first(turns)


def _nearest_first(turns: np.ndarray) -> np.ndarray:
    """``turns`` wrapped, the smallest first (ties in their order)."""
    wrapped = wrap(turns)
    out: np.ndarray = wrapped[np.argsort(np.abs(wrapped), kind="stable")]
    return out


def candidates(w: World, obj: str, heading: np.ndarray | None = None) -> list[SidePinch]:
    """Level pinches of ``obj`` whose fingers would close on it: approach directions nearest
    pointing away from the arm's base first, at each of ``HEIGHTS``. With ``heading`` (the way
    a level hand is to carry it in standing), nearest that, a slab along and across its own
    axes first, and as deep as the palm lets the fingers in where the middle is out of reach."""
    pts, geoms = w.points(obj), w.geoms(obj)
    lo, hi = pts.min(0), pts.max(0)
    ahead = (lo[:2] + hi[:2]) / 2 - w.arm.base_xy if heading is None else heading[:2]
    away = float(np.arctan2(ahead[1], ahead[0]))
    out = []
    for share in HEIGHTS:
        z = lo[2] + share * (hi[2] - lo[2])
        band = _section(w, geoms, z)
        centre = (band.min(0) + band.max(0)) / 2
        for turn in _turns(band, away, own=heading is not None):
            frame = level(away + float(turn))
            closing, approach = frame[:2, 0], frame[:2, 2]
            along = band[:, :2] @ approach
            # across the middle of it, as deep as the palm lets the fingers in (a slab too long
            # to take by its middle), or across what the hand meets first (a handle)
            parts = [(band, centre[:2])]
            if heading is not None and float(centre[:2] @ approach) > along.min() + DEEP:
                parts.append(_across(band, along, along.min() + DEEP, closing, approach))
            parts.append(_across(band, along, along.min() + PADS[1] + PAD_BITE, closing, approach))
            for part, pos_xy in parts:
                half = float(np.ptp(part[:, :2] @ closing)) / 2 + MARGIN
                if half > HALF_OPEN:
                    continue
                pos = np.array([*pos_xy, z])
                if bite(w.model, w.data, geoms, pos, frame, half, w.arm.bodies, PADS) >= MIN_BITE:
                    out.append(SidePinch(pos, frame, half))
    return out


def reachable(w: World, pinch: SidePinch, travel: float) -> bool:
    """On the model: the arm gets level above the start at height ``travel``, down to it and in
    to the grasp with the fingers open as the pinch has them, nothing of the robot touching
    anything on the way (the arm's links with ``ARM_CLEARANCE`` to spare)."""
    probe = w.probe_now()
    above = np.array([*pinch.start[:2], travel])
    first = w.solve(above, pinch.frame)
    if first is None:
        return False
    links = w.arm_links
    if probe.touches(first, pinch.half_open, clearance=ARM_CLEARANCE, geoms=links):
        return False
    way = [(pinch.start, pinch.frame), (pinch.pos, pinch.frame)]
    found = probe.free_path(way, first, pinch.half_open, step=PROBE_STEP, links=(links, ARM_CLEARANCE))
    return found is not None


def side_pinch(w: World, obj: str, heading: np.ndarray | None = None) -> Generator[Action, None, bool]:
    """Over whatever lies on the way, turn the hand level above the start of the best side
    pinch the model admits (approaching nearest ``heading``, if given), come down to it, in to
    the object, and close. False when the hand was stopped on the way in (the fingers did not
    close then); ValueError where the model admits none."""
    arm = w.arm
    hi = float(w.points(obj)[:, 2].max())
    travel = hi + APPROACH + HAND_ABOVE_SITE
    found = candidates(w, obj, heading)
    # carried level, each also with the hand turned half round (its reach there is narrow)
    tries = (q for p in found[:CHECKED] for q in ((p, p.turned) if heading is not None else (p,)))
    chosen = next((q for q in tries if reachable(w, q, travel)), None)
    if chosen is None:
        tried = min(len(found), CHECKED)
        raise OptionError(f"no side pinch of {obj} is clear by the model ({tried} of {len(found)} checked)")
    start, frame = chosen.start, chosen.frame
    highest = w.highest_between(arm.pos[:2], start[:2], OVER_MARGIN, arm.bodies, step=OVER_MAP_STEP)
    over = max(travel, highest + OVER_CLEARANCE if highest is not None else travel)
    yield from rise_to(arm, over, arm.yaw, OPEN)
    yield from move(arm, np.array([*start[:2], over]), frame, OPEN, tol=TOL_HOVER, max_steps=80)
    yield from move(arm, start, frame, OPEN, tol=TOL_CONTACT, settle=True)
    grip = OPEN
    if chosen.half_open < HALF_OPEN - OPENING_SLACK:
        yield from set_opening(arm, chosen.half_open, start, frame)
        grip = 0.0  # keep that opening on the way in
    yield from move(arm, chosen.pos, frame, grip, tol=TOL_SEAT, max_step=IN_STEP)
    if float(np.linalg.norm(arm.pos - chosen.pos)) > REACHED:
        return False
    yield from hold(arm, chosen.pos, frame, CLOSE, 8)
    return True
