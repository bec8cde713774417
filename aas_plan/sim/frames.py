"""A replay's answers over many states at once: one pass, then one array expression per query.

`Frames` steps a `Replay` through states once, running only what was asked for (kinematics
for poses, collisions for contacts) and copying out poses and contact pairs. Each query (an
atom, a resting test, whether the hand is clear) is then a column over all states, computed
once with the formulas `Replay` uses on one state. Set ``row`` and `Frames` answers the reads
`SchemaFacts` makes, as a `Replay` set to that state would: `Replay.atoms` and the state
segmenter's cues are built on it. `next_change` says how long the queries read so far keep
their values: the segmenter reads the facts again only where one of them changes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from aas_plan.sim.mj import hand_geoms

if TYPE_CHECKING:
    from aas_plan.bddl.model import Scene
    from aas_plan.sim.replay import GroundAtom, Replay

#: LIBERO's constants (LIBERO_SEMANTICS §2.3–2.5).
IN_Z_SLACK = 0.01
ON_XY_RADIUS = 0.03
ON_Z_BELOW = 0.005
ON_Z_ABOVE = 0.10
UP_HEIGHT = 1.0

#: A query `Frames` answers: what it reads (``"holds"``, ``"rests_on"`` …) and its arguments.
Query = tuple[object, ...]


def contact_tables(
    replay: Replay, geoms: np.ndarray, state: np.ndarray, states: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From contacts as geom pairs (k, 2), each of state ``state[i]``: the (states, n, n)
    entity × entity contact matrices and the (states, n) entities touching the left and the
    right finger (`Replay`'s on one state, `Frames`' on many)."""
    n = len(replay._ents)
    g1, g2 = geoms[:, 0], geoms[:, 1]
    o1, o2 = replay._geom_owner[g1], replay._geom_owner[g2]
    pairs = np.zeros((states, n + 1, n + 1), dtype=bool)  # n collects "not an entity"
    pairs[state, o1, o2] = True
    pairs |= pairs.transpose(0, 2, 1)
    f1, f2 = replay._finger[g1], replay._finger[g2]
    left = np.zeros((states, n + 1), dtype=bool)
    right = np.zeros((states, n + 1), dtype=bool)
    left[state[f1 == 1], o2[f1 == 1]] = True
    left[state[f2 == 1], o1[f2 == 1]] = True
    right[state[f1 == 2], o2[f1 == 2]] = True
    right[state[f2 == 2], o1[f2 == 2]] = True
    return pairs[:, :n, :n], left[:, :n], right[:, :n]


