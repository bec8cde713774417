"""A way in under a roof found by search on the model, where no straight or L-shaped one is clear.

Putting a bowl into a drawer that is open only just past LIBERO's threshold: the handles of the
drawers above stand out over it, and the bowl passes between them and the drawer's front wall only
if it comes down in front of the handles, goes in under them as it sinks, and leans its far side
down on the way (its rim under the handle, its foot over the wall). Such a way is found here on a
grid of grip poses in the vertical plane along the way in — how far back along it, how high above
the release, how far the hand leans its far side down — each pose checked on the model (the arm,
the hand and the held object, as it hangs, clear of everything by a margin, with the inverse
kinematics solved to a fraction of that), searched from the release
upward (A*, poses checked only as the search reaches them), and the path shortened to the fewest
straight runs the model admits.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Collection

import numpy as np

from aas_plan.options.control import axis_rotation, rotation_error
from aas_plan.options.geometry import HALF_OPEN
from aas_plan.options.reach import Probe
from aas_plan.options.world import World

ALONG = 0.004  # grid step (m) along the way in
UP = 0.005  # and in height
BACK, AHEAD = 0.06, 0.02  # the grid runs this far (m) back along the way in, and on past the release
RISE = 0.08  # and this high above it: from its top row the hand comes straight down
TILTS = np.arange(4) * 0.1  # how far (rad) the hand may lean its far side down on the way
TILT_COST = 0.5  # a step with the hand leaned costs this much more per tenth of a radian
CLEARANCE = 0.003  # the hand and the held object keep this far (m) from everything at each pose
MAX_POSES = 1500  # poses checked on the model for one way at most
SHORTCUT_STEP = 0.002  # a straight run between poses of the way found is checked this often (m)
OUT_STEP = 0.01  # the hand's way straight up out of the release is checked this often (m)

#: A way in: grip-site positions and frames from the top of it down to the release.
Way = list[tuple[np.ndarray, np.ndarray]]


def search(w: World, obj: str, release: np.ndarray, frame: np.ndarray, side: np.ndarray) -> Way | None:
    """The way in to the grip pose ``release``, ``frame`` from ``RISE`` above it, coming in along
    the horizontal ``side``: the cheapest chain of grid poses clear on the model (steps to any of
    the 26 neighbours, leaning costing more), None where there is none within ``MAX_POSES``."""
    side = np.array([side[0], side[1], 0.0]) / max(float(np.linalg.norm(side[:2])), 1e-9)
    axis = np.cross([0.0, 0.0, 1.0], side)  # turning about it takes the far side down
    backs = round(BACK / ALONG)
    shape = (backs + round(AHEAD / ALONG) + 1, round(RISE / UP) + 1, len(TILTS))
    frames = [axis_rotation(axis, float(t)) @ frame for t in TILTS]

    def pose(cell: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
        a, b, k = cell
        return release + side * (a - backs) * ALONG + np.array([0.0, 0.0, b * UP]), frames[k]

    with w.holding(obj) as probe:
        seeds: dict[tuple[int, int, int], np.ndarray] = {}
        clear: dict[tuple[int, int, int], bool] = {}

        def free(cell: tuple[int, int, int], seed: np.ndarray) -> bool:
            if cell not in clear:
                q = probe.solve(*pose(cell), seed, fine=True)
                ok = q is not None and not probe.touches(q, ignore=w.bodies(obj), clearance=CLEARANCE)
                clear[cell] = ok
                if ok and q is not None:
                    seeds[cell] = q
            return clear[cell]

        start = (backs, 0, 0)
        first = w.solve(*pose(start))
        first = None if first is None else probe.solve(*pose(start), first, fine=True)
        if first is None or not free(start, first):
            return None
        top = shape[1] - 1
        came: dict[tuple[int, int, int], tuple[int, int, int] | None] = {start: None}
        cost = {start: 0.0}
        queue = [(float(top), 0.0, start)]
        steps = [d for d in itertools.product((-1, 0, 1), repeat=3) if any(d)]
        while queue and len(clear) < MAX_POSES:
            _, spent, cell = heapq.heappop(queue)
            if spent > cost[cell]:
                continue
            if cell[1] == top and cell[2] == 0:
                cells = _back(came, cell)
                return _shortcut(probe, [pose(c) for c in cells], [seeds[c] for c in cells], w.bodies(obj))
            for d in steps:
                nxt = (cell[0] + d[0], cell[1] + d[1], cell[2] + d[2])
                if not all(0 <= nxt[i] < shape[i] for i in range(3)):
                    continue
                step_cost = 1.0 + TILT_COST * max(cell[2], nxt[2])
                if spent + step_cost >= cost.get(nxt, np.inf) or not free(nxt, seeds[cell]):
                    continue
                cost[nxt], came[nxt] = spent + step_cost, cell
                heapq.heappush(queue, (spent + step_cost + (top - nxt[1]), spent + step_cost, nxt))
    return None


def _shortcut(probe: Probe, way: Way, qs: list[np.ndarray], ignore: Collection[int]) -> Way:
    """``way`` (its poses reached with the arm at ``qs``) with each pose joined straight to the
    furthest one after it that the probe lets the robot and what it carries reach in a straight
    run (the lean turning evenly, poses every ``SHORTCUT_STEP`` clear by ``CLEARANCE``, bodies in
    ``ignore`` not counting): a grid path's zigzags become a few runs."""

    def straight(i: int, j: int) -> bool:
        q = qs[i]
        for pos, frame in dense([way[i], way[j]], SHORTCUT_STEP)[1:]:
            found = probe.solve(pos, frame, q, fine=True)
            if found is None or probe.touches(found, ignore=ignore, clearance=CLEARANCE):
                return False
            q = found
        return True

    out, i = [way[0]], 0
    while i < len(way) - 1:
        i = next(j for j in range(len(way) - 1, i, -1) if j == i + 1 or straight(i, j))
        out.append(way[i])
    return out


