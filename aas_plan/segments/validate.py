"""Stage III: accept a segmentation only if its count, order (one the plan allows) and durations
fit the plan."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from aas_plan.planning.result import Plan, Step
from aas_plan.segments.durations import DurationModel
from aas_plan.segments.model import Label, Segmentation


@dataclass(frozen=True)
class Check:
    """One failed (or passed) check: which, for which segment, and by how much."""

    check: str  # "count" | "order" | "duration"
    passed: bool
    detail: str
    segment: int | None = None
    amount: int = 0  # frames outside the bounds, or the count difference


@dataclass(frozen=True)
class ValidationReport:
    """The verdict on one segmentation; ``accepted`` only when every check passed."""

    demo: str
    checks: tuple[Check, ...]

    @property
    def accepted(self) -> bool:
        """Count, order and every duration passed."""
        return all(c.passed for c in self.checks)

    @property
    def failures(self) -> tuple[Check, ...]:
        """The checks that failed."""
        return tuple(c for c in self.checks if not c.passed)

    def __str__(self) -> str:
        head = f"{self.demo}: {'accepted' if self.accepted else 'rejected'}"
        return "\n".join(
            [head, *(f"  {'ok  ' if c.passed else 'FAIL'} {c.check}: {c.detail}" for c in self.checks)]
        )


def _labels(plan: Plan | Sequence[Step] | Sequence[Label]) -> list[Label]:
    steps = plan.steps if isinstance(plan, Plan) else plan
    return [(s.op, tuple(s.args)) if isinstance(s, Step) else (s[0], tuple(s[1])) for s in steps]


def _show(label: Label) -> str:
    return f"{label[0]}({', '.join(label[1])})"


def _expected(
    segmentation: Segmentation, labels: list[Label], orders: Sequence[Sequence[int]] | None
) -> tuple[list[Label], str]:
    """The labels the segments should carry: the plan's in an allowed ordering they follow (the
    one the segmentation names, if any; the plan's own where none fits), and why not, if not."""
    allowed = [tuple(o) for o in orders] if orders else [tuple(range(len(labels)))]
    named = segmentation.order
    valid = [o for o in allowed if sorted(o) == list(range(len(labels)))]
    for order in [named] if named is not None else valid:
        if order in valid:
            permuted = [labels[i] for i in order]
            if named is not None or [s.label for s in segmentation.segments] == permuted:
                return permuted, ""
    if named is None:
        return labels, ""
    why = f"the segments follow the plan's steps in order {list(named)}, which it does not allow"
    return ([labels[i] for i in named] if sorted(named) == list(range(len(labels))) else labels), why


def validate(
    segmentation: Segmentation,
    plan: Plan | Sequence[Step] | Sequence[Label],
    durations: DurationModel | None = None,
    task: str | None = None,
    orders: Sequence[Sequence[int]] | None = None,
) -> ValidationReport:
    """Count (= K), Order (labels follow the plan in one of ``orders``, the orderings of its step
    indices it allows, `aas_plan.planning.orders`; only its own when None; times increase),
    Duration (each span within its class's bounds, task overrides first). Coverage and
    contiguity hold by construction. The segments that count are checked: failed attempts
    merged into what follows them (`Segmentation.counted`)."""
    segmentation = segmentation.counted()
    durations = durations or DurationModel.from_schema()
    expected, disallowed = _expected(segmentation, _labels(plan), orders)
    segs = segmentation.segments
    checks = [
        Check(
            "count",
            len(segs) == len(expected),
            f"{len(segs)} segments for {len(expected)} plan steps",
            amount=len(segs) - len(expected),
        )
    ]
    if disallowed:
        checks.append(Check("order", False, disallowed))
    wrong = [i for i, (s, e) in enumerate(zip(segs, expected, strict=False)) if s.label != e]
    for i in wrong:
        checks.append(
            Check(
                "order",
                False,
                f"segment {i} is {_show(segs[i].label)}, the plan says {_show(expected[i])}",
                segment=i,
            )
        )
    if not wrong and not disallowed:
        checks.append(Check("order", True, "labels follow the plan and start times increase"))
    for i, seg in enumerate(segs):
        try:
            bounds = durations.bounds(seg.op, task)
        except KeyError as err:
            checks.append(Check("duration", False, str(err.args[0]), segment=i))
            continue
        lo, hi = bounds.min_frames, bounds.max_frames
        outside = lo - seg.duration if seg.duration < lo else seg.duration - hi if seg.duration > hi else 0
        if outside:
            side = "short" if seg.duration < lo else "long"
            checks.append(
                Check(
                    "duration",
                    False,
                    f"segment {i} {_show(seg.label)} lasts {seg.duration} frames, "
                    f"{outside} too {side} for [{lo}, {hi}]",
                    segment=i,
                    amount=outside,
                )
            )
    if all(c.passed for c in checks if c.check == "duration"):
        checks.append(Check("duration", True, "every span lies within its class's bounds"))
    return ValidationReport(segmentation.demo, tuple(checks))
