"""The arm as OSC_POSE sees it: the grip site's pose, the fingers' opening, and the 7-D action
that moves the grip site toward a target (delta xyz + axis-angle in [-1, 1], gripper -1 open / +1 close)."""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np

from aas_plan.sim.assets import SimError
from aas_plan.sim.mj import ROBOT_PREFIXES, body_names

#: OSC_POSE's default output scale: action 1 = 5 cm of position, 0.5 rad of rotation.
POS_SCALE = 0.05
ROT_SCALE = 0.5
OPEN, CLOSE, HOLD = -1.0, 1.0, 0.0
#: OSC covers about 40 % of a requested offset in one 50 ms step; ask for more than is left.
GAIN, ROT_GAIN = 2.0, 1.5
#: At full stretch (the elbow at its limit) OSC cannot pull the hand back toward the base (the
#: Jacobian is singular there): pitch the hand toward the base by ``UNSTRETCH_PITCH`` (rad),
#: holding its position, until the elbow is ``BENT`` (rad) off the limit, at most
#: ``UNSTRETCH_STEPS`` steps, when a move must come at least ``PULL_BACK`` (m) nearer the base;
#: the elbow counts as stretched within ``STRETCHED`` of the limit.
STRETCHED, BENT, UNSTRETCH_PITCH, UNSTRETCH_STEPS, PULL_BACK = 0.15, 0.4, 0.3, 20, 0.03

#: How near (m) a `move` must bring the grip site before it ends, coarse to fine: on the way
#: home, through free space, hovering over a target, lining up with it, aligned, touching, in
#: contact, seated, pressed, pinched. The policies pick a tier by name.
TOL_HOME, TOL_FREE, TOL_HOVER, TOL_LINE_UP, TOL_ALIGN = 0.05, 0.02, 0.015, 0.012, 0.01
TOL_TOUCH, TOL_CONTACT, TOL_SEAT, TOL_PRESS, TOL_PINCH = 0.008, 0.006, 0.005, 0.004, 0.003
#: How far (rad) from the target's orientation a move may end.
TOL_ANGLE = 0.05
#: The largest offset (m) one action may ask for: free motion, steady (sliding, dragging),
#: careful (near contact), slow (holding a pose, pressing), creeping (the fingers' own moves).
STEP_FREE, STEP_STEADY, STEP_CAREFUL, STEP_SLOW, STEP_CREEP = 0.05, 0.04, 0.03, 0.02, 0.01
#: The largest turn (rad) one action may ask for.
MAX_TURN = 0.4
#: A grip site that moves less than ``STILL`` (m) in a step is at rest; one that has moved less
#: than it over ``STALL_WINDOW`` steps, turning less than ``STALL_TURN`` (rad), is stalled.
STILL, STALL_WINDOW, STALL_TURN = 0.002, 6, 0.01
#: A wrist turn keeps the last joint this far (rad) inside its range.
WRIST_MARGIN = 0.15
#: `rise_to` rises only from more than this (m) below the height asked for.
RISE_SLACK = 0.01
#: The fingers count as at the opening asked for within this (m).
OPENING_TOL = 0.002

Action = np.ndarray


def top_down(yaw: float) -> np.ndarray:
    """The grip site's frame pointing down with its closing (x) axis at ``yaw`` in the table plane."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


def level(angle: float) -> np.ndarray:
    """The grip site's frame with its approach (z) axis level at ``angle`` in the table plane,
    the fingers closing (x) level across it and its y axis up: a side pinch."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])


