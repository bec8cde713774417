"""The robot's low-dim observations computed from states in plain MuJoCo are robosuite's own, on
real LIBERO scenes: LIBERO's loaders read them from every file aas_plan writes."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from aas_plan.sim.proprio import axis_angle, proprio


def test_axis_angle_keeps_robosuites_convention() -> None:
    half = np.sqrt(0.5)
    quats = np.array([[0, 0, 0, 1.0], [0, 0, half, half], [0, 0, -half, -half]])  # xyzw
    out = axis_angle(quats)
    assert np.allclose(out[0], 0) and np.allclose(out[1], [0, 0, np.pi / 2])
    # the same rotation with w < 0: robosuite keeps the angle 2·acos(w) = 3π/2, as LIBERO's files do
    assert np.allclose(out[2], [0, 0, -1.5 * np.pi])


@pytest.mark.libero
def test_proprio_is_robosuites_observables(libero_task: Callable[[str, str], Path]) -> None:
    import robosuite.utils.transform_utils as T

    from aas_plan.sim.assets import compile_model
    from aas_plan.sim.libero_env import recording_env

    env, xml = recording_env(libero_task("libero_goal", "put_the_bowl_on_the_plate"))
    try:
        rng = np.random.default_rng(0)
        states, seen = [], []
        for _ in range(25):
            env.step(np.r_[rng.uniform(-0.6, 0.6, 6), rng.choice([-1.0, 1.0])])
            env.sim.forward()  # observables of this state, not of the substep before it
            seen.append(env.env._get_observations(force_update=True))
            states.append(env.sim.get_state().flatten())
        low = proprio(compile_model(xml), np.asarray(states))
        want = {
            "obs/joint_states": [o["robot0_joint_pos"] for o in seen],
            "obs/gripper_states": [o["robot0_gripper_qpos"] for o in seen],
            "obs/ee_pos": [o["robot0_eef_pos"] for o in seen],
            "obs/ee_ori": [T.quat2axisangle(o["robot0_eef_quat"]) for o in seen],
            "robot_states": [env.env.get_robot_state_vector(o) for o in seen],
        }
        for name, values in want.items():
            np.testing.assert_allclose(low[name], np.asarray(values), atol=1e-9, err_msg=name)
        assert np.ptp(low["obs/ee_pos"], axis=0).max() > 0.01  # the arm did move
    finally:
        env.close()
