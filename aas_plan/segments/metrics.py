"""The paper's metrics: SeqAcc, EditSim, Cnt/Ord, IoU_idx, MAE, Stability@Jitter, Kendall's W.

Conventions: frames inclusive (a segment ``[s, e]`` holds ``e - s + 1`` frames); steps are paired
by index; a label is an operator with its arguments.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from aas_plan.segments.model import Label, Segment, Segmentation, SegmentationError


def interval_iou(a: tuple[int, int], b: tuple[int, int]) -> float:
    """IoU of two inclusive frame intervals, in [0, 1]."""
    inter = min(a[1], b[1]) - max(a[0], b[0]) + 1
    if inter <= 0:
        return 0.0
    union = (a[1] - a[0] + 1) + (b[1] - b[0] + 1) - inter
    return inter / union


def levenshtein(a: Sequence[object], b: Sequence[object]) -> int:
    """Edit distance between two label sequences (insert, delete, substitute cost 1)."""
    previous = list(range(len(b) + 1))
    for i, x in enumerate(a, start=1):
        current = [i]
        for j, y in enumerate(b, start=1):
            current.append(min(previous[j] + 1, current[j - 1] + 1, previous[j - 1] + (x != y)))
        previous = current
    return previous[-1]


def seq_acc(pred: Sequence[Label], gold: Sequence[Label]) -> float:
    """1 when the predicted label sequence equals the gold one exactly, else 0."""
    return float(list(pred) == list(gold))


def edit_sim(pred: Sequence[Label], gold: Sequence[Label]) -> float:
    """EditSim = 1 − Lev(ŷ, y) / max(K, |ŷ|) (1 for two empty sequences)."""
    longest = max(len(gold), len(pred))
    return 1.0 if longest == 0 else 1.0 - levenshtein(pred, gold) / longest


def cnt_ord(pred: Sequence[Label], gold: Sequence[Label]) -> float:
    """Cnt/Ord: 1 when the count is K and the labels come in the plan's order, else 0."""
    return float(len(pred) == len(gold) and all(p == g for p, g in zip(pred, gold, strict=False)))


def _spans(segments: Sequence[Segment]) -> list[tuple[int, int]]:
    return [(s.start, s.end) for s in segments]


def iou_idx(pred: Sequence[Segment], gold: Sequence[Segment]) -> float:
    """Mean interval IoU over steps, paired by index; a missing or extra step scores 0."""
    longest = max(len(pred), len(gold))
    if longest == 0:
        return 1.0
    pairs = zip(_spans(pred), _spans(gold), strict=False)
    return sum(interval_iou(p, g) for p, g in pairs) / longest


def boundary_mae(pred: Sequence[Segment], gold: Sequence[Segment]) -> tuple[float, float, float]:
    """Mean absolute error of start, end and duration (frames) over the paired steps."""
    pairs = list(zip(pred, gold, strict=False))
    if not pairs:
        return (float("nan"),) * 3
    start = np.mean([abs(p.start - g.start) for p, g in pairs])
    end = np.mean([abs(p.end - g.end) for p, g in pairs])
    dur = np.mean([abs(p.duration - g.duration) for p, g in pairs])
    return float(start), float(end), float(dur)


def stability_at_jitter(reference: Segmentation, jittered: Sequence[Segmentation]) -> float:
    """Stability@Jitter: mean IoU_idx between the jitter-0 run and each jittered (±j) run."""
    if not jittered:
        raise ValueError("stability needs at least one jittered run")
    return float(np.mean([iou_idx(run.segments, reference.segments) for run in jittered]))


def _average_ranks(row: np.ndarray) -> tuple[np.ndarray, float]:
    """Ranks 1…n with ties sharing their average rank, and the tie term Σ(t³ − t)."""
    order = np.argsort(row, kind="stable")
    ranks = np.empty(len(row), dtype=float)
    ties = 0.0
    i = 0
    values = row[order]
    while i < len(row):
        j = i
        while j + 1 < len(row) and values[j + 1] == values[i]:
            j += 1
        ranks[order[i : j + 1]] = (i + j) / 2 + 1
        t = j - i + 1
        ties += t**3 - t
        i = j + 1
    return ranks, ties