def heading(frame: np.ndarray) -> float:
    """The angle (rad) of a grip frame's approach (z) axis in the table plane (a level hand's)."""
    return float(np.arctan2(frame[1, 2], frame[0, 2]))


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles (rad) brought into [-π, π)."""
    out: np.ndarray = (np.asarray(angle, dtype=float) + np.pi) % (2 * np.pi) - np.pi
    return out


Orientation = float | np.ndarray  # a yaw (pointing down) or a full rotation matrix


def as_matrix(orient: Orientation) -> np.ndarray:
    """The grip site's target frame: a yaw means pointing down."""
    return top_down(orient) if isinstance(orient, float | int | np.floating) else np.asarray(orient)


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation matrix by ``angle`` (rad) about the unit vector ``axis``."""
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.asarray(axis, dtype=float), angle)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    return rot.reshape(3, 3)


def rotation_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Axis-angle (world frame) that turns ``current`` into ``target``."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (target @ current.T).reshape(-1))
    vel = np.zeros(3)
    mujoco.mju_quat2Vel(vel, quat, 1.0)
    return vel


class Arm:
    """Reads the Panda's grip site and fingers off live MuJoCo data."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, prefix: str = "gripper0_") -> None:
        self.model, self.data = model, data
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{prefix}grip_site")
        joints = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{prefix}finger_joint{i}") for i in (1, 2)
        ]
        if self.site < 0 or min(joints) < 0:
            raise SimError(f"the model has no Panda gripper named {prefix}*")
        self.finger_qpos = [int(model.jnt_qposadr[j]) for j in joints]
        elbow = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "robot0_joint4")
        self.elbow_qpos = int(model.jnt_qposadr[elbow]) if elbow >= 0 else -1
        self.elbow_limit = float(model.jnt_range[elbow][1]) if elbow >= 0 else np.inf
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0_base")
        self.base = int(base) if base >= 0 else 0
        wrist = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "robot0_joint7")
        self.wrist_qpos = int(model.jnt_qposadr[wrist]) if wrist >= 0 else -1
        self.wrist_range = tuple(model.jnt_range[wrist]) if wrist >= 0 else (-np.inf, np.inf)
        self.bodies = {b for b, name in enumerate(body_names(model)) if name.startswith(ROBOT_PREFIXES)}

    @property
    def pos(self) -> np.ndarray:
        return np.array(self.data.site_xpos[self.site])

    @property
    def mat(self) -> np.ndarray:
        return np.array(self.data.site_xmat[self.site]).reshape(3, 3)

    @property
    def yaw(self) -> float:
        """Yaw of the closing direction (the site's x axis) in the table plane."""
        x = self.mat[:, 0]
        return float(np.arctan2(x[1], x[0]))

    @property
    def base_xy(self) -> np.ndarray:
        """Where the arm's base stands (xy)."""
        return np.array(self.data.xpos[self.base][:2])

    def reach(self, point: np.ndarray) -> float:
        """Horizontal distance (m) of ``point`` from the arm's base."""
        return float(np.linalg.norm(np.asarray(point)[:2] - self.base_xy))

    def stretched(self, margin: float = STRETCHED) -> bool:
        """Whether the elbow is within ``margin`` (rad) of straight (its joint limit)."""
        return self.elbow_qpos >= 0 and float(self.data.qpos[self.elbow_qpos]) > self.elbow_limit - margin

    @property
    def half_opening(self) -> float:
        """How far each finger stands from the centre (0 closed, 0.04 open)."""
        q1, q2 = (self.data.qpos[i] for i in self.finger_qpos)
        return float((q1 - q2) / 2)

    def action(
        self,
        target: np.ndarray,
        yaw: Orientation,
        grip: float,
        max_step: float = STEP_FREE,
        max_turn: float = MAX_TURN,
        level_first: bool = False,
    ) -> Action:
        """One OSC_POSE action toward ``target`` (grip-site position) pointing down at ``yaw``.
        With ``level_first``, a step cut to ``max_step`` keeps its vertical part whole and cuts
        the horizontal (OSC holds a loaded hand up only by what is asked of it vertically: cut
        with the rest, a held thing moving sideways sags by a centimetre)."""
        delta = GAIN * (np.asarray(target, dtype=float) - self.pos)
        norm = np.linalg.norm(delta)
        if norm > max_step and level_first:
            up = float(np.clip(delta[2], -max_step, max_step))
            side = float(np.linalg.norm(delta[:2]))
            room = float(np.sqrt(max_step**2 - up**2))
            delta = np.array([*(delta[:2] * (min(1.0, room / side) if side > 0 else 0.0)), up])
        elif norm > max_step:
            delta *= max_step / norm
        turn = ROT_GAIN * rotation_error(as_matrix(yaw), self.mat)
        angle = np.linalg.norm(turn)
        if angle > max_turn:
            turn *= max_turn / angle
        out = np.zeros(7)
        out[:3] = np.clip(delta / POS_SCALE, -1, 1)
        out[3:6] = np.clip(turn / ROT_SCALE, -1, 1)
        out[6] = grip
        return out

    def error(self, target: np.ndarray, yaw: Orientation) -> tuple[float, float]:
        """Distance (m) and angle (rad) to a target pose."""
        return (
            float(np.linalg.norm(np.asarray(target) - self.pos)),
            float(np.linalg.norm(rotation_error(as_matrix(yaw), self.mat))),
        )


