"""Human-timed variants of generated demos, for the segmenter benchmark (`benchmarks/segment.py`).

    python benchmarks/retime.py DIR -o OUT [--variants pauses slow both regrasp all] [--seed 0] [--workers 2]

Each file of DIR (written by ``aas-plan generate`` or benchmarks/generate.py --out) is retimed
per variant — ``pauses``: 3 holds of 10–40 frames inside random steps; ``slow``: every motion
1.6× slower; ``both``; ``regrasp``: one grasp lifted a little, let slip and taken again; ``all``
— re-simulated in LIBERO and kept where LIBERO still judges it a success, into OUT/<variant>/
(a file already there is kept, so a stopped run resumes). Prints JSON: per variant, demos kept
and dropped (with why).
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

VARIANTS = {
    "pauses": {"pauses": 3},
    "slow": {"slow": 1.6},
    "both": {"pauses": 3, "slow": 1.6},
    "regrasp": {"regrasps": 1},
    "all": {"pauses": 3, "slow": 1.6, "regrasps": 1},
}


def _one(job: tuple[str, str, str, int]) -> dict[str, Any]:
    import warnings

    warnings.simplefilter("ignore")
    from aas_plan.sim.retime import Timing, retime_file

    source, out, variant, seed = job
    report = retime_file(source, out, Timing(seed=seed, **VARIANTS[variant]))  # type: ignore[arg-type]
    return {
        "variant": variant,
        "file": Path(source).name,
        "kept": len(report.kept),
        "dropped": list(report.dropped),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("folder")
    parser.add_argument("-o", "--out", required=True)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    files = sorted(Path(args.folder).glob("*.hdf5"))
    jobs = []
    for variant in args.variants:
        (Path(args.out) / variant).mkdir(parents=True, exist_ok=True)
        jobs += [
            (str(f), str(Path(args.out) / variant / f.name), variant, args.seed)
            for f in files
            if not (Path(args.out) / variant / f.name).exists()  # resumed: what is there stays
        ]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(_one, jobs))
    out: dict[str, Any] = {}
    for variant in args.variants:
        mine = [r for r in rows if r["variant"] == variant]
        out[variant] = {
            "kept": sum(r["kept"] for r in mine),
            "dropped": [f"{r['file']} {d}" for r in mine for d in r["dropped"]],
        }
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
