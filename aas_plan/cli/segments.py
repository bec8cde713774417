"""Stage III on the command line: ``validate`` a segmentation against its plan, and the paper's
``metrics`` of predicted against gold segmentations."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from aas_plan.cli.common import JSON, about, command
from aas_plan.errors import EXIT_CHECK_FAILED, EXIT_OK

EXAMPLES = {
    "validate": "aas-plan validate seg.json --plan plan.json",
    "metrics": "aas-plan metrics pred.json gold.json",
}

#: The metrics' names in the paper, by their keys.
NAMES = {
    "seq_acc": "SeqAcc",
    "edit_sim": "EditSim",
    "cnt_ord": "Cnt/Ord",
    "iou": "IoU_idx",
    "mae_start": "MAE start",
    "mae_end": "MAE end",
    "mae_dur": "MAE duration",
}


def _is_label(step: object) -> bool:
    return (
        isinstance(step, dict)
        and isinstance(step.get("op"), str)
        and isinstance(step.get("args"), list)
        and all(isinstance(a, str) for a in step["args"])
    )


def plan_labels(path: str) -> tuple[list[tuple[str, tuple[str, ...]]], list[list[int]] | None]:
    """The step labels of a plan JSON (what ``aas-plan plan --json`` writes) and the orderings
    of them it allows (its ``orders``; None where it has none: its own order only)."""
    from aas_plan.segments import SegmentationError

    expected = f"{path}: not a plan JSON with steps [{{op, args}}]"
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise SegmentationError(f"{expected}: {err}") from None
    steps = data.get("steps") if isinstance(data, dict) else None
    if not isinstance(steps, list) or not all(_is_label(s) for s in steps):
        raise SegmentationError(expected)
    orders = data.get("orders")
    K = len(steps)
    if orders is not None and not (
        isinstance(orders, list) and all(isinstance(o, list) and sorted(o) == list(range(K)) for o in orders)
    ):
        raise SegmentationError(
            f"{path}: its orders are not orderings of its {K} steps (lists of 0..{K - 1})"
        )
    return [(s["op"], tuple(s["args"])) for s in steps], orders


def cmd_validate(args: argparse.Namespace) -> int:
    """``aas-plan validate SEG.json --plan PLAN.json``: the Stage III report (exit 1: rejected)."""
    from aas_plan.segments import load_segmentations, validate

    segmentations = load_segmentations(args.segmentation)
    labels, orders = plan_labels(args.plan)
    reports = [validate(s, labels, task=args.task, orders=orders) for s in segmentations]
    if args.json:
        print(
            json.dumps(
                [
                    {"demo": r.demo, "accepted": r.accepted, "checks": [c.__dict__ for c in r.checks]}
                    for r in reports
                ],
                indent=2,
            )
        )
    else:
        print("\n".join(str(r) for r in reports))
    return EXIT_OK if all(r.accepted for r in reports) else EXIT_CHECK_FAILED


def cmd_metrics(args: argparse.Namespace) -> int:
    """``aas-plan metrics PRED.json GOLD.json``: the paper's metrics, means over demo pairs."""
    from aas_plan.segments import compare, load_segmentations, mean_metrics
    from aas_plan.segments.metrics import pair_by_demo

    with about(args.pred):
        pairs = pair_by_demo(load_segmentations(args.pred), load_segmentations(args.gold))
    per_pair = [compare(p, g, attempts=args.attempts) for p, g in pairs]
    means = mean_metrics(per_pair)
    if args.json:
        print(json.dumps({**means, "pairs": len(per_pair)}, indent=2))
        return EXIT_OK
    print(f"{len(per_pair)} demo pair(s)")
    for key, label in NAMES.items():
        print(f"  {label:<13} {means[key]:.4f}")
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``validate`` and ``metrics``."""
    p = command(
        sub, "validate", "Stage III: check a segmentation against its plan", EXAMPLES["validate"], (JSON,)
    )
    p.add_argument("segmentation", metavar="SEG.json", help="one segmentation or a list")
    p.add_argument("--plan", metavar="PLAN.json", required=True, help="as written by `aas-plan plan --json`")
    p.add_argument("--task", help="task name for per-task duration overrides")
    p.set_defaults(run=cmd_validate)

    p = command(
        sub,
        "metrics",
        "the paper's metrics of predicted against gold segmentations",
        EXAMPLES["metrics"],
        (JSON,),
    )
    p.add_argument("pred", metavar="PRED.json")
    p.add_argument("gold", metavar="GOLD.json")
    p.add_argument(
        "--attempts",
        action="store_true",
        help="count failed attempts as steps of their own (default: merged into what follows them)",
    )
    p.set_defaults(run=cmd_metrics)
