"""Decompose LIBERO's 130 standard tasks with the HTN decomposer, beside the classical planner.

Prints one JSON object. `decompose_s`: the decomposer alone on the grounded problems (target: all
130 in under 1 s); `pyperplan_search_s`: pyperplan's parse + ground + A* on the same problems;
`*_end_to_end_s`: `plan(scene, planner=…)` including UP building and validation.
"""

from __future__ import annotations

import json
import time
import warnings

from aas_plan import BDDLWarning, load_bddl, plan
from aas_plan.domain import domain_text, problem_text, scene_problem
from aas_plan.htn.decompose import decompose_problem, leaves
from aas_plan.libero_paths import bddl_files
from aas_plan.planning.planners import search_pyperplan
from aas_plan.schema import LIBERO_SCHEMA
from aas_plan.schema.libero_methods import LIBERO_HTN

SUITES = ("libero_10", "libero_goal", "libero_spatial", "libero_object", "libero_90")


def _timed(run: object) -> float:
    start = time.perf_counter()
    run()  # type: ignore[operator]
    return time.perf_counter() - start


def main() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        scenes = [load_bddl(p) for p in bddl_files() if p.parent.name in SUITES]
    problems = [scene_problem(s) for s in scenes]
    domain = domain_text(LIBERO_SCHEMA)
    texts = [problem_text(p, LIBERO_SCHEMA.name) for p in problems]
    plan(scenes[0], planner="htn")  # warm imports

    lengths: list[int] = []
    decompose_s = _timed(
        lambda: lengths.extend(len(leaves(decompose_problem(LIBERO_HTN, p) or ())) for p in problems)
    )
    search_lengths: list[int] = []
    search_s = _timed(
        lambda: search_lengths.extend(
            len(search_pyperplan(domain, t, time.monotonic() + 60) or ()) for t in texts
        )
    )
    htn_e2e = _timed(lambda: [plan(s, planner="htn") for s in scenes])
    classical_e2e = _timed(lambda: [plan(s) for s in scenes])
    print(
        json.dumps(
            {
                "tasks": len(scenes),
                "decompose_s": round(decompose_s, 4),
                "decompose_ms_per_task": round(1000 * decompose_s / len(scenes), 3),
                "target_decompose_s": 1.0,
                "pyperplan_search_s": round(search_s, 4),
                "ratio_decompose_over_search": round(decompose_s / search_s, 4),
                "htn_end_to_end_s": round(htn_e2e, 3),
                "pyperplan_end_to_end_s": round(classical_e2e, 3),
                "same_lengths": lengths == search_lengths,
                "total_steps": sum(lengths),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
