"""Replayed states on the command line: ``verify``, ``atoms``, ``perturb`` and ``segment``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from aas_plan.bddl import BDDLError, Scene, load_bddl, parse_bddl
from aas_plan.cli import vlm
from aas_plan.cli.common import (
    ASSETS,
    JSON,
    TASK_OF_DEMOS,
    about,
    command,
    emit_json,
    output_flag,
    print_err,
    scene_or_none,
    usage_error,
)
from aas_plan.cli.types import frame_list, frame_range, non_negative, stretch
from aas_plan.errors import EXIT_BAD_INPUT, EXIT_CHECK_FAILED, EXIT_NO_PLAN, EXIT_OK
from aas_plan.planning import NoPlan, plan

if TYPE_CHECKING:
    from aas_plan.sim import DemoFile

EXAMPLES = {
    "verify": "aas-plan verify demos/bowl.hdf5 --segments seg.json",
    "atoms": "aas-plan atoms demos/bowl.hdf5 --frames 0,60",
    "perturb": "aas-plan perturb demos/bowl.hdf5 -o human/bowl.hdf5 --pauses 3 --slow 1.6 --regrasps 1",
    "segment": "aas-plan segment demos/bowl.hdf5 --json -o seg.json",
}


def demo_scene(path: str, bddl: str | None, demo_file: DemoFile) -> Scene | None:
    """The scene of a demo file: ``--bddl`` if given, else the task the file records."""
    from aas_plan.sim import DemoFileError

    try:
        source, text = demo_file.task(bddl)
    except DemoFileError:
        print_err(f"{path}: error: the file names no BDDL task (bddl_file_name); pass --bddl FILE")
        return None
    if text is None:
        return scene_or_none(source)
    try:
        return parse_bddl(text, source)
    except BDDLError as err:
        print_err(str(err))
        return None


def recorded_task(demo_file: DemoFile) -> str | None:
    """The task a demo file records (its stored BDDL's, else its file name's), None if none."""
    from aas_plan.sim import DemoFileError

    try:
        source, text = demo_file.task()
        return (parse_bddl(text, source) if text is not None else load_bddl(source)).task_name
    except (DemoFileError, BDDLError, OSError):
        return None


def _stored(demos: Any, only: str | None, source: str) -> list[Any]:
    """The ground truth stored with each demo (``aas-plan generate``'s ``segmentation``
    attribute), or with ``only``; a SegmentationError where a demo has none."""
    from aas_plan.segments import Segmentation, SegmentationError

    out = []
    for demo_id in [only] if only else demos.demo_ids:
        if demo_id not in demos.demo_ids:
            raise SegmentationError(f"{source}: no demo {demo_id!r} (it has {', '.join(demos.demo_ids)})")
        raw = demos[demo_id].attrs.get("segmentation")
        if raw is None:
            raise SegmentationError(
                f"{source}: {demo_id} stores no ground-truth segmentation; give one with --segments SEG.json"
            )
        out.append(Segmentation.from_data(raw, f"{source}: {demo_id}: its stored segmentation"))
    return out


def cmd_verify(args: argparse.Namespace) -> int:
    """``aas-plan verify DEMO.hdf5 [--segments SEG.json]``: pre/postconditions on replayed
    states, for each segmentation in the file (one or a list, as ``segment --json`` writes), or
    by default for the ground truth stored with each demo."""
    from aas_plan.segments import load_segmentations
    from aas_plan.sim import DemoFile
    from aas_plan.sim.verify import verify

    segmentations = []
    if args.segments:
        with about(args.segments):
            segmentations = load_segmentations(args.segments)
        if args.demo:
            segmentations = [s for s in segmentations if s.demo == args.demo] or segmentations[:1]
    reports = []
    with DemoFile(args.demo_file, args.assets) as demos:
        scene = demo_scene(args.demo_file, args.bddl, demos)
        if scene is None:
            return EXIT_BAD_INPUT
        if not args.segments:
            segmentations = _stored(demos, args.demo, args.demo_file)
        for segmentation in segmentations:
            demo_id = args.demo or segmentation.demo
            if demo_id not in demos.demo_ids:
                print_err(
                    f"{args.segments}: error: {args.demo_file} has no demo {demo_id!r}"
                    f" (it has {', '.join(demos.demo_ids)})"
                )
                return EXIT_BAD_INPUT
            with about(args.segments or args.demo_file):
                reports.append(verify(demos[demo_id], segmentation, scene))
    if args.json:  # a list, as segment --json writes
        print(json.dumps([json.loads(r.to_json()) for r in reports], indent=2))
    else:
        print("\n".join(r.table() for r in reports))
    return EXIT_OK if all(r.passed for r in reports) else EXIT_CHECK_FAILED


def cmd_atoms(args: argparse.Namespace) -> int:
    """``aas-plan atoms DEMO.hdf5 --frames 0,50,100``: the truth table of the scene's atoms."""
    from aas_plan.sim import DemoFile, Replay

    with DemoFile(args.demo_file, args.assets) as demos:
        scene = demo_scene(args.demo_file, args.bddl, demos)
        if scene is None:
            return EXIT_BAD_INPUT
        demo = demos[args.demo or demos.demo_ids[0]] if args.demo or demos.demo_ids else None
        if demo is None:
            print_err(f"{args.demo_file}: error: the file holds no demo")
            return EXIT_BAD_INPUT
        frames = args.frames if args.frames is not None else [0, demo.T - 1]
        with about(args.demo_file):
            table = Replay.from_demo(demo, scene).atoms(frames)
    if args.json:
        print(json.dumps(table.to_dict(), indent=2))
        return EXIT_OK
    width = max(len(" ".join(a)) for a in table.atoms) + 2
    print("atom".ljust(width) + " ".join(f"{f:>6}" for f in table.frames))
    for j, atom in enumerate(table.atoms):
        marks = " ".join(f"{'T' if v else '.':>6}" for v in table.values[:, j])
        print(f"({' '.join(atom)})".ljust(width) + marks)
    return EXIT_OK


