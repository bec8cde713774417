"""The `make demo` job, the whole method on one task: parse a bundled LIBERO task and plan it as
atomic steps (Stage I); run the plan's options in LIBERO for one demonstration; cut it into one
segment per step from its replayed states (Stage II), check count, order and lengths (Stage III)
and each segment's pre/postconditions; export the atomic dataset; print what was found beside the
options' own boundaries.

    python examples/demo.py [TASK.bddl] [--out DIR]

Without the ``libero`` extra it stops after the plan and says how to go on.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from aas_plan import BDDLError, NoPlan, load_bddl, plan, to_pddl
from aas_plan.bddl import Scene, formula_atoms
from aas_plan.domain import scene_problem
from aas_plan.planning.result import Plan

DEFAULT_TASK = "bddl/kitchen_moka_pot_on_stove.bddl"


def stage_one(path: str) -> tuple[Scene, Plan] | int:
    """Parse and plan; the exit code where that fails."""
    try:
        scene = load_bddl(path)
    except BDDLError as err:
        print(err, file=sys.stderr)
        return 2
    print(f"task      {path}")
    print(f"language  {scene.language}")
    print(f"objects   {', '.join(f'{n} ({c})' for n, c in scene.objects.items())}")
    print("goal      " + " ".join(str(a) for a in formula_atoms(scene.goal)))
    domain, problem = to_pddl(scene)
    grounded = scene_problem(scene)
    print(
        f"pddl      domain {len(domain.splitlines())} lines; problem {len(problem.splitlines())} lines, "
        f"{len(grounded.objects)} objects, {len(grounded.init)} init facts"
    )
    result = plan(scene)
    if isinstance(result, NoPlan):
        print(f"no plan: {result.message}")
        return 3
    valid = "valid" if result.valid else result.validation.reason
    print(f"\nStage I   {len(result)} atomic steps ({result.planner}; UP validator: {valid})")
    for i, step in enumerate(result.steps, start=1):
        print(f"  {i}. {step.text:<50} {step}")
    return scene, result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task", nargs="?", default=DEFAULT_TASK)
    parser.add_argument("--out", default=".demo", help="where the demo and the dataset go (default .demo)")
    args = parser.parse_args(argv)
    found = stage_one(args.task)
    if isinstance(found, int):
        return found
    try:
        from aas_plan.datasets import export, slice_file
        from aas_plan.options.generate import generate
        from aas_plan.segments import compare
        from aas_plan.segments.model import Segmentation
        from aas_plan.sim import DemoFile
    except ImportError as err:
        print(f"\nLIBERO is not installed ({err}): pip install -e '.[libero]' to run the rest")
        return 0
    out = Path(args.out)
    warnings.simplefilter("ignore")  # LIBERO's and robosuite's own deprecation notes
    print("\nrunning the plan's options in LIBERO (one rollout from LIBERO's init state 0) ...")
    report = generate(args.task, 1, out / "demo.hdf5", seed=0)
    if report.path is None:
        print(f"the rollout failed: {'; '.join(report.failures)}")
        return 1
    with DemoFile(report.path) as demos:
        demo_id = demos.demo_ids[0]
        demo = demos[demo_id]
        truth = Segmentation.from_data(demo.attrs["segmentation"])
        T = demo.T
    print(f"demo      {report.path}: {T} frames, LIBERO judges it a success")
    sliced = slice_file(report.path, segmenter=None, verified_only=False)
    if sliced.rejected:
        for demo_id, reasons in sliced.rejected.items():
            print(f"Stage II  {demo_id} rejected: {'; '.join(reasons)}")
        return 1
    print("\nStage II–III  segments cut from the replayed states (the options' own boundaries in brackets)")
    print(f"  {'step':<56} {'frames':<9} {'(truth)':<11} {'conf':>5}  verified")
    for seg, gold in zip(sliced.segments, truth.segments, strict=True):
        verdict = "yes" if seg.verified else "NO: " + "; ".join(seg.failing)
        name = f"{seg.index + 1}. {seg.op}({', '.join(seg.args)})"
        frames, own = f"{seg.start}–{seg.end}", f"({gold.start}–{gold.end})"
        print(f"  {name:<56} {frames:<9} {own:<11} {seg.confidence:>5.2f}  {verdict}")
    metrics = compare(sliced.segmentations[demo_id], truth)
    print(f"  against the truth: IoU_idx {metrics.iou:.3f}, start MAE {metrics.mae_start:.1f} frames")
    dataset = export(sliced.segments, out / "atomic")
    print(f"\ndataset   {dataset.hdf5} ({dataset.total} atomic demos), manifest {dataset.manifest}")
    return 0 if all(s.verified for s in sliced.segments) else 1


if __name__ == "__main__":
    sys.exit(main())
