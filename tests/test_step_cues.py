"""The state segmenter's motion cues read over spans of frames: which frames were evaluated
(every frame, keyframes, jittered keyframes) hardly changes them, so neither do the cuts."""

from __future__ import annotations

import numpy as np

from aas_plan.segments.keyframes import jittered
from aas_plan.sim.state_segmenter import StepCues


def _corner(T: int = 60) -> StepCues:
    """The grip site going +x for 30 frames, then +y, 1 cm a frame; one step acting at (0.3, 1)."""
    t = np.arange(T, dtype=float)
    where = np.stack([np.minimum(t, 30) * 0.01, np.maximum(t - 30, 0) * 0.01, np.zeros(T)], axis=1)
    focus = np.tile([0.3, 1.0, 0.0], (1, T, 1))
    return StepCues(np.arange(T), np.zeros((1, T), bool), np.zeros((1, T), bool), where, focus)


def test_turn_and_heading_are_the_same_on_keyframes_as_on_every_frame() -> None:
    every = _corner()
    turn, heading = every.turn(3), every.heading(3, min_move=0.005)
    assert turn[30] > 0.2 and turn[10] < 1e-9 and turn[50] < 1e-9  # the corner, and straight runs
    assert heading[0, 45] > 0.99 and heading[0, 10] < 0.3  # heading for (0.3, 1) once it turns
    for seed in (1, 2, 3):
        frames = jittered(list(range(0, 60, 2)), 2, 60, seed=seed)
        some = every.at(frames)
        rows = np.asarray(some.frames)
        # a full span either side, clear of the corner (which keyframes either side cut short)
        inner = (rows >= rows[0] + 3) & (rows <= rows[-1] - 3) & (np.abs(rows - 30) > 7)
        assert inner.sum() >= 10
        assert np.allclose(some.turn(3)[inner], turn[rows][inner], atol=1e-9)
        assert np.allclose(some.heading(3, 0.005)[0][inner], heading[0, rows][inner], atol=1e-9)
        assert some.turn(3)[np.abs(rows - 30) <= 2].max() > 0.2  # and the corner is still one
        # the speed between keyframes is the mean over the frames between them
        assert np.allclose(some.speed()[:-1], 0.01, atol=0.003)


def test_held_sums_each_run_of_beta_as_a_loop_over_the_frames_does() -> None:
    """`_held` (one cumsum a run) equals, bit for bit, the frame-by-frame loop it replaced."""
    from aas_plan.sim.state_segmenter import _held

    rng = np.random.default_rng(3)
    for n in (1, 2, 7, 300):
        beta = rng.random((4, n)) < 0.7
        beta[1] = True  # β holding throughout (frame 0 still counts as a failure)
        beta[2] = False
        moving = rng.random(n) * rng.integers(0, 3, n) / 1.37
        loop = np.zeros((4, n))
        for i in range(1, n):
            loop[:, i] = np.where(beta[:, i], loop[:, i - 1] + moving[i - 1], 0.0)
        assert _held(beta, moving).tobytes() == loop.tobytes()
