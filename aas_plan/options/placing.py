"""Where and how to put a held object down, chosen by sampling and checking on the model.

Candidates are spots for the object's origin (a grid over a region's box, or an object's or
fixture's origin) times turns of the wrist about the vertical. Each is judged by what its
footprint, turned so, would come down on (a height map of everything but the robot and the
object), by LIBERO's own In or On evaluated with the object's origin where it would come to
rest, and, best first, on the model: the arm, the hand and the held object at the release pose
and on the way down to it, clear of everything. A caddy's narrow compartment takes a book only
turned to it; an open drawer under an overhang only at its front; a basket a tall bottle only
where the hand clears the rim.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
from scipy.spatial import ConvexHull, Delaunay, QhullError

from aas_plan.errors import OptionError
from aas_plan.options import ways
from aas_plan.options.control import Orientation, as_matrix, axis_rotation, heading, top_down, wrap
from aas_plan.options.geometry import (
    HAND_ABOVE_SITE,
    HAND_HALF_LENGTH,
    HAND_HALF_WIDTH,
    HeightMap,
    floor_map,
    free_run,
    headroom,
    height_map,
    rect_max,
)
from aas_plan.options.world import World
from aas_plan.sim.frames import ON_Z_ABOVE

DROP = 0.012  # release a carried object this far above its support
#: under a roof, at most half what the object leaves of the room to it, and at least this (m)
MIN_DROP = 0.003
TURNS = np.arange(-12, 13) * np.pi / 12  # wrist turns tried (rad about the vertical)
TURN_COST = 0.01  # score per radian of wrist turn (a turn is taken only where it helps)
GRID = 5  # spots per side of a region's box
ROOF_GRID = 13  # and of a roofed one's, out to its edges
INSIDE = 0.004  # LIBERO's In/On must hold with this much to spare (m) where the object rests
CHECKED = 40  # candidates checked on the model, best first
CLEARANCE = 0.003  # the hand and the object keep this far from everything on the way down (m)
STEP = 0.03  # poses checked on the way down, this far apart (m)
WRIST_ROOM = 0.15  # a turn must leave the last joint this far inside its range (rad)
SIDE_ROOM = 0.03  # a side approach starts this far clear of the region and the object (m)
ROOFED = 0.1  # a region is under a roof where more of its box than this lies under something
COVERED = 0.01  # a cell is under a roof where seen from above it is this much (m) over its floor
COVER_COST = 0.05  # score per share of the object's outline under a roof (in along the side)
LIFTS = (0.0, 0.03, 0.06)  # a side way in runs this far (m) above the release, then down (a lip)
#: A held thing may sag this far (rad) in the fingers as it is carried in from the side: its far
#: side then drops by its reach from the grip site times this, and the way in runs high enough
#: (the least of ``LIFTS`` that does) for that to clear the support (a pan held by its handle).
SAG = 0.07
BAND = 0.01  # an object's outline is taken in bands this high (m) to see what each comes down on
TIPPED = 0.002  # a part above the foot landing this much (m) before the foot tilts the object
NUDGE = 0.02  # a held object that turned in the fingers is shifted at most this far (m) to fit
TILT_COST = 1.0  # score of a spot where the object would rest tilted (worse than any other)
LEAN_MIN, LEAN_MAX = 0.05, 0.5  # a held thing this far (rad) off upright is set upright by leaning
HAND_COST = 0.5  # and under a roof, of one where the hand over it would meet something (the roof)
SEARCHED = 6  # spots and turns (best first) a way in is searched for where no straight one is clear
FILL_STEP = 0.008  # an object's outline is filled with points this far apart (m)
NUDGE_STEP = 0.004  # a nudge is tried in steps this far (m)
TARGET_BOX = 0.01  # an object's or fixture's box, as a target: this far each side of its origin (m)
#: A region's spots keep ``EDGE_SHARE`` of the object's half-size and ``EDGE_ROOM`` (m) more off its edges.
EDGE_SHARE, EDGE_ROOM = 0.5, 0.01
MAP_REACH = 0.02  # the height map spans the target's box, the object's reach round its origin and this (m)
CAME_COST = 0.1  # crowded: score per metre from where the object comes from
SPREAD_COST = 0.3  # score per metre off the region's centre (crowded: taken off, an end is better)
ROOF_CELL = 0.01  # cell size (m) of the map a roof over a region is looked for on
RAY_LIFT = 0.002  # rays up to a roof start this far above the floor (m), added back to the headroom
WAY_OUT_STEP = 0.01  # a way out from under a roof is tried in steps this far (m)
LEVEL = 0.3  # a hand whose approach leans less than this (its z component) off the table plane is level
SIDE_REACH = 0.65  # a way in from the side runs within this far (m, horizontally) of the arm base if it can


@dataclass(frozen=True)
class Placement:
    """A release pose: the object's origin spot (xy), the wrist turn from now, the grip site's
    position and yaw at release, the surface under the object there, the score (lower is
    better), and, for a region covered from above (a shelf, the microwave), the horizontal
    direction the object comes in along (None: straight down), how far above the release and
    from how far back, whether it would rest tilted there (a rim on a wall), whether the spot is
    one of those out to a roofed region's edges (`spots`), tried after the others, how the hand
    leans (a rotation vector in its own frame) to set upright a thing hanging tilted in the fingers,
    and, for a way in found by search (`ways.search`), its grip poses from its top to the release."""

    spot: np.ndarray
    turn: float
    grip: np.ndarray
    yaw: float
    support: float
    score: float
    side: np.ndarray | None = None
    lift: float = 0.0
    out: float = 0.0
    tilted: bool = False
    edge: bool = False
    lean: np.ndarray = field(default_factory=lambda: np.zeros(3))
    path: tuple[tuple[np.ndarray, np.ndarray], ...] = ()
    frame: np.ndarray | None = None  # a level hand's frame at release (None: pointing down)

    @property
    def orientation(self) -> Orientation:
        """The grip site's orientation at release: pointing down at ``yaw``, turned by ``lean``
        (in the hand's frame) where that brings a held thing that hangs tilted upright; a level
        hand's ``frame``."""
        if self.frame is not None:
            return self.frame
        return self.yaw if not self.lean.any() else top_down(self.yaw) @ rotation(self.lean)

    def way_in(self, travel: float) -> list[np.ndarray]:
        """Grip-site points from above the way in to the release: straight down from ``travel``,
        or down outside the roof (``out`` back along ``side``), in ``lift`` above the release and
        down to it; or, searched, down to its top and along it."""
        if self.path:
            return [np.array([*self.path[0][0][:2], travel]), *(pos for pos, _ in self.path)]
        if self.side is None:
            return [np.array([*self.grip[:2], travel]), self.grip]
        high = self.grip + np.array([0.0, 0.0, self.lift])
        outside = high - self.side * self.out
        return [np.array([*outside[:2], travel]), outside, high] + ([self.grip] if self.lift > 0 else [])

    def poses(self, travel: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """`way_in` with the grip site's frame at each point (a searched way leans on the way)."""
        points = self.way_in(travel)
        if self.path:
            return [(points[0], self.path[0][1]), *self.path]
        frame = as_matrix(self.orientation)
        return [(p, frame) for p in points]


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _fill(points: np.ndarray, step: float = FILL_STEP) -> np.ndarray:
    """Points every ``step`` over the convex hull of ``points`` (xy): a mesh's few vertices would
    let a rim pass between them, and a box turned off the axes covers only part of its xy box."""
    lo, hi = points.min(0), points.max(0)
    xs, ys = np.arange(lo[0], hi[0] + step, step), np.arange(lo[1], hi[1] + step, step)
    grid = np.stack(np.meshgrid(np.minimum(xs, hi[0]), np.minimum(ys, hi[1]), indexing="ij"), -1).reshape(
        -1, 2
    )
    try:
        hull = points[ConvexHull(points).vertices]
        inside = Delaunay(hull).find_simplex(grid, tol=step / 2) >= 0
    except QhullError:  # all on a line (or one point): the points themselves and the way between
        a, b = points[np.argmin(points @ (hi - lo))], points[np.argmax(points @ (hi - lo))]
        n = max(2, int(np.linalg.norm(b - a) / step) + 1)
        return np.concatenate([points, a + (b - a) * np.linspace(0, 1, n)[:, None]])
    return np.concatenate([hull, grid[inside]])


def base(pts: np.ndarray, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What of an object can come down on something: its outline (xy, around its origin) in
    bands ``BAND`` high from its lowest point up, each point with its band's height over that
    point. A bowl's rim is wider than its foot and a wall under the rim holds it up as well."""
    low = float(pts[:, 2].min())
    outline, over = [], []
    for k in range(int(np.ptp(pts[:, 2]) / BAND) + 1):
        band = pts[(pts[:, 2] >= low + k * BAND) & (pts[:, 2] < low + (k + 1) * BAND)]
        if len(band):
            xy = _fill(band[:, :2]) - origin[:2]
            outline.append(xy)
            over.append(np.full(len(xy), float(band[:, 2].min()) - low))
    return np.concatenate(outline), np.concatenate(over)


def support_under(hmap: HeightMap, foot: tuple[np.ndarray, np.ndarray], spots: np.ndarray) -> np.ndarray:
    """For each spot of the origin, the height the object's lowest point comes to rest at, let
    down straight with ``foot`` (`base`, already turned) there."""
    xy, over = foot
    under = hmap.at((spots[:, None, :] + xy[None]).reshape(-1, 2)).reshape(len(spots), len(xy))
    out: np.ndarray = (under - over[None]).max(1)
    return out


def nudge(
    hmap: HeightMap, foot: tuple[np.ndarray, np.ndarray], spot: np.ndarray, support: float
) -> np.ndarray | None:
    """The least xy shift of ``spot`` (within ``NUDGE``, in 4 mm steps) at which ``foot`` (as the
    object hangs now) comes down no higher than ``support``: zero where it already does, None
    where no shift within reach does (a held object turned in the fingers meets a wall)."""
    steps = np.arange(-NUDGE, NUDGE + 1e-9, NUDGE_STEP)
    grid = np.stack(np.meshgrid(steps, steps, indexing="ij"), -1).reshape(-1, 2)
    grid = grid[np.argsort(np.linalg.norm(grid, axis=1), kind="stable")]
    ok = support_under(hmap, foot, spot[None] + grid) <= support + TIPPED
    return grid[int(np.argmax(ok))] if ok.any() else None


def foot_rest(hmap: HeightMap, foot: tuple[np.ndarray, np.ndarray], spots: np.ndarray) -> np.ndarray:
    """For each spot, where the lowest band of a `base` outline alone (the part the object
    stands on) would come to rest."""
    xy, over = foot
    return support_under(hmap, (xy[over == 0.0], over[over == 0.0]), spots)


def tipped(
    hmap: HeightMap,
    foot: tuple[np.ndarray, np.ndarray],
    spots: np.ndarray,
    rest: np.ndarray | None = None,
    flat: np.ndarray | None = None,
) -> np.ndarray:
    """For each spot, whether a part above the object's foot would come down on something first
    (a rim on a wall): the object would rest tilted there. ``rest`` and ``flat``: `support_under`
    and `foot_rest` on ``hmap``, where the caller has them already."""
    if rest is None:
        rest = support_under(hmap, foot, spots)
    if flat is None:
        flat = foot_rest(hmap, foot, spots)
    out: np.ndarray = rest > flat + TIPPED
    return out


def spots(w: World, target: str, obj: str, edges: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Candidate xy for the held object's origin on or in ``target``, and the target's xy box:
    an object's or fixture's origin (LIBERO's On wants the origins within 3 cm), or a grid over a
    region's box, kept off its edges by half the object (with ``edges``, a finer grid out to
    them: under a roof the object may go in only as far as keeps the hand outside)."""
    if not w.is_region(target):
        c = np.array(w.data.xpos[w.body(target)][:2])
        return c[None], np.array([c - TARGET_BOX, c + TARGET_BOX])
    site = w.site(target)
    c = np.array(w.data.site_xpos[site])
    ext = np.abs(w.data.site_xmat[site].reshape(3, 3) @ w.model.site_size[site])
    obj_ext = np.ptp(w.points(obj)[:, :2], axis=0) / 2
    room = np.maximum(
        ext[:2] - (INSIDE if edges else np.minimum(obj_ext, ext[:2]) * EDGE_SHARE + EDGE_ROOM), 0.0
    )
    axes = (np.linspace(-r, r, ROOF_GRID if edges else GRID) for r in room)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 2)
    return grid + c[:2], np.array([c[:2] - ext[:2], c[:2] + ext[:2]])


def _turns(w: World) -> np.ndarray:
    """Wrist turns (about the vertical) the last joint has room for."""
    arm = w.arm
    if arm.wrist_qpos < 0:
        return TURNS
    q = float(w.data.qpos[arm.wrist_qpos])
    low, high = arm.wrist_range
    # turning the yaw up turns the wrist joint down (see `nearest_yaw`)
    ok = (q - TURNS > low + WRIST_ROOM) & (q - TURNS < high - WRIST_ROOM)
    turns: np.ndarray = TURNS[ok]
    return turns


def _holds_there(w: World, obj: str, target: str, origin: np.ndarray) -> bool:
    """Whether LIBERO's In (a container) or On (a support region) holds, with ``INSIDE`` to
    spare, for the object's origin at ``origin`` (on the replay, whose state the caller set);
    True for an object or fixture (the spot is its origin)."""
    if not w.is_region(target):
        return True
    rp = w.replay
    adr = w.model.jnt_qposadr[w.model.body_jntadr[w.body(obj)]]
    inside = ("container", target) in w.problem.init
    rp.data.qpos[adr : adr + 3] = origin
    if not inside:
        # On: the object rests on the surface by construction, and LIBERO's window over it leaves
        # a few millimetres below (a bowl's origin sits at its very bottom): judge x and y only
        site = w.site(target)
        centre, rot = w.data.site_xpos[site], w.data.site_xmat[site].reshape(3, 3)
        local = rot @ (origin - centre)  # LIBERO's own (site_xmat times the offset)
        local[2] = w.model.site_size[site][2] + ON_Z_ABOVE / 2
        rp.data.qpos[adr : adr + 3] = centre + rot.T @ local
    mujoco.mj_kinematics(rp.model, rp.data)
    margin = rp.margin("in" if inside else "on", obj, target)
    return margin is not None and margin > INSIDE


def stands_in(w: World, obj: str, target: str) -> bool:
    """Whether some spot of ``target`` holds ``obj`` by LIBERO's test standing upright as it stands
    now (`candidates`). True for a target that is not a container region, whose test leaves the
    height alone."""
    if not w.is_region(target) or ("container", target) not in w.problem.init:
        return True
    return any(not p.tilted for p in candidates(w, obj, target, stop_at_upright=True))


def candidates(
    w: World, obj: str, target: str, hmap: HeightMap | None = None, stop_at_upright: bool = False
) -> list[Placement]:
    """Every spot × wrist turn where the object would rest inside the target by LIBERO's test,
    lowest support first, a spot where it would rest tilted last (among equals the centre, or,
    when the object takes more than half the region, an end of it nearest where it comes from:
    room is left for another). Under a roof, ways in from the side at each of ``LIFTS`` (`SAG`). With
    ``stop_at_upright``, only the first found where it would rest upright, if any (`stands_in`)."""
    arm, d = w.arm, w.data
    grip, yaw, hand = arm.pos, arm.yaw, arm.mat
    levelled = is_level(hand)  # a level hand comes in along its approach, trailing the object
    pts = w.points(obj)
    origin = np.array(d.xpos[w.body(obj)])
    foot = base(pts, origin)
    above_bottom = origin[2] - pts[:, 2].min()  # the origin's height over the object's lowest point
    hang = pts[:, 2].min() - grip[2]  # how far the object hangs below the grip site
    where, box = spots(w, target, obj)
    reach = np.abs(pts[:, :2] - origin[:2]).max(0) + MAP_REACH
    ignore = arm.bodies | w.bodies(obj)
    if hmap is None:
        hmap = height_map(w.model, d, box[0] - reach, box[1] + reach, [], ignore)
    inner, hidden = _roof(w, target, box, reach, hmap, ignore) or (None, None)
    plain = len(where)  # spots past these are out to the edges, tried after them
    lean = np.zeros(3)
    if hidden is not None:  # the object may go in only as far as keeps the hand out
        where = np.concatenate([where, spots(w, target, obj, edges=True)[0]])
    if hidden is not None and not levelled:
        # a thing hanging tilted (a mug from its handle) reaches in short: the hand leans to set it
        # upright, and it is judged as it will then hang
        lean = upright_lean(arm.mat, np.array(d.xmat[w.body(obj)]).reshape(3, 3)[:, 2])
        if lean.any():
            turn_to = arm.mat @ rotation(lean) @ arm.mat.T
            pts = grip + (pts - grip) @ turn_to.T
            origin = grip + turn_to @ (origin - grip)
            foot = base(pts, origin)
            hang = pts[:, 2].min() - grip[2]
            above_bottom = origin[2] - pts[:, 2].min()
    drop = DROP
    roof = None if hidden is None else under_roof(w, obj, target)
    if roof is not None:  # a book standing nearly as tall as the shelf's layer may go in low (`_Fits`)
        drop = float(np.clip((roof[0] - np.ptp(pts[:, 2])) / 2, MIN_DROP, DROP))
    offset = w.held_offset.get(obj, origin - grip)  # as the object lay when grasped
    size = np.ptp(pts[:, :2], axis=0)
    crowded = bool(np.any(size > (box[1] - box[0]) / 2))
    # among equals the centre, or, crowded, an end of it nearest where the object comes from
    spread = np.linalg.norm(where - box.mean(0), axis=1)
    came = np.linalg.norm(where - origin[:2], axis=1)
    place_cost = CAME_COST * came - SPREAD_COST * spread if crowded else SPREAD_COST * spread
    first_side = [_sides(w, c)[0] for c in where] if hidden is not None else [None] * len(where)
    out = []
    w.replay.set_state(w.state())
    for turn in _turns(w) if not levelled else level_turns(w, obj, target, hand):
        rot = _rot_z(float(turn))
        frame = axis_rotation(np.array([0.0, 0.0, 1.0]), float(turn)) @ hand if levelled else None
        along = None if frame is None else np.array([*frame[:2, 2], 0.0]) / np.linalg.norm(frame[:2, 2])
        turned = (foot[0] @ rot.T, foot[1])
        support = support_under(hmap, turned, where)
        floor = hmap if inner is None else inner
        below = support if inner is None else support_under(inner, turned, where)
        flat = foot_rest(floor, turned, where)
        tilts = tipped(floor, turned, where, below, flat)
        shade = np.zeros(len(where)) if hidden is None else roofed_share(hidden, turned[0], where)
        grip_xys = where - rot @ offset[:2]  # where the grip site comes to over each spot
        if hidden is not None and not levelled:  # under a roof a hand pointing down over something higher
            _, hand_top = rect_max(hmap, yaw + float(turn), HAND_HALF_LENGTH, HAND_HALF_WIDTH)
            blocked = hand_top(grip_xys) > below + DROP - hang + HAND_ABOVE_SITE
        else:
            blocked = np.zeros(len(where), dtype=bool)
        rows = zip(where, below, flat, tilts, shade, place_cost + HAND_COST * blocked, strict=True)
        for k, (c, rest_z, z_foot, tilt, share, cost) in enumerate(rows):
            covered = share > 0.0 and bool(np.isfinite(rest_z))
            # LIBERO's test is judged where the foot comes to: a tilted rest (ranked last) sinks so
            rest = np.array([*c, (z_foot if tilt else rest_z) + above_bottom])
            if not np.isfinite(rest_z) or not _holds_there(w, obj, target, rest):
                continue
            score = rest_z + cost + TURN_COST * abs(turn)
            score += TILT_COST * tilt  # where it would rest tilted only when nowhere else will do
            score += COVER_COST * share  # in from the side only where straight down will not do
            release = np.array([*grip_xys[k], rest_z + DROP - hang])
            # covered: in along the first side for now (every side and lift for the first few, below)
            side = (first_side[k] if along is None else along) if covered else None
            place = Placement(
                c,
                float(turn),
                release,
                yaw + float(turn),
                float(rest_z),
                float(score),
                side,
                tilted=bool(tilt),
                edge=k >= plain,
                lean=lean,
                frame=frame,
            )
            if stop_at_upright and not place.tilted:
                return [place]
            out.append(place)
    out.sort(key=lambda p: (p.edge, p.score))
    if hidden is None:
        return out
    # the first spots and turns under the roof, each by every side and lift, starting as far back
    # along its side as takes it out from under the roof (the same for each lift)
    most = room(w, obj, target)
    sag = float(np.linalg.norm(pts[:, :2] - grip[:2], axis=1).max()) * SAG - drop
    lifts = sorted(LIFTS, key=lambda lift: (lift < sag, lift))  # the least that clears the sag first
    fits = _Fits(w, obj, DROP - drop)
    kept = _firsts(out, fits)
    ways: list[Placement] = []
    for p in out:
        if p.side is not None and fits.failed(p):
            continue
        p = fits.variant(p)  # let go lower where only that fits
        if p.side is None or _key(p) not in kept:
            ways.append(replace(p, out=most) if p.side is not None else p)
            continue
        outline = foot[0] @ _rot_z(p.turn).T
        for side in _sides(w, p.spot) if p.frame is None else [p.side]:
            back = way_out(hidden, outline, replace(p, side=side), most)
            ways.extend(replace(p, side=side, lift=lift, out=back) for lift in lifts)
    if out and not ways:
        raise OptionError(f"{obj}, as it is held, meets the roof or a wall of {target} wherever it is let go")
    # of the ways in from the side, those the arm runs near its full stretch last (OSC tracks a
    # sideways run there poorly); those straight down keep their places
    slots = [i for i, p in enumerate(ways) if p.side is not None]
    sides = sorted((ways[i] for i in slots), key=lambda p: (p.edge, stretched(w, p)))
    for i, p in zip(slots, sides, strict=True):
        ways[i] = p
    return ways


def is_level(hand: np.ndarray) -> bool:
    """Whether a grip site's frame is a level hand's (a side pinch's, `control.level`)."""
    return abs(float(hand[2, 2])) < LEVEL


def level_turns(w: World, obj: str, target: str, hand: np.ndarray) -> np.ndarray:
    """Turns about the vertical that point a level hand's approach along each open way into a
    region's box (`open_sides`): it can only come in behind what it holds."""
    heads = np.array([np.arctan2(v[1], v[0]) for v in open_sides(w, obj, target)])
    return wrap(heads - heading(hand))


def open_sides(w: World, obj: str, target: str) -> list[np.ndarray]:
    """Of the ways into a region (`_sides` at its box's centre), those it is open along: rays
    back out from its centre line at the box's middle height (at the centre and a third of the
    way to either side) meet nothing within `room` (a shelf's layer is walled but at its front).
    All of them where none is open."""
    site = w.site(target)
    centre = np.array(w.data.site_xpos[site])
    _, box = spots(w, target, obj)
    half = float(np.ptp(box, axis=0).min()) / 3
    ignore = w.arm.bodies | w.bodies(obj)
    most = room(w, obj, target)
    sides = _sides(w, centre[:2])
    found = []
    for side in sides:
        across = np.array([-side[1], side[0], 0.0]) * half
        starts = np.array([centre - across, centre, centre + across])
        if np.all(free_run(w.model, w.data, starts, -side, ignore) > most):
            found.append(side)
    return found or sides


def stretched(w: World, p: Placement) -> bool:
    """Whether a way in runs further than ``SIDE_REACH`` from the arm's base anywhere."""
    return max(w.arm.reach(point) for point in p.way_in(0.0)) > SIDE_REACH


def _roof(
    w: World, target: str, box: np.ndarray, reach: np.ndarray, hmap: HeightMap, ignore: set[int]
) -> tuple[HeightMap, HeightMap] | None:
    """Under a roof (a shelf, the microwave) the rays from above meet the roof: what the object
    comes down on there is read from inside the container (the floor map), and a cell is covered
    where the roof hides that floor from above (a wall's top is the same seen either way). None
    where the region is not a container or too little of its box is covered (a divider, a
    handle's edge)."""
    top = _region_top(w, target)
    if top is None or _above(hmap, box, top) <= 0.0:
        return None
    middle = float(w.data.site_xpos[w.site(target)][2])
    step = float(hmap.x[1] - hmap.x[0])
    inner = floor_map(w.model, w.data, box[0] - reach, box[1] + reach, ignore, middle, step=step)
    hidden = HeightMap(hmap.x, hmap.y, (hmap.height > inner.height + COVERED).astype(float), hmap.mine)
    return (inner, hidden) if _above(hidden, box, 0.5) > ROOFED else None


def under_roof(w: World, obj: str, target: str) -> tuple[float, float] | None:
    """The least height (m) between the floor and the roof over the covered part of a region's
    box (a hand pointing down over ``obj`` needs more), and the share of the box covered; None
    where nothing roofs it (`_roof`)."""
    _, box = spots(w, target, obj)
    ignore = w.arm.bodies | w.bodies(obj)
    reach = np.zeros(2)
    hmap = height_map(w.model, w.data, box[0], box[1], [], ignore, step=ROOF_CELL)
    found = _roof(w, target, box, reach, hmap, ignore)
    if found is None:
        return None
    inner, hidden = found
    cells = np.argwhere((hidden.height > 0.5) & np.isfinite(inner.height))
    if not len(cells):
        return None
    floor = np.array([[inner.x[i], inner.y[j], inner.height[i, j] + RAY_LIFT] for i, j in cells])
    return float(headroom(w.model, w.data, floor, ignore).min()) + RAY_LIFT, _above(hidden, box, 0.5)


def upright_lean(hand: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The least turn of the hand (a rotation vector in its own frame) that brings a held thing's
    ``axis`` (its up, in the world) upright, whichever way it hangs over (a mug from its handle
    about the closing axis, a bowl from its rim about the rim): zero where it hangs within
    ``LEAN_MIN`` of upright, or more than ``LEAN_MAX`` off (a thing that far over is not set
    right by leaning)."""
    v = hand.T @ np.asarray(axis, dtype=float)  # in the hand's frame, whose z points down
    v /= np.linalg.norm(v)
    down = np.array([0.0, 0.0, -1.0])  # the world's up, for a hand pointing down
    angle = float(np.arccos(np.clip(v @ down, -1.0, 1.0)))
    turn = np.cross(v, down)
    if not LEAN_MIN < angle < LEAN_MAX or np.linalg.norm(turn) < 1e-9:
        return np.zeros(3)
    out: np.ndarray = turn / np.linalg.norm(turn) * angle
    return out


def rotation(vector: np.ndarray) -> np.ndarray:
    """The rotation matrix of a rotation vector (axis times angle)."""
    angle = float(np.linalg.norm(vector))
    return np.eye(3) if angle == 0.0 else axis_rotation(vector / angle, angle)


def _key(p: Placement) -> tuple[bytes, float]:
    """A candidate's spot and turn (its ways in share them)."""
    return p.spot.tobytes(), p.turn


class _Fits:
    """Whether the held object alone, as it hangs now, is clear of everything at a candidate's
    release pose (`Probe.held_touches`: no inverse kinematics), asked once per spot and turn: under
    a roof, a spot where the object itself meets a wall or the roof is no candidate at all. Where
    it does not fit at the usual release height, it is asked ``lower`` lower (a book standing
    nearly as tall as a shelf's layer goes in low), the floor then met by no margin."""

    def __init__(self, w: World, obj: str, lower: float) -> None:
        self.w, self.obj, self.lower = w, obj, lower
        self._seen: dict[tuple[bytes, float], Placement | None] = {}

    def __call__(self, p: Placement) -> bool:
        key = _key(p)
        if key not in self._seen:
            tries = [(p, CLEARANCE)]
            if self.lower > 0:  # half what is left above the floor to spare, there
                low = replace(p, grip=p.grip - np.array([0.0, 0.0, self.lower]))
                tries.append((low, min(CLEARANCE, (DROP - self.lower) / 2)))
            self._seen[key] = next((q for q, margin in tries if self._clear(q, margin)), None)
        return self._seen[key] is not None

    def _clear(self, p: Placement, margin: float) -> bool:
        w = self.w
        with w.holding(self.obj) as probe:
            pose = (p.grip, as_matrix(p.orientation))
            return not probe.held_touches(*pose, ignore=w.bodies(self.obj), clearance=margin)

    def failed(self, p: Placement) -> bool:
        """Whether ``p``'s spot and turn was asked and the object fits there at neither height."""
        key = _key(p)
        return key in self._seen and self._seen[key] is None

    def variant(self, p: Placement) -> Placement:
        """``p`` at the height where the object was found to fit (as it is, where not asked)."""
        found = self._seen.get(_key(p))
        return p if found is None else replace(p, grip=found.grip)


def _firsts(
    found: list[Placement], fits: Callable[[Placement], bool] | None = None
) -> set[tuple[bytes, float]]:
    """The first ``CHECKED`` spots and turns of ``found``, in its order, and as many of those out
    to a roofed region's edges (with ``fits``: of those going in from the side, those it admits,
    asked in that order; straight down the model is asked with the hand, and the best gambled on)."""
    out: set[tuple[bytes, float]] = set()
    for edge in (False, True):
        firsts = dict.fromkeys(_key(p) for p in found if p.edge == edge)
        if fits is None:
            out |= set(list(firsts)[:CHECKED])
            continue
        reps = {_key(p): p for p in reversed(found) if p.edge == edge}
        admitted = (k for k in firsts if reps[k].side is None or fits(reps[k]))
        out |= set(itertools.islice(admitted, CHECKED))
    return out


def roofed_share(hidden: HeightMap, outline: np.ndarray, spots: np.ndarray) -> np.ndarray:
    """For each spot, the share of the object's outline (xy about its origin) under a roof."""
    under = hidden.at((spots[:, None, :] + outline[None]).reshape(-1, 2)).reshape(len(spots), len(outline))
    out: np.ndarray = (under > 0.5).mean(1)
    return out


def way_out(hidden: HeightMap, outline: np.ndarray, place: Placement, most: float) -> float:
    """The shortest way back along ``place.side`` (in 1 cm steps, at most ``most``) that takes
    the whole outline out from under the roof, and ``SIDE_ROOM`` more."""
    assert place.side is not None
    back = np.arange(0.0, most, WAY_OUT_STEP)
    starts = place.spot[None] - back[:, None] * place.side[None, :2]
    free = np.flatnonzero(roofed_share(hidden, outline, starts) == 0.0)
    return most if not len(free) else min(most, float(back[free[0]]) + SIDE_ROOM)


def _region_top(w: World, target: str) -> float | None:
    """The top of a container region's box (LIBERO's In box), None for other targets."""
    if not w.is_region(target) or ("container", target) not in w.problem.init:
        return None
    site = w.site(target)
    ext = np.abs(w.data.site_xmat[site].reshape(3, 3) @ w.model.site_size[site])
    return float(w.data.site_xpos[site][2] + ext[2])


def _above(hmap: HeightMap, box: np.ndarray, top: float) -> float:
    """The share of a region's box where the map is higher than ``top``."""
    xs = (hmap.x >= box[0][0]) & (hmap.x <= box[1][0])
    ys = (hmap.y >= box[0][1]) & (hmap.y <= box[1][1])
    inside = hmap.height[np.ix_(xs, ys)]
    return float(np.mean(inside > top)) if inside.size else 0.0


def _sides(w: World, spot: np.ndarray) -> list[np.ndarray]:
    """Horizontal directions to come in along to ``spot``: away from the arm's base first, then
    square to it either way (the far side of a shelf is out of reach)."""
    ahead = spot - w.arm.base_xy
    ahead /= max(float(np.linalg.norm(ahead)), 1e-9)
    across = np.array([-ahead[1], ahead[0]])
    return [np.array([*v, 0.0]) for v in (ahead, across, -across)]


def _axes(w: World, target: str) -> list[np.ndarray]:
    """A region's box's horizontal axes, both ways (unit, with z 0)."""
    rot = w.data.site_xmat[w.site(target)].reshape(3, 3)
    out = []
    for k in range(3):
        flat = np.array([rot[0, k], rot[1, k], 0.0])
        if np.linalg.norm(flat) > 0.5:
            out += [flat / np.linalg.norm(flat), -flat / np.linalg.norm(flat)]
    return out


def room(w: World, obj: str, target: str) -> float:
    """How far outside a region a side approach starts: past the box and the object's reach."""
    _, box = spots(w, target, obj)
    pts = w.points(obj)
    return float(np.ptp(box, axis=0).max() / 2 + np.ptp(pts[:, :2], axis=0).max() / 2 + SIDE_ROOM)


def clear_way(w: World, obj: str, place: Placement, travel: float) -> bool:
    """On the model: the arm reaches the release pose by `Placement.way_in` from ``travel``, and
    neither the robot nor the held object (carried as it hangs now) touches anything on the way
    (a searched way, whose poses are checked already, with a hair less to spare)."""
    with w.holding(obj) as probe:
        (first, frame), *rest = place.poses(travel)
        start = w.solve(first, frame)
        if start is None:
            return False
        clearance = ways.CLEARANCE / 2 if place.path else CLEARANCE
        fine = bool(place.path)
        way = probe.free_path(rest, start, ignore=w.bodies(obj), clearance=clearance, step=STEP, fine=fine)
        return way is not None


def release_clear(w: World, obj: str, place: Placement) -> bool:
    """Whether the hand and the held object (as it hangs now) are clear of everything at the
    release pose: where they are does not depend on the arm's posture, so a roof over the spot
    shows here at once, whichever way in (False only where the model is sure)."""
    with w.holding(obj) as probe:
        end = w.solve(place.grip, as_matrix(place.orientation))
        if end is None:
            return True  # not found from here: the way in decides
        rigid = np.concatenate([np.array(sorted(w.hand_geoms), dtype=int), w.geoms(obj)])
        return not probe.touches(end, ignore=w.bodies(obj), clearance=CLEARANCE, geoms=rigid)


def choose(w: World, obj: str, target: str, travel: float) -> Placement:
    """The best candidate whose way in the model admits (where none does, the best by the height
    map from above); ValueError where the object would rest inside the target nowhere, or only
    under a roof the way in to which is not clear."""
    found = candidates(w, obj, target)
    if not found:
        raise OptionError(f"no spot of {target} holds {obj} by LIBERO's test")
    # the first CHECKED spots and turns, each with all its ways in
    kept = _firsts(found)
    checked = [p for p in found if _key(p) in kept]
    ends: dict[tuple[bytes, float], bool] = {}  # the release pose alone, once per spot and turn

    def admitted(p: Placement) -> bool:
        if _key(p) not in ends:
            ends[_key(p)] = release_clear(w, obj, p)
        return ends[_key(p)] and clear_way(w, obj, p, travel)

    clear = next((p for p in checked if admitted(p)), None)
    if clear is not None:
        return clear
    if found[0].side is not None:  # in along the side under a roof is no gamble worth taking
        searched = _searched(w, obj, target, [p for p in checked if ends.get(_key(p))], travel)
        if searched is not None:
            return searched
        raise OptionError(f"no way in under {target} is clear for the hand with {obj} as it is held")
    return found[0]


def _searched(w: World, obj: str, target: str, found: list[Placement], travel: float) -> Placement | None:
    """The first of ``found`` (spots and turns whose release pose is clear) to which a way in is
    found by search (`ways.search`) along one of the region's own horizontal axes (a drawer's
    slide, a shelf's depth), the hand trailing the object in (holding it from the open side)
    tried first; None where none is, within ``SEARCHED`` spots and turns."""
    firsts = list({_key(p): p for p in reversed(found)}.values())[::-1][:SEARCHED]
    tries = [(p, side) for p in firsts for side in _axes(w, target)]
    tries.sort(key=lambda t: float((t[0].grip[:2] - t[0].spot) @ t[1][:2]))  # stable: best first
    for p, side in tries:
        way = ways.search(w, obj, p.grip, as_matrix(p.orientation), side)
        if way is None:
            continue
        place = replace(p, side=side, path=tuple(way), out=0.0, lift=0.0)
        if clear_way(w, obj, place, travel):
            return place
    return None
