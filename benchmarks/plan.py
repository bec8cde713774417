"""Plan LIBERO's 130 standard tasks with the embedded pyperplan and, when installed, UP engines.

Prints one JSON object: total seconds per planner (parse excluded; PDDL/UP building, search and
UP validation included), per-suite mean plan length, and the ratio of each engine to pyperplan.
Target: all 130 in under 5 s with the default planner.
"""

from __future__ import annotations

import json
import time
import warnings
from collections import defaultdict

from aas_plan import BDDLWarning, Plan, load_bddl, plan
from aas_plan.libero_paths import bddl_files

SUITES = ("libero_10", "libero_goal", "libero_spatial", "libero_object", "libero_90")


def _installed_engines() -> list[str]:
    from unified_planning.shortcuts import get_environment

    engines = get_environment().factory.engines
    return [f"up:{e}" for e in ("fast-downward-opt", "fast-downward", "aries") if e in engines]


def main() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        tasks = [(p.parent.name, load_bddl(p)) for p in bddl_files() if p.parent.name in SUITES]
    plan(tasks[0][1])  # warm imports
    report: dict[str, object] = {"tasks": len(tasks), "target_s": 5.0}
    totals: dict[str, float] = {}
    for planner in ["pyperplan", *_installed_engines()]:
        lengths: dict[str, list[int]] = defaultdict(list)
        failures = 0
        start = time.perf_counter()
        for suite, scene in tasks:
            result = plan(scene, planner=planner)
            if isinstance(result, Plan) and result.valid:
                lengths[suite].append(len(result))
            else:
                failures += 1
        totals[planner] = time.perf_counter() - start
        report[planner] = {
            "total_s": round(totals[planner], 3),
            "ms_per_task": round(1000 * totals[planner] / len(tasks), 2),
            "failures": failures,
            "mean_plan_length": {s: round(sum(v) / len(v), 3) for s, v in sorted(lengths.items())},
        }
    report["ratio_to_pyperplan"] = {p: round(t / totals["pyperplan"], 2) for p, t in totals.items()}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
