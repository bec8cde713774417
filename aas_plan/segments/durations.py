"""How long each class of atomic action may last: schema defaults, overrides, and fits to data."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from aas_plan.schema.libero import LIBERO_SCHEMA
from aas_plan.schema.model import Duration, Schema
from aas_plan.segments.model import Segmentation


@dataclass(frozen=True)
class DurationModel:
    """Duration bounds per operator class, in frames (inclusive), with per-task overrides.

    Lookup order for ``bounds(op, task)``: the task's override, the class override, the schema.
    """

    defaults: Mapping[str, Duration]
    classes: Mapping[str, Duration] = field(default_factory=dict)
    tasks: Mapping[str, Mapping[str, Duration]] = field(default_factory=dict)

    @classmethod
    def from_schema(cls, schema: Schema = LIBERO_SCHEMA) -> DurationModel:
        """The schema's own bounds (e.g. place_in 30–120 frames)."""
        return cls(defaults={op.name: op.duration for op in schema.operators})

    def bounds(self, op: str, task: str | None = None) -> Duration:
        """The bounds that apply to ``op`` in ``task``."""
        if task is not None and op in self.tasks.get(task, {}):
            return self.tasks[task][op]
        if op in self.classes:
            return self.classes[op]
        if op in self.defaults:
            return self.defaults[op]
        raise KeyError(f"no duration bounds for operator {op!r}; known: {sorted(self.defaults)}")

    def with_class(self, op: str, duration: Duration) -> DurationModel:
        """A copy with ``op``'s bounds overridden for every task."""
        return DurationModel(self.defaults, {**self.classes, op: duration}, self.tasks)

    def with_task(self, task: str, op: str, duration: Duration) -> DurationModel:
        """A copy with ``op``'s bounds overridden in one task."""
        per_task = {**self.tasks, task: {**self.tasks.get(task, {}), op: duration}}
        return DurationModel(self.defaults, self.classes, per_task)

    def fit(
        self,
        segmentations: Iterable[Segmentation],
        quantiles: tuple[float, float] = (0.02, 0.98),
        min_samples: int = 5,
    ) -> DurationModel:
        """Class bounds from accepted data: the given quantiles of each class's durations.
        Classes with fewer than ``min_samples`` segments keep their current bounds."""
        lo_q, hi_q = quantiles
        if not 0.0 <= lo_q < hi_q <= 1.0:
            raise ValueError(f"quantiles must satisfy 0 <= low < high <= 1, got {quantiles}")
        samples: dict[str, list[int]] = {}
        for seg in (s for sg in segmentations for s in sg.segments):
            samples.setdefault(seg.op, []).append(seg.duration)
        classes = dict(self.classes)
        for op, values in samples.items():
            if len(values) >= min_samples:
                lo, hi = np.quantile(np.asarray(values, dtype=float), [lo_q, hi_q])
                classes[op] = Duration(min_frames=max(1, int(np.floor(lo))), max_frames=int(np.ceil(hi)))
        return DurationModel(self.defaults, classes, self.tasks)


def duration_slack(frames: int, bounds: Duration) -> float:
    """How far a span sits inside its bounds, in [0, 1]: 1 at the middle of [d_min, d_max],
    falling linearly to 0 at either bound, 0 outside. ``d_min == d_max`` gives 1 on the bound."""
    lo, hi = bounds.min_frames, bounds.max_frames
    if not lo <= frames <= hi:
        return 0.0
    half = (hi - lo) / 2
    return 1.0 if half == 0 else min(frames - lo, hi - frames) / half