class Frames:
    """Poses and contacts of ``states`` (rows of flattened states) on ``replay``'s model.

    ``poses``/``contacts``: run ``mj_kinematics``/``mj_collision`` on each state (contacts
    imply poses). The replay's own data is left in the last state, as `Replay.set_state` would
    leave it."""

    def __init__(
        self, replay: Replay, states: np.ndarray, *, poses: bool = True, contacts: bool = True
    ) -> None:
        self.replay = replay
        self.scene: Scene = replay.scene
        self.workspaces = replay.workspaces
        self.states = states = np.asarray(states)
        self.row = 0
        model, data = replay.model, replay.data
        S, nq = len(states), model.nq
        self.xpos = np.zeros((S, model.nbody, 3))
        self.site_xpos = np.zeros((S, model.nsite, 3))
        self.site_xmat = np.zeros((S, len(replay._sites), 9))
        geoms: list[np.ndarray] = []
        if poses or contacts:
            sites = replay._sites
            # the data's arrays, once: each attribute read makes a new view (~0.3 µs)
            qpos, xpos, site_xpos, site_xmat = data.qpos, data.xpos, data.site_xpos, data.site_xmat
            kinematics, collision = mujoco.mj_kinematics, mujoco.mj_collision
            for row, q in enumerate(states[:, 1 : 1 + nq]):
                qpos[:] = q
                kinematics(model, data)
                self.xpos[row] = xpos
                self.site_xpos[row] = site_xpos
                self.site_xmat[row] = site_xmat[sites]
                if contacts:
                    collision(model, data)
                    geoms.append(data.contact.geom[: data.ncon].copy())
        if S:
            replay.set_state(states[-1])
        self._columns: dict[Query, np.ndarray] = {}
        self._changes: dict[Query, np.ndarray] = {}
        #: The queries read since this was last emptied (see `next_change`).
        self.read: set[Query] = set()
        if contacts:
            self._contact_arrays(geoms)

    def _contact_arrays(self, geoms: list[np.ndarray]) -> None:
        """Per state: entity × entity contacts, entities touching each finger or the table or
        floor, and whether anything but the gripper touches the gripper."""
        rp = self.replay
        S, n = len(self.states), len(rp._ents)
        counts = np.array([len(g) for g in geoms], dtype=int)
        pairs_of = np.concatenate(geoms) if geoms else np.zeros((0, 2), dtype=int)
        s = np.repeat(np.arange(S), counts)
        self.pairs, self.left, self.right = contact_tables(rp, pairs_of, s, S)
        g1, g2 = pairs_of[:, 0], pairs_of[:, 1]
        o1, o2 = rp._geom_owner[g1], rp._geom_owner[g2]
        arena = np.zeros((S, n + 1), dtype=bool)
        a1, a2 = rp._arena[g1], rp._arena[g2]
        arena[s[a2], o1[a2]] = True
        arena[s[a1], o2[a1]] = True
        self.arena = arena[:, :n]
        hand = hand_geoms(rp.model)
        touched = hand[g1] != hand[g2]
        self.hand_clear = np.bincount(s[touched], minlength=S) == 0

    # -- columns: one value per state ----------------------------------------------------------

    def where(self, entity: int) -> np.ndarray:
        """(S, 3) an entity's body origin."""
        result: np.ndarray = self.xpos[:, self.replay._ents[entity].body]
        return result

    def _boxes(self, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, ...]:
        """(S, len(x), 3) origins of entities ``x``; centres, (…, 3, 3) orientations and
        (len(r), 3) half-sizes of regions ``r``'s sites."""
        sites = self.replay._sites[r]
        rot = self.site_xmat[:, r].reshape(len(self.states), len(r), 3, 3)
        p = self.xpos[:, self.replay._bodies[x]]
        return p, self.site_xpos[:, sites], rot, self.replay.model.site_size[sites]

    def in_region(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        """(S, len(x)) In of entities ``x`` in regions ``r`` (LIBERO §2.3; `Replay._in_margin`)."""
        p, c, rot, size = self._boxes(x, r)
        extent = np.abs((rot @ size[None, :, :, None])[..., 0])
        low, high = c - extent, c + extent
        low[..., 2] -= IN_Z_SLACK
        result: np.ndarray = np.all((low < p) & (p < high), axis=-1)
        return result

    def _window(self, x: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(S, len(x), 3) entities ``x`` in the frames of regions ``r`` (LIBERO multiplies by
        site_xmat itself, not its transpose), and the regions' (1, len(r), 3) half-sizes."""
        p, c, rot, size = self._boxes(x, r)
        return (rot @ (p - c)[..., None])[..., 0], size[None]

    def on_margin(self, x: np.ndarray, r: np.ndarray, xy_slack: float = 0.0) -> np.ndarray:
        """(S, len(x)) how far inside On's window above regions ``r`` entities ``x`` sit (> 0
        inside; LIBERO §2.4, `Replay._on_margin`, ``xy_slack`` as there)."""
        d, s = self._window(x, r)
        result: np.ndarray = np.minimum(
            np.minimum(s[..., 0] + xy_slack - np.abs(d[..., 0]), s[..., 1] + xy_slack - np.abs(d[..., 1])),
            np.minimum(d[..., 2] - (s[..., 2] - ON_Z_BELOW - xy_slack), s[..., 2] + ON_Z_ABOVE - d[..., 2]),
        )
        return result

    def on_region(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        """(S, len(x)) On of entities ``x`` over regions ``r``: in the window, and touching the
        region's fixture where it has one."""
        d, size = self._window(x, r)
        under: np.ndarray = (
            (size[..., 2] - ON_Z_BELOW < d[..., 2])
            & (d[..., 2] < size[..., 2] + ON_Z_ABOVE)
            & (np.abs(d[..., 0]) < size[..., 0])
            & (np.abs(d[..., 1]) < size[..., 1])
        )
        parent = self.replay._region_parent[r]
        if np.any(parent >= 0):
            under &= np.where(parent[None] >= 0, self.pairs[:, np.maximum(parent, 0), x], True)
        return under

    def on_entity(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(S, len(x)) On of entities ``x`` on entities ``y`` (LIBERO §2.4, `Replay._on_entity`)."""
        px, py = self.xpos[:, self.replay._bodies[x]], self.xpos[:, self.replay._bodies[y]]
        xy = np.hypot(px[..., 0] - py[..., 0], px[..., 1] - py[..., 1])
        result: np.ndarray = (py[..., 2] <= px[..., 2]) & self.pairs[:, y, x] & (xy < ON_XY_RADIUS)
        return result

    # -- what SchemaFacts reads, at ``row`` -----------------------------------------------------

    def _read(self, key: Query, compute: Callable[[], np.ndarray]) -> bool:
        """A query's value at ``row``: its column, computed on first use; noted in ``read``."""
        column = self._columns.get(key)
        if column is None:
            column = self._columns[key] = compute()
        self.read.add(key)
        return bool(column[self.row])

    def next_change(self, keys: Iterable[Query], row: int) -> int:
        """The first state after ``row`` where any of these queries' columns changes value
        (the number of states when none does): until then every read of them answers the same."""
        first = len(self.states)
        for key in keys:
            changes = self._changes.get(key)
            if changes is None:
                column = self._columns[key]
                changes = self._changes[key] = np.flatnonzero(column[1:] != column[:-1]) + 1
            at = int(np.searchsorted(changes, row, side="right"))
            if at < len(changes):
                first = min(first, int(changes[at]))
        return first

    def holds(self, predicate: str, *args: str) -> bool:
        """`Replay.holds` at state ``row``."""
        atom: GroundAtom = (predicate.lower(), *args)
        return self._read(("holds", *atom), lambda: self.replay._evaluate(self, [atom])[:, 0])

    def on_workspace(self, name: str) -> bool:
        """`Replay.on_workspace` at state ``row``."""
        x = self.replay._entity(name)
        return self._read(("on_workspace", name), lambda: self.arena[:, x])

    def clear(self) -> bool:
        """`hand_clear` at state ``row``: nothing but the gripper touches the gripper."""
        return self._read(("hand_clear",), lambda: self.hand_clear)

    def rests_on(self, name: str, support: str) -> bool | None:
        """`Replay.rests_on` at state ``row``."""
        rp = self.replay
        if support not in rp._entities:
            return None
        x, y = rp._entity(name), rp._entities[support]
        return self._read(
            ("rests_on", name, support),
            lambda: (self.where(y)[:, 2] <= self.where(x)[:, 2]) & self.pairs[:, y, x],
        )

    def rests_in_zone(self, name: str, zone: str, xy_slack: float) -> bool | None:
        """`Replay.rests_in_zone` at state ``row``."""
        rp = self.replay
        region = rp._regions.get(zone)
        if region is None or region.parent is not None:
            return None
        x, r = np.array([rp._entity(name)]), np.array([rp._region_index[zone]])
        return self._read(
            ("rests_in_zone", name, zone, xy_slack), lambda: self.on_margin(x, r, xy_slack)[:, 0] > 0
        )
