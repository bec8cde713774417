"""The kinematic probe on a tiny seven-joint arm (no LIBERO): inverse kinematics reaches what is
in reach and refuses what is not, contacts and near misses are found where they are, a straight
path is refused where a wall stands on it, and a carried body counts as the robot's."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from aas_plan.options.control import top_down
from aas_plan.options.reach import Probe

ARM = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.1"/>
    <body name="robot0_base" pos="0 0 0">
      <body name="robot0_link1"><joint name="robot0_joint1" axis="0 0 1" range="-2.9 2.9"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.1" size="0.03"/>
        <body name="robot0_link2" pos="0 0 0.1"><joint name="robot0_joint2" axis="0 1 0" range="-1.8 1.8"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
          <body name="robot0_link3" pos="0 0 0.3"><joint name="robot0_joint3" axis="0 0 1" range="-2.9 2.9"/>
            <inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-3"/>
            <body name="robot0_link4"><joint name="robot0_joint4" axis="0 1 0" range="-3.0 3.0"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
              <body name="robot0_link5" pos="0 0 0.3">
                <joint name="robot0_joint5" axis="0 0 1" range="-2.9 2.9"/>
            <inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-3"/>
                <body name="robot0_link6"><joint name="robot0_joint6" axis="0 1 0" range="-3.0 3.0"/>
                  <geom type="capsule" fromto="0 0 0 0 0 0.1" size="0.025"/>
                  <body name="robot0_link7" pos="0 0 0.1">
                    <joint name="robot0_joint7" axis="0 0 1" range="-2.9 2.9"/>
            <inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-3"/>
                    <body name="gripper0_hand">
                      <geom name="hand" type="box" size="0.02 0.06 0.02" pos="0 0 0.02"/>
                      <site name="gripper0_grip_site" pos="0 0 0.1"/>
                      <body name="gripper0_left" pos="0 0.03 0.07">
                        <joint name="gripper0_finger_joint1" type="slide" axis="0 1 0" range="-0.01 0.04"/>
                        <geom type="box" size="0.008 0.005 0.03"/>
                      </body>
                      <body name="gripper0_right" pos="0 -0.03 0.07">
                        <joint name="gripper0_finger_joint2" type="slide" axis="0 1 0" range="-0.04 0.01"/>
                        <geom type="box" size="0.008 0.005 0.03"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="wall" pos="0.45 0 0.15"><geom name="wall" type="box" size="0.01 0.3 0.15"/></body>
    <body name="crate"><freejoint/><geom name="crate" type="box" size="0.03 0.03 0.03" mass="0.1"/></body>
  </worldbody>
</mujoco>
"""

#: A bent posture with the hand pointing down, away from the straight-up singularity.
START = np.array([0.0, 0.3, 0.0, 1.6, 0.0, 1.24, 0.0])
#: The hand's yaw there (its closing axis points back toward the base).
YAW = np.pi


@pytest.fixture
def probe() -> Probe:
    model = mujoco.MjModel.from_xml_string(ARM)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "gripper0_grip_site")
    probe = Probe(model, site)
    data = mujoco.MjData(model)
    data.qpos[probe.qadr] = START
    crate = model.jnt_qposadr[model.body_jntadr[model.body("crate").id]]
    data.qpos[crate : crate + 3] = [-0.4, 0.0, 0.03]  # on the floor, out of the way
    probe.sync(data)
    return probe


def _name(probe: Probe, geom: int) -> str:
    return mujoco.mj_id2name(probe.model, mujoco.mjtObj.mjOBJ_GEOM, geom) or ""


def test_ik_reaches_a_pose_in_reach(probe: Probe) -> None:
    target, frame = np.array([0.25, 0.15, 0.35]), top_down(YAW + 0.5)
    q = probe.solve(target, frame, START)
    assert q is not None
    pos, rot = probe.pose(q)
    assert np.linalg.norm(pos - target) < 0.005
    assert np.allclose(rot, frame, atol=0.05)
    assert np.all(q >= probe.low) and np.all(q <= probe.high)


def test_ik_refuses_what_is_out_of_reach(probe: Probe) -> None:
    assert probe.solve(np.array([1.5, 0.0, 0.3]), None, START) is None


def test_touches_finds_contacts_and_near_misses(probe: Probe) -> None:
    # the arm a few centimetres from the wall: no contact, but near misses within 4 cm
    near = probe.solve(np.array([0.40, 0.0, 0.25]), top_down(YAW), START)
    assert near is not None
    assert not probe.touches(near, 0.04)
    close = probe.touches(near, 0.04, clearance=0.04)
    assert close and all(_name(probe, t.other_geom) == "wall" and 0 < t.distance < 0.04 for t in close)
    # pushed into the wall
    into = probe.solve(np.array([0.45, 0.0, 0.20]), top_down(YAW), near)
    assert into is not None
    assert any(_name(probe, t.other_geom) == "wall" and t.distance < 0 for t in probe.touches(into, 0.04))
    # a body the caller expects to touch does not count
    wall = probe.model.body("wall").id
    assert not probe.touches(into, 0.04, ignore=[wall])


def test_free_path_stops_at_a_wall(probe: Probe) -> None:
    start = probe.solve(np.array([0.30, 0.0, 0.20]), top_down(YAW), START)
    assert start is not None
    along = probe.free_path([(np.array([0.30, 0.15, 0.20]), top_down(YAW))], start, 0.04)
    assert along is not None  # beside the wall, parallel to it
    through = probe.free_path([(np.array([0.55, 0.0, 0.20]), top_down(YAW))], start, 0.04)
    assert through is None  # through it


def test_a_carried_body_counts_as_the_robots(probe: Probe) -> None:
    """A crate hanging under the grip site hits the wall's top edge where the hand alone passes."""
    q = probe.solve(np.array([0.34, 0.0, 0.34]), top_down(YAW), START)
    assert q is not None
    assert not probe.touches(q, 0.04)
    crate = probe.model.body("crate").id
    # 11 cm toward the wall and 7 cm down, in the grip frame (its x axis points back at the base)
    probe.hold(crate, np.array([-0.11, 0.0, 0.07]), np.eye(3))
    try:
        hits = probe.touches(q, 0.04)
        pairs = {(_name(probe, t.robot_geom), _name(probe, t.other_geom)) for t in hits}
        assert ("crate", "wall") in pairs
    finally:
        probe.release()
    assert not probe.touches(q, 0.04)


def test_a_carried_body_alone_is_checked_where_it_would_hang(probe: Probe) -> None:
    """Without inverse kinematics: the crate, carried 11 cm along the grip frame's x and 7 cm
    down, meets the wall where the grip site stands just short of it, and nothing in open space;
    the arm itself (wherever it is) is never counted."""
    crate = probe.model.body("crate").id
    probe.hold(crate, np.array([-0.11, 0.0, 0.07]), np.eye(3))
    try:
        frame = top_down(YAW)  # its x axis points back at the base: the crate hangs toward the wall
        at_wall = probe.held_touches(np.array([0.34, 0.0, 0.34]), frame)
        assert {_name(probe, t.robot_geom) for t in at_wall} == {"crate"}
        assert {_name(probe, t.other_geom) for t in at_wall} == {"wall"}
        assert not probe.held_touches(np.array([0.0, 0.3, 0.5]), frame)
        near = probe.held_touches(np.array([0.30, 0.0, 0.34]), frame, clearance=0.05)
        assert near and all(0 < t.distance < 0.05 for t in near)  # a near miss within the clearance
    finally:
        probe.release()
    assert not probe.held_touches(np.array([0.34, 0.0, 0.34]), top_down(YAW))  # nothing carried