def cmd_perturb(args: argparse.Namespace) -> int:
    """``aas-plan perturb DEMO.hdf5 -o OUT.hdf5 --pauses 3 --slow 1.6 --regrasps 1``: human timing
    put into generated demos, re-simulated in LIBERO, kept where LIBERO still judges success."""
    if Path(args.output).resolve() == Path(args.demo_file).resolve():
        print_err(f"{args.output}: error: the output would overwrite the demos it is made from")
        return EXIT_BAD_INPUT
    from aas_plan.sim.retime import Timing, retime_file

    timing = Timing(
        pauses=args.pauses,
        pause_frames=args.pause_frames,
        slow=args.slow,
        regrasps=args.regrasps,
        seed=args.seed,
    )
    with about(args.demo_file):
        report = retime_file(args.demo_file, args.output, timing, demos=args.demo)
    for why in report.dropped:
        print(f"  dropped {why}")
    if report.path is None and all(why.endswith("no ground-truth segmentation") for why in report.dropped):
        print_err(
            f"{args.demo_file}: error: no demo has a ground-truth segmentation to carry through"
            " the retiming (aas-plan generate writes them)"
        )
        return EXIT_BAD_INPUT
    if report.path is None:
        print_err(f"{args.demo_file}: no demo is left a success after retiming; nothing written")
        return EXIT_CHECK_FAILED
    print(f"{len(report.kept)} demos kept, {len(report.dropped)} dropped; wrote {report.path}")
    return EXIT_OK


def _segment_line(demo_id: str, result: Any) -> str:
    return f"{demo_id}: " + "  ".join(
        f"{s.op}({', '.join(s.args)})[{s.start}-{s.end}] c={s.confidence:.2f}" for s in result.segments
    )


def cmd_segment(args: argparse.Namespace) -> int:
    """``aas-plan segment DEMO.hdf5 [--bddl FILE] --json``: segment demos from replayed states."""
    from aas_plan.segments import DurationModel, Segmentation
    from aas_plan.sim import DemoFile
    from aas_plan.sim.state_segmenter import StateSegmenter

    results: list[dict[str, object]] = []
    rejected = 0
    quiet = args.json or args.output
    durations = DurationModel.load(args.durations) if args.durations else None
    with DemoFile(args.demo_file, args.assets) as demos, about(args.demo_file):
        scene = demo_scene(args.demo_file, args.bddl, demos)
        if scene is None:
            return EXIT_BAD_INPUT
        if args.bddl and not args.force:
            recorded = recorded_task(demos)
            if recorded is not None and recorded != scene.task_name:
                print_err(
                    f"{args.demo_file}: error: the file records task {recorded!r}, --bddl gives"
                    f" {scene.task_name!r}; pass --force to segment it as that task anyway"
                )
                return EXIT_BAD_INPUT
        found = plan(scene)
        if isinstance(found, NoPlan):
            print_err(f"{scene.task_name}: no plan: {found.message}")
            return EXIT_NO_PLAN
        ids = [args.demo] if args.demo else demos.demo_ids
        if args.segmenter != "state" and not args.vlm:
            return usage_error(f"--segmenter {args.segmenter} needs --vlm PROVIDER:MODEL")
        if args.dry_run:
            if args.segmenter == "state":
                return usage_error("--dry-run is for --segmenter vlm or vlm+state")
            return vlm.dry_run(args, demos, ids, scene, found)
        segmenter = StateSegmenter(durations=durations)
        asker, client = vlm.segmenter(args) if args.segmenter != "state" else (None, None)
        asked = vlm.run(args, asker, demos, ids, scene, found) if asker is not None else {}
        spent = {demo_id: said for demo_id, (_, said) in asked.items()}
        for demo_id in ids:
            result = (
                asked[demo_id][0] if asker is not None else segmenter.segment(demos[demo_id], scene, found)
            )
            if isinstance(result, Segmentation):
                results.append(json.loads(result.model_dump_json()))
                if not quiet:
                    print(_segment_line(demo_id, result))
            else:
                rejected += 1
                results.append({"demo": demo_id, "rejected": list(result.reasons)})
                if not quiet:
                    print(str(result))
    if quiet:  # always a list, which validate, metrics and verify all read
        emit_json(results, args.output)
    if client is not None:
        vlm.record(args, client, spent)
    return EXIT_CHECK_FAILED if rejected else EXIT_OK


