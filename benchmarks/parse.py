"""Parse + validate every LIBERO BDDL file with aas_plan and with LIBERO's own parser, side by side.

Prints one JSON object: seconds for each (best of --repeat runs, files read from disk each time),
the ratio ours / LIBERO's, and the one-off cost of building the lark LALR tables.
LIBERO's side is what a LIBERO env does per task: ``robosuite_parse_problem`` + ``get_problem_info``.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from collections.abc import Callable

from aas_plan import BDDLWarning, load_bddl
from aas_plan.bddl import parser as bddl_parser
from aas_plan.libero_paths import bddl_files


def _best(run: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    args = argparse.ArgumentParser(description=__doc__)
    args.add_argument("--repeat", type=int, default=5)
    opts = args.parse_args()

    from libero.libero.envs.bddl_utils import get_problem_info, robosuite_parse_problem

    files = [str(p) for p in bddl_files()]
    start = time.perf_counter()
    bddl_parser._parser.cache_clear()
    bddl_parser._parser()
    build_s = time.perf_counter() - start

    def ours() -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BDDLWarning)
            for path in files:
                load_bddl(path)

    def libero() -> None:
        for path in files:
            robosuite_parse_problem(path)
            get_problem_info(path)

    ours()  # warm both once (imports, file cache)
    libero()
    ours_s = _best(ours, opts.repeat)
    libero_s = _best(libero, opts.repeat)
    print(
        json.dumps(
            {
                "files": len(files),
                "repeat": opts.repeat,
                "aas_plan_s": round(ours_s, 4),
                "libero_s": round(libero_s, 4),
                "ratio_aas_plan_over_libero": round(ours_s / libero_s, 2),
                "aas_plan_ms_per_file": round(1000 * ours_s / len(files), 3),
                "libero_ms_per_file": round(1000 * libero_s / len(files), 3),
                "grammar_build_s": round(build_s, 4),
                "target_ratio": 1.0,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
