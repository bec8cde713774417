"""Checking a grip pose on the MuJoCo model before the arm goes there: inverse kinematics on the
Panda's seven joints (damped least squares on MuJoCo's site Jacobian, within the joint limits)
and what the arm and hand would touch at that pose, on a private `MjData` synced to the live
state. Grasps and placements are chosen by what the model says here, not by per-object rules.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import mujoco
import numpy as np

from aas_plan.options.control import rotation_error
from aas_plan.sim.assets import SimError

#: IK: damping of the least-squares step, iterations, and when a pose counts as reached.
DAMPING = 0.05
ITERATIONS = 60
POS_TOLERANCE = 0.004  # m
ROT_TOLERANCE = 0.04  # rad
#: And where millimetres count (a way in with a few to spare): these.
FINE_POS_TOLERANCE = 0.0005  # m
FINE_ROT_TOLERANCE = 0.005  # rad
#: How far a joint is kept inside its range (rad): OSC slows down hard against a limit.
LIMIT_MARGIN = 0.05
#: Pull toward the rest posture in the null space, per iteration.
NULL_GAIN = 0.02
#: The largest joint step (rad, all joints together) of one iteration.
MAX_STEP = 0.5
#: A straight run to a waypoint is checked in steps of at most this (m).
PATH_STEP = 0.02


@dataclass(frozen=True)
class Touch:
    """A contact the probe found: a robot geom, the other geom, and their distance (m, < 0 deep)."""

    robot_geom: int
    other_geom: int
    distance: float


class Probe:
    """A private copy of the state where the arm can be put anywhere and asked what it touches.

    ``arm_prefix``/``gripper_prefix`` name robosuite's Panda (``robot0_joint1..7``,
    ``gripper0_finger_joint1/2``) or any arm built the same way (the tests use a small one)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        site: int,
        arm_prefix: str = "robot0_",
        gripper_prefix: str = "gripper0_",
        robot_bodies: Collection[int] | None = None,
    ) -> None:
        self.model, self.site = model, site
        self.data = mujoco.MjData(model)
        joints = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{arm_prefix}joint{i}") for i in range(1, 8)
        ]
        if min(joints) < 0:
            raise SimError(f"the model has no seven-joint arm named {arm_prefix}joint1..7")
        self.qadr = np.array([model.jnt_qposadr[j] for j in joints])
        self.dadr = np.array([model.jnt_dofadr[j] for j in joints])
        self.low = np.array([model.jnt_range[j][0] for j in joints]) + LIMIT_MARGIN
        self.high = np.array([model.jnt_range[j][1] for j in joints]) - LIMIT_MARGIN
        fingers = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{gripper_prefix}finger_joint{i}")
            for i in (1, 2)
        ]
        self.finger_adr = [int(model.jnt_qposadr[j]) for j in fingers if j >= 0]
        if robot_bodies is None:
            robot_bodies = {
                b
                for b in range(model.nbody)
                if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "").startswith(
                    (arm_prefix, gripper_prefix)
                )
            }
        self.robot_bodies = frozenset(int(b) for b in robot_bodies)
        self.robot_geom = np.isin(model.geom_bodyid, list(self.robot_bodies))
        self._jac = np.zeros((6, model.nv))
        #: A body carried in the hand: its free joint's qpos address, its geoms, its pose in the
        #: grip site's frame.
        self._held: tuple[int, np.ndarray, np.ndarray, np.ndarray] | None = None

    def sync(self, live: mujoco.MjData) -> None:
        """Take the live state (where everything is now)."""
        self.data.qpos[:] = live.qpos
        self.data.qvel[:] = 0.0

    @property
    def q(self) -> np.ndarray:
        """The arm's joint values in the probe."""
        return np.array(self.data.qpos[self.qadr])

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The grip site's position and frame with the arm at ``q``."""
        self.data.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        return np.array(self.data.site_xpos[self.site]), np.array(self.data.site_xmat[self.site]).reshape(
            3, 3
        )

    def relative(self, body: int, pos: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body ``body``'s pose (as the probe has it) in the frame ``pos``, ``rot``."""
        d = self.data
        return rot.T @ (d.xpos[body] - pos), rot.T @ d.xmat[body].reshape(3, 3)

    def hold(self, body: int, pos: np.ndarray, rot: np.ndarray) -> None:
        """Carry ``body`` (a free body) at pose ``pos``, ``rot`` in the grip site's frame: it then
        moves with the hand, and what it touches counts as the robot's (but the robot itself)."""
        adr = int(self.model.jnt_qposadr[self.model.body_jntadr[body]])
        geoms = np.flatnonzero(np.isin(self.model.geom_bodyid, [body]))
        self._held = (adr, geoms, np.asarray(pos, dtype=float), np.asarray(rot, dtype=float))

    def release(self) -> None:
        """Carry nothing."""
        self._held = None

    def _place(self, q: np.ndarray, opening: float | None) -> None:
        """Put the arm at ``q``, the fingers at ``opening`` and a carried body in the hand."""
        m, d = self.model, self.data
        d.qpos[self.qadr] = q
        if opening is not None:
            d.qpos[self.finger_adr[0]] = opening
            d.qpos[self.finger_adr[1]] = -opening
        mujoco.mj_kinematics(m, d)
        if self._held is not None:
            self._carry(d.site_xpos[self.site], d.site_xmat[self.site].reshape(3, 3))
            mujoco.mj_kinematics(m, d)

    def _carry(self, pos: np.ndarray, frame: np.ndarray) -> None:
        """Put the carried body where it hangs with the grip site at ``pos``, ``frame``."""
        assert self._held is not None
        adr, _, rel_pos, rel_rot = self._held
        d = self.data
        d.qpos[adr : adr + 3] = pos + frame @ rel_pos
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (frame @ rel_rot).reshape(-1))
        d.qpos[adr + 3 : adr + 7] = quat

    def solve(
        self,
        pos: np.ndarray,
        rot: np.ndarray | None,
        seed: np.ndarray | None = None,
        rest: np.ndarray | None = None,
        fine: bool = False,
    ) -> np.ndarray | None:
        """Joint values putting the grip site at ``pos`` with frame ``rot`` (None: position only),
        from ``seed`` (default: the probe's current arm), pulled toward ``rest`` in the null space
        (as OSC pulls toward its reset posture), within the tolerances (``fine``: the fine ones);
        None when the pose is out of reach."""
        m, d = self.model, self.data
        fine_tol = (FINE_POS_TOLERANCE, FINE_ROT_TOLERANCE)
        pos_tol, rot_tol = fine_tol if fine else (POS_TOLERANCE, ROT_TOLERANCE)
        q = np.array(seed if seed is not None else self.q, dtype=float)
        rest = q.copy() if rest is None else np.asarray(rest, dtype=float)
        rows = 3 if rot is None else 6
        for _ in range(ITERATIONS):
            here, frame = self.pose(q)
            err = np.zeros(rows)
            err[:3] = pos - here
            if rot is not None:
                err[3:] = rotation_error(rot, frame)
            if np.linalg.norm(err[:3]) < pos_tol and (rot is None or np.linalg.norm(err[3:]) < rot_tol):
                return q
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, self._jac[:3], self._jac[3:], self.site)
            jac = self._jac[:rows][:, self.dadr]
            inv = jac.T @ np.linalg.inv(jac @ jac.T + DAMPING**2 * np.eye(rows))
            step = inv @ err + NULL_GAIN * (np.eye(7) - inv @ jac) @ (rest - q)
            norm = float(np.linalg.norm(step))
            q = np.clip(q + step * min(1.0, MAX_STEP / max(norm, 1e-12)), self.low, self.high)
        return None

    def touches(
        self,
        q: np.ndarray,
        opening: float | None = None,
        ignore: Collection[int] = (),
        clearance: float = 0.0,
        geoms: np.ndarray | None = None,
    ) -> list[Touch]:
        """What the robot (or just ``geoms`` of it) touches with the arm at ``q`` and each finger
        ``opening`` from the centre (None: as they are), within ``clearance``; bodies in ``ignore``
        (a held object, the handle to be grasped) do not count."""
        m, d = self.model, self.data
        mine = self.robot_geom.copy() if geoms is None else np.isin(np.arange(m.ngeom), geoms)
        held = np.zeros(m.ngeom, dtype=bool)
        if self._held is not None:
            held[self._held[1]] = True
            if geoms is None:
                mine |= held
        with margins(m, np.flatnonzero(mine), clearance):
            self._place(q, opening)
            mujoco.mj_collision(m, d)
        return self._contacts(mine, ignore, held, clearance)

    def held_touches(
        self, pos: np.ndarray, frame: np.ndarray, ignore: Collection[int] = (), clearance: float = 0.0
    ) -> list[Touch]:
        """What the carried body alone touches, within ``clearance``, where it hangs with the grip
        site at ``pos``, ``frame``: no inverse kinematics, the arm left as it is and out of the
        count (a place the object itself cannot go is ruled out before the arm is asked)."""
        if self._held is None:
            return []
        m, d = self.model, self.data
        held = np.zeros(m.ngeom, dtype=bool)
        held[self._held[1]] = True
        self._carry(pos, frame)
        mujoco.mj_kinematics(m, d)
        with margins(m, self._held[1], clearance):
            mujoco.mj_collision(m, d)
        return self._contacts(held, ignore, held, clearance)

    def _contacts(
        self, mine: np.ndarray, ignore: Collection[int], held: np.ndarray, clearance: float
    ) -> list[Touch]:
        """The contacts found between ``mine`` and anything but the robot, the carried body and
        the bodies in ``ignore``, nearer than ``clearance``."""
        m, d = self.model, self.data
        skip = np.isin(m.geom_bodyid, list(ignore)) | self.robot_geom | held
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if mine[g1] and not skip[g2]:
                out.append(Touch(g1, g2, float(c.dist)))
            elif mine[g2] and not skip[g1]:
                out.append(Touch(g2, g1, float(c.dist)))
        return [t for t in out if t.distance < clearance]

    def free_path(
        self,
        waypoints: Sequence[tuple[np.ndarray, np.ndarray | None]],
        seed: np.ndarray,
        opening: float | None = None,
        ignore: Collection[int] = (),
        clearance: float = 0.0,
        step: float = PATH_STEP,
        links: tuple[np.ndarray, float] | None = None,
        fine: bool = False,
    ) -> np.ndarray | None:
        """Joint values at the last of ``waypoints`` (grip-site position and frame, each reached
        from the one before in straight steps of at most ``step``), or None where a pose on the
        way is out of reach or touches something (``links``: some geoms, the arm's, that keep a
        wider berth, since OSC's posture strays a little from the probe's; ``fine``: each pose
        solved to the fine tolerances)."""
        q = seed
        here, _ = self.pose(seed)
        for pos, rot in waypoints:
            n = max(1, int(np.ceil(np.linalg.norm(pos - here) / step)))
            for k in range(1, n + 1):
                found = self.solve(here + (pos - here) * k / n, rot, q, fine=fine)
                if found is None or self.touches(found, opening, ignore, clearance):
                    return None
                if links is not None and self.touches(found, opening, ignore, links[1], geoms=links[0]):
                    return None
                q = found
            here = pos
        return q


@contextmanager
def margins(model: mujoco.MjModel, geoms: np.ndarray, value: float) -> Iterator[None]:
    """Give ``geoms`` a collision margin of ``value`` for a while (contacts then report anything
    nearer than that), restoring the model's own afterwards."""
    if value <= 0.0:
        yield
        return
    saved = model.geom_margin[geoms].copy()
    model.geom_margin[geoms] = value
    try:
        yield
    finally:
        model.geom_margin[geoms] = saved
