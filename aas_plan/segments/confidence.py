"""Stage III confidence: one documented blend of model score, duration slack and jitter agreement.

    c = (w_model · model_score + w_slack · duration_slack + w_jitter · jitter_agreement)
        / (w_model + w_slack + w_jitter)

every input in [0, 1]. Slack is `duration_slack` (1 mid-range, 0 at or past a bound); jitter
agreement is the mean IoU of the segment across keyframe-jittered runs — when there were no
jittered runs the term is left out and the other two weights renormalised. Thresholding ``c``
gives high-precision subsets (`confident`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from aas_plan.segments.durations import DurationModel, duration_slack
from aas_plan.segments.metrics import interval_iou
from aas_plan.segments.model import Segmentation


@dataclass(frozen=True)
class Weights:
    """Relative weights of the three confidence terms."""

    model: float = 0.5
    slack: float = 0.25
    jitter: float = 0.25

    def __post_init__(self) -> None:
        if min(self.model, self.slack, self.jitter) < 0 or self.model + self.slack + self.jitter == 0:
            raise ValueError("weights must be non-negative and not all zero")


def calibrate(
    model_score: float, slack: float, jitter_agreement: float | None, weights: Weights = Weights()
) -> float:
    """The blended confidence c ∈ [0, 1] (see the module docstring); ``None`` jitter agreement
    (no jittered runs) leaves that term out."""
    terms = [(weights.model, model_score, "model_score"), (weights.slack, slack, "slack")]
    if jitter_agreement is not None:
        terms.append((weights.jitter, jitter_agreement, "jitter_agreement"))
    for _, value, name in terms:
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"{name} must lie in [0, 1], got {value}")
    total = sum(w for w, _, _ in terms)
    if total == 0:
        raise ValueError("the weights of the terms present are all zero")
    return sum(w * v for w, v, _ in terms) / total


def jitter_agreement(reference: Segmentation, jittered: Sequence[Segmentation], index: int) -> float | None:
    """Mean IoU of segment ``index`` between the reference run and each jittered run (None
    without jittered runs)."""
    ref = reference.segments[index]
    values = [
        interval_iou((ref.start, ref.end), (run.segments[index].start, run.segments[index].end))
        if index < len(run.segments)
        else 0.0
        for run in jittered
    ]
    return float(np.mean(values)) if values else None


def with_confidence(
    segmentation: Segmentation,
    jittered: Sequence[Segmentation] = (),
    durations: DurationModel | None = None,
    task: str | None = None,
    weights: Weights = Weights(),
) -> Segmentation:
    """The segmentation with each segment's confidence recomputed: its current confidence is
    taken as the model score, blended with its duration slack and its jitter agreement."""
    durations = durations or DurationModel.from_schema()
    segments = []
    for i, seg in enumerate(segmentation.segments):
        slack = duration_slack(seg.duration, durations.bounds(seg.op, task))
        agree = jitter_agreement(segmentation, jittered, i)
        segments.append(
            seg.model_copy(update={"confidence": calibrate(seg.confidence, slack, agree, weights)})
        )
    return segmentation.model_copy(update={"segments": tuple(segments)})


def confident(segmentations: Sequence[Segmentation], threshold: float) -> list[Segmentation]:
    """Segmentations whose every segment reaches ``threshold`` (a high-precision subset)."""
    return [s for s in segmentations if all(seg.confidence >= threshold for seg in s.segments)]
