"""Generate demonstrations with the scripted options on LIBERO's libero_goal and libero_10 tasks
(LIBERO's own init states), and measure throughput against the raw env step rate in the same run.

    python benchmarks/generate.py [--seeds 10] [--workers 2] [--out DIR] [--suites libero_goal libero_10]

Prints JSON: per task successes / attempts and the first failure reasons, overall success,
frames generated per second, and the env's own step rate (zero actions, same machine, same run).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np


def _task(job: tuple[str, int, str]) -> dict[str, object]:
    import warnings

    warnings.simplefilter("ignore")
    from aas_plan.options.generate import generate
    from aas_plan.sim.demos import DemoFile

    bddl, seeds, out = job
    start = time.perf_counter()
    path = Path(out) / f"{Path(bddl).parent.name}__{Path(bddl).stem}.hdf5"
    report = generate(bddl, seeds, path, seed=0)
    seconds = time.perf_counter() - start
    frames = 0
    if report.path is not None:
        with DemoFile(report.path) as demos:
            frames = sum(d.T for d in demos)
    return {
        "suite": Path(bddl).parent.name,
        "task": Path(bddl).stem,
        "successes": report.successes,
        "attempts": report.attempts,
        "failures": list(report.failures),
        "frames_written": frames,
        "seconds": round(seconds, 1),
        "file": str(report.path) if report.path else None,
    }


def _env_rate(bddl: str, steps: int = 300) -> float:
    from libero.libero.envs.env_wrapper import ControlEnv

    env = ControlEnv(
        bddl_file_name=bddl, use_camera_obs=False, has_offscreen_renderer=False, has_renderer=False
    )
    env.reset()
    start = time.perf_counter()
    for _ in range(steps):
        env.step(np.zeros(7))
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None, help="keep the HDF5 files here (default: a temporary folder)")
    parser.add_argument("--suites", nargs="+", default=["libero_goal", "libero_10"])
    args = parser.parse_args()
    from aas_plan.libero_paths import bddl_dir

    files = [str(f) for suite in args.suites for f in sorted((bddl_dir() / suite).glob("*.bddl"))]
    out = args.out or tempfile.mkdtemp(prefix="aas-generate-")
    Path(out).mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        tasks = list(pool.map(_task, [(f, args.seeds, out) for f in files]))
    wall = time.perf_counter() - start
    rate = _env_rate(files[0])
    frames = sum(int(t["frames_written"]) for t in tasks)  # type: ignore[call-overload]
    cpu = sum(float(t["seconds"]) for t in tasks)  # type: ignore[arg-type]
    ok = sum(int(t["successes"]) for t in tasks)  # type: ignore[call-overload]
    tried = sum(int(t["attempts"]) for t in tasks)  # type: ignore[call-overload]
    result = {
        "tasks": tasks,
        "success": {"successes": ok, "attempts": tried, "rate": round(ok / tried, 3) if tried else 0.0},
        "by_suite": {
            s: round(
                sum(int(t["successes"]) for t in tasks if t["suite"] == s)  # type: ignore[call-overload]
                / max(1, sum(int(t["attempts"]) for t in tasks if t["suite"] == s)),  # type: ignore[call-overload]
                3,
            )
            for s in args.suites
        },
        "frames_written": frames,
        "wall_seconds": round(wall, 1),
        "workers": args.workers,
        "generated_frames_per_second_per_worker": round(frames / cpu, 1) if cpu else 0.0,
        "env_steps_per_second_raw": round(rate, 1),
        "ratio_generation_to_raw_env": round((frames / cpu) / rate, 3) if cpu else 0.0,
        "out": out,
    }
    json.dump(result, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
