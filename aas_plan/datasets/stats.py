"""Per-feature statistics as LeRobot keeps them (``meta/stats.json``, the episodes' ``stats/``):
min, max, mean, std, count and the quantiles q01 … q99 of each dimension — images per channel,
shape (C, 1, 1), in [0, 1], on up to 100 evenly spaced frames — and their pooling over episodes."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
QUANTILE_KEYS = tuple(f"q{round(q * 100):02d}" for q in QUANTILES)
#: Frames sampled from an episode's video for its image statistics (LeRobot's ``sample_indices``).
IMAGE_SAMPLES = 100

Stats = dict[str, np.ndarray]


def numeric_stats(values: np.ndarray) -> Stats:
    """Statistics over the frames (axis 0) of (n,) or (n, d) values; each (d,) — (1,) for scalars."""
    x = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    out = {
        "min": x.min(axis=0),
        "max": x.max(axis=0),
        "mean": x.mean(axis=0),
        "std": x.std(axis=0),
        "count": np.array([len(x)]),
    }
    for key, q in zip(QUANTILE_KEYS, np.quantile(x, QUANTILES, axis=0), strict=True):
        out[key] = q
    return out


def image_stats(frames: np.ndarray) -> Stats:
    """Per-channel statistics of (n, H, W, C) uint8 frames, each (C, 1, 1) in [0, 1], on up to
    `IMAGE_SAMPLES` evenly spaced frames (``count`` is how many). Exact, and fast: from each
    channel's histogram of its 256 values."""
    frames = np.asarray(frames)
    picks = np.unique(np.linspace(0, len(frames) - 1, min(IMAGE_SAMPLES, len(frames))).round().astype(int))
    x = frames[picks].astype(np.uint8, copy=False)
    level = np.arange(256) / 255.0
    rows: dict[str, list[float]] = {}
    for c in range(x.shape[-1]):
        counts = np.bincount(x[..., c].ravel(), minlength=256)
        n = counts.sum()
        mean = float(counts @ level) / n
        seen = np.flatnonzero(counts)
        found = {
            "min": level[seen[0]],
            "max": level[seen[-1]],
            "mean": mean,
            "std": float(np.sqrt(counts @ (level - mean) ** 2 / n)),
        }
        cumulative = np.cumsum(counts)
        for key, q in zip(QUANTILE_KEYS, QUANTILES, strict=True):  # numpy's linear method, on counts
            rank = q * (n - 1)
            low, high = level[np.searchsorted(cumulative, [np.floor(rank), np.ceil(rank)], side="right")]
            found[key] = low + (high - low) * (rank - np.floor(rank))
        for key, value in found.items():
            rows.setdefault(key, []).append(float(value))
    out = {key: np.array(values).reshape(-1, 1, 1) for key, values in rows.items()}
    out["count"] = np.array([len(picks)])
    return out


def pooled(episodes: Iterable[Mapping[str, Mapping[str, Any]]]) -> dict[str, Stats]:
    """The dataset's statistics from its episodes': min of the minima, max of the maxima, the
    count-weighted mean, the pooled variance (within and between episodes), the summed count;
    quantiles as the count-weighted mean of the episodes' (exact ones need every frame)."""
    by_feature: dict[str, list[Mapping[str, Any]]] = {}
    for stats in episodes:
        for feature, values in stats.items():
            by_feature.setdefault(feature, []).append(values)
    out: dict[str, Stats] = {}
    for feature, parts in by_feature.items():
        counts = np.array([float(np.asarray(p["count"]).reshape(-1)[0]) for p in parts])
        w = (counts / counts.sum()).reshape(-1, *([1] * np.asarray(parts[0]["mean"]).ndim))
        means = np.stack([np.asarray(p["mean"], dtype=np.float64) for p in parts])
        stds = np.stack([np.asarray(p["std"], dtype=np.float64) for p in parts])
        mean = (w * means).sum(axis=0)
        variance = (w * (stds**2 + (means - mean) ** 2)).sum(axis=0)
        feature_stats: Stats = {
            "min": np.min(np.stack([np.asarray(p["min"], dtype=np.float64) for p in parts]), axis=0),
            "max": np.max(np.stack([np.asarray(p["max"], dtype=np.float64) for p in parts]), axis=0),
            "mean": mean,
            "std": np.sqrt(variance),
            "count": np.array([int(counts.sum())]),
        }
        for key in QUANTILE_KEYS:
            if all(key in p for p in parts):
                feature_stats[key] = (
                    w * np.stack([np.asarray(p[key], dtype=np.float64) for p in parts])
                ).sum(axis=0)
        out[feature] = feature_stats
    return out


def to_lists(stats: Mapping[str, Mapping[str, Any]], quantiles: bool = True) -> dict[str, dict[str, Any]]:
    """Statistics as JSON-ready nested lists (without the quantiles for LeRobot v2.1)."""
    return {
        feature: {
            key: np.asarray(value).tolist()
            for key, value in values.items()
            if quantiles or key not in QUANTILE_KEYS
        }
        for feature, values in stats.items()
    }