def _back(
    came: dict[tuple[int, int, int], tuple[int, int, int] | None], cell: tuple[int, int, int]
) -> list[tuple[int, int, int]]:
    """The cells from ``cell`` (the top) back to the search's start (the release)."""
    out = [cell]
    while (before := came[out[-1]]) is not None:
        out.append(before)
    return out


def dense(way: Way, step: float) -> Way:
    """``way`` with poses every ``step`` (m) along each straight run, the frame turning evenly
    along it from the run's start to its end (OSC, asked to turn at once, strays off the way)."""
    out = [way[0]]
    for (a, start), (b, end) in itertools.pairwise(way):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        turn = rotation_error(end, start)  # axis times angle, in the world
        angle = float(np.linalg.norm(turn))
        axis = turn / angle if angle > 1e-9 else np.array([0.0, 0.0, 1.0])
        out.extend((a + (b - a) * k / n, axis_rotation(axis, angle * k / n) @ start) for k in range(1, n + 1))
    return out


def way_out(w: World, way: Way, rise: float) -> Way:
    """How the open, empty hand leaves the release at the end of ``way``: back along it only as
    far as from where it can go straight up ``rise`` (m) touching nothing on the probe (out of a
    drawer from under a handle: the palm past the handle's top), then up; all the way back if
    from nowhere."""
    probe = w.probe_now()
    back = [(probe.pose(probe.q)), *way[-2::-1]]
    q: np.ndarray | None = probe.q
    for k, (pos, frame) in enumerate(back):
        q = probe.solve(pos, frame, q) if k else q
        if q is None:
            break
        up = [(pos + np.array([0.0, 0.0, rise]), frame)]
        if probe.free_path(up, q, opening=HALF_OPEN, clearance=CLEARANCE, step=OUT_STEP) is not None:
            return back[1 : k + 1] + up
    return back[1:]
