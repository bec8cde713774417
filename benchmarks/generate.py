"""Generate demonstrations with the scripted options on LIBERO's suites and measure what a user
needs to trust them: success by LIBERO's own check, recoveries, whether every stored ground truth
verifies, crashes, and throughput against the raw env step rate in the same run.

    python benchmarks/generate.py [--suites libero_goal libero_10] [--seeds 10] [--first 0]
                                  [--init libero|sampled] [--workers 2] [--out DIR] [--tasks FILE]

Rollout i of a task starts from LIBERO's init state ``first + i`` (or a reset seeded so with
``--init sampled``). ``--tasks FILE`` runs the BDDL files listed there (one path per line,
relative to the file or to LIBERO's bddl folder) instead of whole suites: new tasks on LIBERO's
scenes. Prints JSON: per task and per suite successes / attempts, recoveries, verified segments,
the failure reasons, and frames per second of generation (all frames of all rollouts, over the
whole `generate` call: env set-up, resets, planning, policies and steps) against the raw env
rate (the same task's stored actions replayed in the same worker, steps alone), and against the
same env with robosuite's observables off, as `generate` steps it.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np


def _verified(path: Path, bddl: str) -> dict[str, int]:
    """Over the stored successful demos: segments whose option reached β, how many of those pass
    `verify`, and the segments of failed attempts (which rightly do not)."""
    from aas_plan.bddl.parser import load_bddl
    from aas_plan.segments.model import Segmentation
    from aas_plan.sim import DemoFile
    from aas_plan.sim.verify import verify

    scene = load_bddl(bddl)
    out = {"segments": 0, "verified": 0, "attempts_failed": 0, "goal_verified": 0, "demos": 0}
    with DemoFile(path) as demos:
        for demo in demos:
            truth = Segmentation.from_data(demo.attrs["segmentation"])
            report = verify(demo, truth, scene)
            out["demos"] += 1
            out["goal_verified"] += all(g.passed for g in report.goal)
            for run, check in zip(demo.attrs["options"], report.segments, strict=True):
                if run["terminated"]:
                    out["segments"] += 1
                    out["verified"] += check.passed
                else:
                    out["attempts_failed"] += 1
    return out


def _raw_rates(bddl: str, path: Path | None, steps: int) -> tuple[float, float]:
    """The env's own step rate on what was generated: the first stored demo's actions replayed
    from its first state in its own model (as LIBERO's replay does), timed over the steps alone;
    with nothing stored, ``steps`` zero actions after a reset. Twice: as LIBERO builds the env
    (the rate generation is held to), then with robosuite's observables off, as `generate` steps
    it (`quiet_observables`)."""
    from libero.libero.envs.env_wrapper import ControlEnv

    from aas_plan.sim import DemoFile
    from aas_plan.sim.libero_env import quiet_observables

    env = ControlEnv(
        bddl_file_name=bddl, use_camera_obs=False, has_offscreen_renderer=False, has_renderer=False
    )
    env.reset()
    actions, xml, first = np.zeros((steps, 7)), None, env.sim.get_state().flatten()
    if path is not None and path.exists():
        with DemoFile(path) as demos:
            demo = next(iter(demos), None)
            if demo is not None:
                actions, xml = np.asarray(demo.dataset("actions")), demo.model_xml
                first = demo.states_at([0])[0]
    rates = []
    for quiet in (False, True):
        # each pass from a reset: the env counts steps towards its horizon
        if xml is not None:
            env.env.reset_from_xml_string(xml)
        else:
            env.reset()
        if quiet:
            quiet_observables(env)
        env.sim.set_state_from_flattened(first)
        env.sim.forward()
        start = time.perf_counter()
        for action in actions:
            env.step(action)
        rates.append(len(actions) / (time.perf_counter() - start))
    env.close()
    return rates[0], rates[1]


def _task(job: tuple[str, int, int, str, str, int]) -> dict[str, Any]:
    import warnings

    warnings.simplefilter("ignore")
    from aas_plan.options.generate import generate

    bddl, seeds, first, init, out, rate_steps = job
    row: dict[str, Any] = {"suite": Path(bddl).parent.name, "task": Path(bddl).stem}
    path = Path(out) / f"{Path(bddl).parent.name}__{Path(bddl).stem}.hdf5"
    start = time.perf_counter()
    try:
        report = generate(bddl, seeds, path, seed=first, init=init)  # type: ignore[arg-type]
    except Exception as err:  # a crash: counted, never hidden
        row.update(crash=f"{type(err).__name__}: {err}", successes=0, attempts=seeds, seconds=0.0)
        return row
    seconds = time.perf_counter() - start
    row.update(
        successes=report.successes,
        attempts=report.attempts,
        recoveries=list(report.recoveries),
        failures=list(report.failures),
        frames=report.frames,
        seconds=round(seconds, 2),
        fps=round(report.frames / seconds, 1),
    )
    if report.path is not None and report.successes:
        row["verification"] = _verified(report.path, bddl)
    if rate_steps:
        raw, quiet = _raw_rates(bddl, report.path, rate_steps)
        row["raw_fps"], row["raw_fps_quiet"] = round(raw, 1), round(quiet, 1)
    return row


def _files(args: argparse.Namespace) -> list[str]:
    from aas_plan.libero_paths import bddl_dir

    if args.tasks:
        listing = Path(args.tasks)
        lines = [ln.strip() for ln in listing.read_text().splitlines()]
        names = [ln for ln in lines if ln and not ln.startswith("#")]
        found = []
        for name in names:
            for base in (listing.parent, bddl_dir()):
                if (base / name).exists():
                    found.append(str(base / name))
                    break
            else:
                raise SystemExit(f"{listing}: no such task file {name!r}")
        return found
    return [str(f) for suite in args.suites for f in sorted((bddl_dir() / suite).glob("*.bddl"))]


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    ok = sum(r["successes"] for r in rows)
    tried = sum(r["attempts"] for r in rows)
    recoveries = [k for r in rows for k in r.get("recoveries", [])]
    verification: dict[str, int] = defaultdict(int)
    for r in rows:
        for key, value in r.get("verification", {}).items():
            verification[key] += value
    frames = sum(r.get("frames", 0) for r in rows)
    seconds = sum(r.get("seconds", 0.0) for r in rows)
    # the raw rate each task's frames would have taken at, weighted by those frames
    raw_seconds = sum(r.get("frames", 0) / r["raw_fps"] for r in rows if r.get("raw_fps"))
    raw_frames = sum(r.get("frames", 0) for r in rows if r.get("raw_fps"))
    quiet_seconds = sum(r.get("frames", 0) / r["raw_fps_quiet"] for r in rows if r.get("raw_fps_quiet"))
    quiet_frames = sum(r.get("frames", 0) for r in rows if r.get("raw_fps_quiet"))
    return {
        "successes": ok,
        "attempts": tried,
        "rate": round(ok / tried, 3) if tried else 0.0,
        "crashes": sum(1 for r in rows if "crash" in r),
        "rollouts_with_recoveries": sum(1 for k in recoveries if k),
        "recoveries": sum(recoveries),
        "segments_verified": f"{verification['verified']} / {verification['segments']}",
        "verified_fraction": round(verification["verified"] / verification["segments"], 4)
        if verification["segments"]
        else None,
        "failed_attempt_segments": verification["attempts_failed"],
        "frames": frames,
        "generated_fps": round(frames / seconds, 1) if seconds else 0.0,
        "raw_env_fps": round(raw_frames / raw_seconds, 1) if raw_seconds else None,
        "ratio_to_raw_env": round((frames / seconds) / (raw_frames / raw_seconds), 3)
        if seconds and raw_seconds
        else None,
        # the same env with robosuite's observables off, as `generate` steps it
        "raw_env_quiet_fps": round(quiet_frames / quiet_seconds, 1) if quiet_seconds else None,
        "ratio_to_quiet_env": round((frames / seconds) / (quiet_frames / quiet_seconds), 3)
        if seconds and quiet_seconds
        else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--suites", nargs="+", default=["libero_goal", "libero_10"])
    parser.add_argument("--tasks", default=None, help="a file listing BDDL files, one per line")
    parser.add_argument("--seeds", type=int, default=10, help="rollouts per task")
    parser.add_argument("--first", type=int, default=0, help="the first init state (or reset seed)")
    parser.add_argument("--init", choices=["libero", "sampled"], default="libero")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--rate-steps",
        type=int,
        default=100,
        help="zero-action steps for the raw rate where no demo is stored",
    )
    parser.add_argument("--out", default=None, help="keep the HDF5 files here (default: a temporary folder)")
    args = parser.parse_args()
    files = _files(args)
    out = args.out or tempfile.mkdtemp(prefix="aas-generate-")
    Path(out).mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    jobs = [(f, args.seeds, args.first, args.init, out, args.rate_steps) for f in files]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(_task, jobs))
    by_suite: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        by_suite[row["suite"]].append(row)
    result = {
        "args": {k: v for k, v in vars(args).items() if k != "out"},
        "total": _summary(rows),
        "by_suite": {suite: _summary(part) for suite, part in by_suite.items()},
        "wall_seconds": round(time.perf_counter() - start, 1),
        "tasks": rows,
        "out": out,
    }
    json.dump(result, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
