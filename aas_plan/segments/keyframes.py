"""Which frames a segmenter looks at: uniform with a budget, jittered, or at signal change points."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def uniform(T: int, budget: int) -> list[int]:
    """``budget`` frames spread evenly over ``0 … T-1``, both ends included (fewer if T is small)."""
    if T < 1 or budget < 1:
        raise ValueError(f"need T >= 1 and budget >= 1, got T={T}, budget={budget}")
    if budget == 1:
        return [0]
    return sorted({round(i * (T - 1) / (budget - 1)) for i in range(budget)})


def jittered(frames: Sequence[int], j: int, T: int, seed: int = 0) -> list[int]:
    """Each keyframe moved by a random offset in ``[-j, j]`` (clipped to the demo), for
    Stability@Jitter; ``j = 0`` returns the frames unchanged. Deterministic for a seed."""
    if j < 0:
        raise ValueError(f"jitter must be >= 0, got {j}")
    rng = np.random.default_rng(seed)
    offsets = rng.integers(-j, j + 1, size=len(frames)) if j else np.zeros(len(frames), dtype=int)
    moved = np.clip(np.asarray(frames, dtype=int) + offsets, 0, T - 1)
    return sorted(set(moved.tolist()))


def change_points(signal: Sequence[float] | np.ndarray, threshold: float, min_gap: int = 1) -> list[int]:
    """Frames where a 1-D signal (e.g. gripper opening) moves to another level: each frame whose
    value differs from the level at the last change point by more than ``threshold``, at least
    ``min_gap`` frames after it (a change inside the gap shows once the gap has passed, if it
    still holds then)."""
    values = np.asarray(signal, dtype=float)
    if values.ndim != 1:
        raise ValueError("the signal must be one-dimensional")
    points: list[int] = []
    level = values[0] if len(values) else 0.0
    last = -min_gap
    for t, v in enumerate(values):
        if abs(v - level) > threshold and t - last >= min_gap:
            points.append(t)
            level, last = v, t
    return points