def kendalls_w(scores: Sequence[Sequence[float]]) -> float:
    """Kendall's coefficient of concordance W of m runs (rows) scoring n items (columns), with
    the tie correction: W = 12 S / (m² (n³ − n) − m Σ_j T_j), T_j = Σ (t³ − t) over row j's ties."""
    matrix = np.asarray(scores, dtype=float)
    if matrix.ndim != 2 or matrix.shape[0] < 2 or matrix.shape[1] < 2:
        raise ValueError("Kendall's W needs at least 2 runs of at least 2 items")
    m, n = matrix.shape
    ranked = [_average_ranks(row) for row in matrix]
    totals = np.sum([r for r, _ in ranked], axis=0)
    s = float(np.sum((totals - totals.mean()) ** 2))
    denominator = m**2 * (n**3 - n) - m * sum(t for _, t in ranked)
    return 1.0 if denominator == 0 else 12 * s / denominator


@dataclass(frozen=True)
class PairMetrics:
    """The per-demo metrics of one predicted segmentation against its gold one."""

    demo: str
    seq_acc: float
    edit_sim: float
    cnt_ord: float
    iou: float
    mae_start: float
    mae_end: float
    mae_dur: float


def compare(pred: Segmentation, gold: Segmentation, attempts: bool = False) -> PairMetrics:
    """Every per-demo metric of ``pred`` against ``gold``: the segments that count of each
    (`Segmentation.counted`: failed attempts merged into what follows them), or with
    ``attempts`` every segment, failed attempts as steps of their own."""
    if not attempts:
        pred, gold = pred.counted(), gold.counted()
    p, g = pred.labels, gold.labels
    mae = boundary_mae(pred.segments, gold.segments)
    return PairMetrics(
        gold.demo, seq_acc(p, g), edit_sim(p, g), cnt_ord(p, g), iou_idx(pred.segments, gold.segments), *mae
    )


def mean_metrics(pairs: Sequence[PairMetrics]) -> dict[str, float]:
    """Means over pairs, keyed ``seq_acc``, ``edit_sim``, ``cnt_ord``, ``iou``, ``mae_*``."""
    keys = ("seq_acc", "edit_sim", "cnt_ord", "iou", "mae_start", "mae_end", "mae_dur")
    if not pairs:
        raise ValueError("no pairs to average")
    return {k: float(np.nanmean([getattr(p, k) for p in pairs])) for k in keys}


def pair_by_demo(
    pred: Sequence[Segmentation], gold: Sequence[Segmentation]
) -> list[tuple[Segmentation, Segmentation]]:
    """Pairs with the same demo id, in gold order; a gold demo without a prediction is an error."""
    by_demo = {p.demo: p for p in pred}
    missing = [g.demo for g in gold if g.demo not in by_demo]
    if missing:
        raise SegmentationError(f"no prediction for demo(s) {missing}")
    return [(by_demo[g.demo], g) for g in gold]


@dataclass(frozen=True)
class DatasetSummary:
    """A row of the paper's Table 1: how many demos segmented, and what they hold."""

    demos: int
    successful: int
    success_rate: float
    mean_segments_per_demo: float
    mean_trajectory_length: float


def dataset_summary(accepted: Sequence[Segmentation], demos: int) -> DatasetSummary:
    """Figures over a dataset of ``demos`` demonstrations of which ``accepted`` were segmented."""
    if demos <= 0:
        raise ValueError("a dataset needs at least one demonstration")
    n = len(accepted)
    return DatasetSummary(
        demos=demos,
        successful=n,
        success_rate=n / demos,
        mean_segments_per_demo=float(np.mean([len(s.segments) for s in accepted])) if n else 0.0,
        mean_trajectory_length=float(np.mean([s.T for s in accepted])) if n else 0.0,
    )
