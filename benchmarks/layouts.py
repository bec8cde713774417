"""The options on layouts of LIBERO's tasks they were not developed on: each task's start regions
moved by each ``--distances`` value in random directions (`aas_plan.bddl.layouts`), ``--layouts``
new task files per task and distance, ``-n`` rollouts each from sampled resets through
``aas-plan generate``; then per distance: rollouts, LIBERO's successes that verify, and why the
others failed (the env could not place the objects: the layout is not one LIBERO can set up).

    python benchmarks/layouts.py TASK.bddl... -o OUT [--distances 0.05 0.1] [--layouts 1] [-n 2]
        [--seed 0] [--workers 2]

TASK is a BDDL file or a folder of them. Writes OUT/layouts/*.bddl, OUT/demos/, prints JSON.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np


def _tasks(paths: list[str]) -> list[Path]:
    out: list[Path] = []
    for p in map(Path, paths):
        out += sorted(p.rglob("*.bddl")) if p.is_dir() else [p]
    return out


def write_layouts(tasks: list[Path], out: Path, args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """Each task's moved layouts as BDDL files under ``out``; per file, its task, distance, moves."""
    from aas_plan.bddl import load_bddl
    from aas_plan.bddl.layouts import moved_layout
    from aas_plan.bddl.writer import save_bddl

    written: dict[str, dict[str, Any]] = {}
    for t, task in enumerate(tasks):
        scene = load_bddl(task)
        for d, distance in enumerate(args.distances):
            for i in range(args.layouts):
                rng = np.random.default_rng([args.seed, t, d, i])
                moved, moves = moved_layout(scene, distance, rng)
                name = f"{task.stem}__d{round(distance * 100)}cm_{i}.bddl"
                save_bddl(moved, out / name)
                written[Path(name).stem] = {
                    "task": task.stem,
                    "distance": distance,
                    "moves": [m.__dict__ for m in moves],
                }
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("tasks", nargs="+")
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--distances", type=float, nargs="+", default=[0.05, 0.1], help="metres")
    parser.add_argument("--layouts", type=int, default=1, help="per task and distance")
    parser.add_argument("-n", type=int, default=2, help="rollouts per layout")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    layouts = write_layouts(_tasks(args.tasks), args.output / "layouts", args)
    demos = args.output / "demos"
    command = [
        sys.executable,
        "-m",
        "aas_plan.cli",
        "generate",
        str(args.output / "layouts"),
        "-n",
        str(args.n),
    ]
    command += [
        "--init",
        "sampled",
        "--seed",
        str(args.seed),
        "-o",
        str(demos),
        "--workers",
        str(args.workers),
        "-q",
    ]
    done = subprocess.run(command, check=False, capture_output=True, text=True)
    if not (demos / "generation.json").is_file():
        print(f"aas-plan generate failed (exit {done.returncode}):\n{done.stderr[-2000:]}", file=sys.stderr)
        return 1
    by_distance: dict[float, dict[str, Any]] = {}
    corpus = json.loads((demos / "generation.json").read_text())
    for task in corpus["tasks"]:
        name = Path(task["bddl"]).stem
        info = layouts[name]
        row = by_distance.setdefault(info["distance"], {"rollouts": 0, "successes": 0, "placement": 0})
        row.setdefault("failures", [])
        own = Path(task["out"]).with_suffix(".generation.json") if task.get("out") else None
        failures = json.loads(own.read_text()).get("failures") or [] if own and own.is_file() else []
        if task.get("error"):
            failures = [task["error"]]
        row["rollouts"] += int(task.get("attempts") or args.n)
        row["successes"] += int(task.get("successes") or 0)
        for failure in failures:
            row["placement"] += "RandomizationError" in failure or "placement" in failure.lower()
            row["failures"].append(f"{name}: {failure}"[:300])
    for row in by_distance.values():
        placeable = row["rollouts"] - row["placement"]
        row["success_of_placeable"] = round(row["successes"] / placeable, 4) if placeable else None
    out = {"tasks": len(_tasks(args.tasks)), "layouts": len(layouts), "n": args.n, "seed": args.seed}
    out["by_distance"] = {str(k): v for k, v in sorted(by_distance.items())}
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
