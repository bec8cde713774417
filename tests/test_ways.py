"""A searched way in is followed pose by pose: `ways.dense` puts poses every step along each
straight run with the frame turning evenly along it, and `ways._corners` keeps of a grid path
only the poses where it turns or the lean changes (no LIBERO)."""

from __future__ import annotations

import numpy as np

from aas_plan.options import ways
from aas_plan.options.control import axis_rotation, rotation_error, top_down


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


def test_corners_keep_the_turns_and_the_changes_of_lean() -> None:
    frame, lean = top_down(0.0), axis_rotation(np.array([1.0, 0.0, 0.0]), -0.1) @ top_down(0.0)
    down = [(np.array([0.0, 0.0, -0.005 * k]), frame) for k in range(4)]
    across = [(np.array([0.0, 0.004 * k, -0.015]), frame) for k in range(1, 4)]
    leaning = [(np.array([0.0, 0.012, -0.015 - 0.005 * k]), lean) for k in range(1, 3)]
    kept = ways._corners(down + across + leaning)
    points = [tuple(np.round(p, 4)) for p, _ in kept]
    assert points[0] == (0.0, 0.0, 0.0) and points[-1] == (0.0, 0.012, -0.025)
    assert (0.0, 0.0, -0.015) in points  # where it turns from down to across
    assert (0.0, 0.004, -0.015) not in points  # the middle of a straight run
    assert (0.0, 0.012, -0.015) in points  # the last pose before the lean changes
    assert (0.0, 0.012, -0.02) in points  # and the first one leaning
    assert len(kept) == 5
