"""Generate a corpus with ``aas-plan generate --suite …``, interrupted part way and run again, and
measure what regenerating LIBERO costs: rollouts and frames per second, demos per rollout, and
whether the second run completed only what the first left (no task done twice, no finished
file touched).

    python benchmarks/corpus.py [--suites libero_goal libero_10] [-n 5] [--workers 2]
                                [--interrupt 30] [--out DIR]

The first run gets SIGINT (Ctrl-C) after ``--interrupt`` seconds; the second completes it. Prints
JSON: both runs' wall times and tasks, the tasks the second run redid, finished files changed by
it (must be none), the corpus' demos and rollouts, and the time 130 tasks × 50 rollouts would take
at the measured rate on these workers.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def _finished(out: Path) -> dict[str, int]:
    """Each finished task's statistics file (written last) and demo file → its mtime."""
    found: dict[str, int] = {}
    for stats in out.rglob("*_demo.generation.json"):
        for path in (stats, stats.with_name(stats.name.replace(".generation.json", ".hdf5"))):
            if path.exists():
                found[str(path.relative_to(out))] = path.stat().st_mtime_ns
    return found


def _run(command: list[str], interrupt: float | None) -> tuple[float, int]:
    start = time.perf_counter()
    proc = subprocess.Popen(  # Ctrl-C's handling, even where this runs with SIGINT ignored (`cmd &`)
        command,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        proc.wait(timeout=interrupt)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C does: the whole group
        proc.wait()
    return time.perf_counter() - start, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suites", nargs="+", default=["libero_goal", "libero_10"])
    parser.add_argument("-n", type=int, default=5)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--interrupt", type=float, default=30.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="aas_corpus_")) / "corpus"
    suites = [a for name in args.suites for a in ("--suite", name)]
    command = [sys.executable, "-m", "aas_plan", "generate", *suites, "-n", str(args.n)]
    command += ["-o", str(out), "--workers", str(args.workers), "-q"]

    first_seconds, first_code = _run(command, args.interrupt)
    after_first = _finished(out)
    second_seconds, second_code = _run(command, None)
    summary = json.loads((out / "generation.json").read_text())
    tasks: list[dict[str, Any]] = summary["tasks"]
    changed = sorted(k for k, v in after_first.items() if _finished(out).get(k) != v)
    redone = [t["bddl"] for t in tasks if not t["earlier"]]
    rollouts = sum(t["attempts"] for t in tasks)
    frames = sum(t["frames"] for t in tasks)
    seconds = first_seconds + second_seconds
    report = {
        "command": " ".join(["aas-plan", *command[3:]]).replace(str(out), "OUT"),
        "workers": args.workers,
        "first_run": {
            "seconds": round(first_seconds, 1),
            "exit": first_code,
            "tasks_finished": sum(k.endswith(".json") for k in after_first),
        },
        "second_run": {"seconds": round(second_seconds, 1), "exit": second_code, "tasks_run": len(redone)},
        "finished_files_changed_by_second_run": changed,
        "tasks": len(tasks),
        "tasks_with_demos": sum(1 for t in tasks if t["successes"]),
        "errors": {t["bddl"].rsplit("/", 1)[-1]: t["error"] for t in tasks if t["error"]},
        "tasks_without_demos": [t["bddl"].rsplit("/", 1)[-1] for t in tasks if not t["successes"]],
        "rollouts": rollouts,
        "demos": sum(t["successes"] for t in tasks),
        "frames": frames,
        "rollouts_per_second": round(rollouts / seconds, 3),
        "frames_per_second": round(frames / seconds, 1),
        "projected_minutes_130x50": round(130 * 50 / (rollouts / seconds) / 60, 1),
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