def nearest_yaw(yaw: float, current: float, arm: Arm | None = None, then: float = 0.0) -> float:
    """``yaw + kπ`` (the same pinch) needing the smallest wrist turn that keeps the last joint
    within its range (turning the yaw up turns the wrist joint down), with room left to turn the
    yaw on by ``then`` afterwards (a door the hand will carry round)."""
    base = (yaw - current + np.pi / 2) % np.pi - np.pi / 2
    turns = [base + k * np.pi for k in (-2, -1, 0, 1, 2)]
    if arm is not None and arm.wrist_qpos >= 0:
        q = float(arm.data.qpos[arm.wrist_qpos])
        low, high = arm.wrist_range
        margin = WRIST_MARGIN
        inside = [t for t in turns if all(low + margin < q - t - u < high - margin for u in (0.0, then))]
        turns = inside or [max(turns, key=lambda t: min(q - t - low, high - q + t))]
    return current + min(turns, key=abs)


def move(
    arm: Arm,
    target: np.ndarray,
    yaw: Orientation,
    grip: float,
    tol: float = TOL_TOUCH,
    max_step: float = STEP_FREE,
    max_steps: int = 60,
    settle: bool = False,
    level_first: bool = False,
) -> Iterator[Action]:
    """Actions until the grip site is within ``tol`` of ``target`` at ``yaw`` (and, with
    ``settle``, has come to rest), it stalls against something, or ``max_steps`` pass
    (``level_first``: see `Arm.action`)."""
    trail: list[np.ndarray] = []
    angles: list[float] = []
    unstretched = 0
    for _ in range(max_steps):
        if unstretched < 2 and arm.stretched() and arm.reach(target) < arm.reach(arm.pos) - PULL_BACK:
            unstretched += 1
            yield from unstretch(arm, grip)
            trail.clear()
            angles.clear()
        dist, angle = arm.error(target, yaw)
        pos = arm.pos
        moving = bool(trail) and float(np.linalg.norm(pos - trail[-1])) > STILL
        if dist < tol and angle < TOL_ANGLE and not (settle and moving):
            return
        back = -STALL_WINDOW
        if (
            len(trail) >= STALL_WINDOW
            and float(np.linalg.norm(pos - trail[back])) < STILL
            and angles[back] - angle < STALL_TURN
        ):
            return  # stalled: blocked by contact (or at a pose it cannot reach)
        trail.append(pos)
        angles.append(angle)
        yield arm.action(target, yaw, grip, max_step, level_first=level_first)


def unstretch(arm: Arm, grip: float) -> Iterator[Action]:
    """Bend a straight elbow: pitch the hand toward the base, holding its position (see
    `UNSTRETCH_PITCH`); the next move turns it back."""
    out = np.array([*(arm.pos[:2] - arm.base_xy), 0.0])
    axis = np.cross([0.0, 0.0, 1.0], out / max(float(np.linalg.norm(out)), 1e-9))
    pitched = axis_rotation(axis, UNSTRETCH_PITCH) @ arm.mat
    hold = arm.pos
    for _ in range(UNSTRETCH_STEPS):
        if not arm.stretched(BENT):
            return
        yield arm.action(hold, pitched, grip, STEP_SLOW)


def rise_to(arm: Arm, z: float, yaw: Orientation, grip: float) -> Iterator[Action]:
    """Go straight up to height ``z`` if the grip site is below it."""
    if arm.pos[2] < z - RISE_SLACK:
        yield from move(arm, np.array([*arm.pos[:2], z]), yaw, grip, tol=TOL_HOVER)


def hold(arm: Arm, target: np.ndarray, yaw: Orientation, grip: float, steps: int) -> Iterator[Action]:
    """Keep the pose for ``steps`` steps while the gripper does ``grip``."""
    for _ in range(steps):
        yield arm.action(target, yaw, grip, STEP_SLOW)


def set_opening(
    arm: Arm, half: float, target: np.ndarray, yaw: Orientation, max_steps: int = 20
) -> Iterator[Action]:
    """Bring the fingers to ``half`` opening (each finger's distance from the centre)."""
    for _ in range(max_steps):
        err = arm.half_opening - half
        if abs(err) < OPENING_TOL:
            return
        yield arm.action(target, yaw, CLOSE if err > 0 else OPEN, STEP_CREEP)
