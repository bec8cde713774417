"""``vlm+state`` against the truth: a VLM's boundaries simulated as the truth moved by every offset
in ±``--window`` frames (one boundary at a time, the others at the truth), or by random offsets
on all boundaries at once (``--random N``: N draws per demo), each then moved to the states'
(`aas_plan.vlm.refine.refine_by_states`) and compared with the truth ``aas-plan generate`` stores
with each demo.

    python benchmarks/vlm_state.py [LABEL=]DEMOS... [--window 20] [--tolerance 5] [--random 3 --seed 0]

DEMOS are demo files or folders of them; each argument is reported as one set (named LABEL). Per set: the
boundaries tried, how many end within ``--tolerance`` frames of the truth, how many the simulated
VLM already had so, which cue placed them (``rest``, ``effects``, ``motion``, ``vlm``), and for
reference how many of the state segmenter's own boundaries are within the tolerance. A truth's
failed attempts are merged into their retries (`Segmentation.counted`); demos whose steps then
differ from the plan's, or come in another order, are skipped, and counted. Prints JSON.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np


def _files(path: Path) -> list[Path]:
    return sorted(path.rglob("*.hdf5")) if path.is_dir() else [path]


def offsets(
    truth: list[int], ends: list[int], window: int, rng: Any, draws: int
) -> list[tuple[list[int], int | None]]:
    """The simulated VLM's starts, each with the one boundary it moved (the step before it): each
    boundary by each offset in turn; or ``draws`` random sets, all boundaries moved (None)."""
    out: list[tuple[list[int], int | None]] = []
    if draws:
        for _ in range(draws):
            starts = list(truth)
            for k in range(1, len(starts)):
                moved = starts[k] + int(rng.integers(-window, window + 1))
                starts[k] = int(np.clip(moved, starts[k - 1] + 1, ends[k]))
            out.append((starts, None))
        return out
    for k in range(1, len(truth)):
        for d in range(-window, window + 1):
            if truth[k - 1] < truth[k] + d <= ends[k]:
                starts = list(truth)
                starts[k] += d
                out.append((starts, k - 1))
    return out


def measure(label: str, path: Path, args: argparse.Namespace) -> dict[str, Any]:
    """One set's figures."""
    from aas_plan.planning import plan
    from aas_plan.segments.model import Segmentation
    from aas_plan.sim import DemoFile
    from aas_plan.sim.state_segmenter import StateSegmenter, step_cues
    from aas_plan.vlm.refine import refine_by_states

    rng = np.random.default_rng(args.seed)
    tried = within = vlm_within = demos_used = skipped = 0
    state_total = state_within = 0
    cues: collections.Counter[str] = collections.Counter()
    misses: list[dict[str, Any]] = []
    for file in _files(path):
        with DemoFile(file) as demos:
            scene = demos.scene()
            found = plan(scene)
            for demo in demos:
                # failed attempts merged into their retries: the steps that count
                truth = Segmentation.from_data(demo.attrs["segmentation"], str(file)).counted()
                if truth.order is not None or truth.labels != [(s.op, s.args) for s in found.steps]:
                    skipped += 1
                    continue
                demos_used += 1
                step = step_cues(demo, scene, found)
                starts = [s.start for s in truth.segments]
                ends = [s.end for s in truth.segments]
                state = StateSegmenter().segment(demo, scene, found, cues=step)
                if isinstance(state, Segmentation):
                    errors = np.abs(np.array([s.start for s in state.segments[1:]]) - starts[1:])
                    state_total += len(errors)
                    state_within += int((errors <= args.tolerance).sum())
                for vlm, only in offsets(starts, ends, args.window, rng, args.random):
                    segs = [
                        s.model_copy(update={"start": a, "end": b})
                        for s, a, b in zip(
                            truth.segments, vlm, [*(x - 1 for x in vlm[1:]), demo.T - 1], strict=True
                        )
                    ]
                    cut = truth.model_copy(update={"segments": tuple(segs)})
                    _, moved = refine_by_states(cut, demo, scene, found, cues=step)
                    for m in moved if only is None else moved[only : only + 1]:
                        tried += 1
                        cues[m.cue] += 1
                        off = m.state - starts[m.step + 1]
                        vlm_within += abs(m.vlm - starts[m.step + 1]) <= args.tolerance
                        if abs(off) <= args.tolerance:
                            within += 1
                        elif len(misses) < 20:
                            misses.append(
                                {
                                    "file": file.name,
                                    "demo": demo.demo_id,
                                    "step": m.step,
                                    "vlm_off": m.vlm - starts[m.step + 1],
                                    "off": off,
                                    "cue": m.cue,
                                }
                            )
    return {
        "set": label,
        "demos": demos_used,
        "skipped_demos": skipped,
        "boundaries_tried": tried,
        "within_tolerance": within,
        "share": round(within / tried, 4) if tried else None,
        "vlm_within_tolerance": vlm_within,
        "cues": dict(cues),
        "state_segmenter_within_tolerance": f"{state_within}/{state_total}",
        "misses": misses,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("demos", nargs="+", help="[LABEL=]a demo file or a folder of them")
    parser.add_argument("--window", type=int, default=20, help="the VLM's error at most")
    parser.add_argument("--tolerance", type=int, default=5, help="frames off that count as right")
    parser.add_argument(
        "--random", type=int, default=0, help="N random draws per demo instead of every offset"
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    named = [d.partition("=") if "=" in d else (Path(d).name, "=", d) for d in args.demos]
    sets = [measure(label, Path(path), args) for label, _, path in named]
    out = {"window": args.window, "tolerance": args.tolerance, "random": args.random, "sets": sets}
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
