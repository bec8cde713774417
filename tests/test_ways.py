"""A searched way in, on tiny models (no LIBERO): `ways.dense` puts poses every step along each
straight run with the frame turning evenly along it, and `ways._shortcut` joins a grid path's
poses in the fewest straight runs the probe admits."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
from test_reach import ARM, START, YAW

from aas_plan.options import ways
from aas_plan.options.control import axis_rotation, rotation_error, top_down
from aas_plan.options.reach import Probe


def test_dense_steps_along_each_run_and_turns_the_frame_evenly() -> None:
    start, lean = top_down(0.3), axis_rotation(np.array([1.0, 0.0, 0.0]), -0.2) @ top_down(0.3)
    way = [(np.zeros(3), start), (np.array([0.0, 0.05, -0.02]), lean), (np.array([0.0, 0.05, -0.05]), start)]
    out = ways.dense(way, 0.01)
    points = np.array([p for p, _ in out])
    gaps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert gaps.max() <= 0.01 + 1e-9
    assert np.allclose(points[-1], way[-1][0]) and np.allclose(out[-1][1], start)
    first_run = out[1:7]  # 0.054 m in six steps
    angles = [float(np.linalg.norm(rotation_error(f, start))) for _, f in first_run]
    assert np.allclose(np.diff(angles), 0.2 / 6, atol=1e-6)  # an even turn, not all at once
    assert np.allclose(first_run[-1][1], lean, atol=1e-9)


def test_shortcut_joins_what_it_can_and_keeps_the_way_round_a_crate() -> None:
    """On the tiny arm of `test_reach`: a way round a crate in the air, one pose every 2 cm, is
    shortened to a few runs, each clear (so none through the crate), its ends kept; a way in the
    open is one run."""
    model = mujoco.MjModel.from_xml_string(ARM)
    probe = Probe(model, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "gripper0_grip_site"))
    data = mujoco.MjData(model)
    data.qpos[probe.qadr] = START
    crate = model.jnt_qposadr[model.body_jntadr[model.body("crate").id]]
    data.qpos[crate : crate + 3] = [0.32, 0.0, 0.2]  # where the hand would go straight
    probe.sync(data)
    frame = top_down(YAW)

    def solved(points: list[np.ndarray]) -> tuple[ways.Way, list[np.ndarray]]:
        qs, q = [], START
        for p in points:
            found = probe.solve(p, frame, q)
            found = None if found is None else probe.solve(p, frame, found, fine=True)
            assert found is not None
            qs.append(q := found)
        return [(p, frame) for p in points], qs

    back = [np.array([x, -0.14, 0.2]) for x in np.arange(0.32, 0.21, -0.02)]
    across = [np.array([0.22, y, 0.2]) for y in np.arange(-0.12, 0.15, 0.02)]
    on = [np.array([x, 0.14, 0.2]) for x in np.arange(0.24, 0.33, 0.02)]
    way, qs = solved(back + across + on)
    assert all(not probe.touches(q, clearance=ways.CLEARANCE) for q in qs)
    short = ways._shortcut(probe, way, qs, ignore=())
    assert 2 < len(short) < len(way) / 3
    assert np.allclose(short[0][0], way[0][0]) and np.allclose(short[-1][0], way[-1][0])
    q = qs[0]
    for _, (b, _) in itertools.pairwise(short):  # every run is clear, so none goes through it
        q = probe.free_path([(b, frame)], q, clearance=ways.CLEARANCE, step=0.002, fine=True)
        assert q is not None
    straight = probe.free_path([(way[-1][0], frame)], qs[0], clearance=0.0, step=0.002, fine=True)
    assert straight is None  # the crate does stand between the ends

    open_way, open_qs = solved([np.array([0.2, y, 0.3]) for y in np.arange(-0.1, 0.11, 0.02)])
    assert len(ways._shortcut(probe, open_way, open_qs, ignore=())) == 2