def register(sub: Any) -> None:
    """Add ``verify``, ``atoms``, ``perturb`` and ``segment``."""
    p = command(
        sub,
        "verify",
        "check each segment's pre/postconditions on replayed states",
        EXAMPLES["verify"],
        (JSON, TASK_OF_DEMOS, ASSETS),
    )
    p.add_argument("demo_file", metavar="DEMO.hdf5")
    p.add_argument(
        "--segments",
        metavar="SEG.json",
        help="one segmentation or a list (segment --json); default: the ground truth stored with each demo",
    )
    p.add_argument("--demo", help="only this demo group (default: each segmentation's own demo id)")
    p.set_defaults(run=cmd_verify)

    p = command(
        sub,
        "atoms",
        "print the truth table of a demo's atoms at some frames",
        EXAMPLES["atoms"],
        (JSON, TASK_OF_DEMOS, ASSETS),
    )
    p.add_argument("demo_file", metavar="DEMO.hdf5")
    p.add_argument(
        "--frames", type=frame_list, help="comma-separated frame indices (default: first and last)"
    )
    p.add_argument("--demo", help="demo group (default: the first)")
    p.set_defaults(run=cmd_atoms)

    p = command(
        sub,
        "perturb",
        "human timing (pauses, slow motion, second grasps) put into generated demos, re-simulated",
        EXAMPLES["perturb"],
    )
    p.add_argument("demo_file", metavar="DEMO.hdf5", help="demos with ground truth (aas-plan generate)")
    output_flag(p, "OUT.hdf5", "the retimed demos", required=True)
    p.add_argument("--pauses", type=non_negative, default=0, help="holds put inside steps (default 0)")
    p.add_argument(
        "--pause-frames",
        type=frame_range,
        default=(10, 40),
        metavar="LOW-HIGH",
        help="how long each hold is, in frames (default 10-40)",
    )
    p.add_argument(
        "--slow", type=stretch, default=1.0, help="every motion this many times slower (default 1)"
    )
    p.add_argument(
        "--regrasps", type=non_negative, default=0, help="grasps let slip and taken again (default 0)"
    )
    p.add_argument(
        "--demo", action="append", metavar="ID", help="only this demo (repeatable; default: every demo)"
    )
    p.add_argument("--seed", type=int, default=0, help="where the pauses and regrasps go (default 0)")
    p.set_defaults(run=cmd_perturb)

    p = command(
        sub,
        "segment",
        "segment demos into the plan's steps from replayed states, or with a VLM (--segmenter vlm)",
        EXAMPLES["segment"],
        (JSON, TASK_OF_DEMOS, ASSETS, vlm.VLM_FLAGS),
    )
    p.add_argument("demo_file", metavar="DEMO.hdf5")
    p.add_argument("--demo", help="one demo group (default: every demo)")
    output_flag(p, "SEG.json", "write the segmentations' JSON here")
    p.add_argument(
        "--durations",
        metavar="FILE",
        help="duration bounds for Stage III (JSON, e.g. fitted by `batch --fit`; default: the"
        " schema's minimums only: never too slow)",
    )
    p.add_argument(
        "--force", action="store_true", help="segment with --bddl even where the file records another task"
    )
    p.set_defaults(run=cmd_segment)
