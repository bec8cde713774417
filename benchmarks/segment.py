"""The state segmenter on generated demos against their ground truth, with the paper's metrics,
and its throughput.

    python benchmarks/segment.py DIR_OR_FILES... [--jitter 2] [--fit | --durations FILE]

DIR holds HDF5 files written by ``aas-plan generate`` (or benchmarks/generate.py --out DIR, or
their human-timed variants from benchmarks/retime.py). Prints JSON: demos, segmentation success
(accepted and SeqAcc 1; also among demos whose own ground truth verifies — a rejection whose
truth fails `verify` too is right), mean SeqAcc / EditSim / Cnt/Ord / IoU_idx / MAE, Stability@Jitter
(keyframes moved by up to ±jitter frames), and frames segmented per second: the cues (predicate
evaluation on every frame) and the segmenting, on a replay already built; compiling each demo's
model is timed apart, and so is the floor, one pass of ``mj_kinematics + mj_collision`` over
the same states. Stage III checks lengths against the schema's bounds, those in FILE, or
with ``--fit`` bounds fitted to the demos themselves (a first pass with no bounds, then
`DurationModel.fit`), as ``aas-plan batch`` does; the bounds used are in the output.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def _floor(replay: Any, demo: Any) -> float:
    """Seconds of ``mj_kinematics + mj_collision`` over every state of the demo (one pass)."""
    import mujoco

    model, data = replay.model, replay.data
    states = demo.states_at(list(range(demo.T)))
    start = time.perf_counter()
    for state in states:
        data.qpos[:] = state[1 : 1 + model.nq]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("paths", nargs="+")
    parser.add_argument("--jitter", type=int, default=2)
    bounds = parser.add_mutually_exclusive_group()
    bounds.add_argument("--fit", action="store_true", help="fit the duration bounds to these demos")
    bounds.add_argument("--durations", default=None, help="duration bounds (JSON, DurationModel.save)")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    from aas_plan import parse_bddl, plan
    from aas_plan.planning.result import Plan
    from aas_plan.segments import compare, mean_metrics
    from aas_plan.segments.durations import DurationModel
    from aas_plan.segments.keyframes import jittered
    from aas_plan.segments.metrics import stability_at_jitter
    from aas_plan.segments.model import Segmentation
    from aas_plan.sim import DemoFile, Replay
    from aas_plan.sim.state_segmenter import StateSegmenter, step_cues
    from aas_plan.sim.verify import verify

    files = [
        p for x in args.paths for p in (sorted(Path(x).glob("*.hdf5")) if Path(x).is_dir() else [Path(x)])
    ]

    def tasks() -> Iterator[tuple[Path, DemoFile, Any, Plan]]:
        """Each non-empty file, open, with its task and plan."""
        for path in files:
            with DemoFile(path) as demos:
                if not len(demos):
                    continue
                scene = parse_bddl(demos.attrs["bddl_file_content"], str(demos.attrs["bddl_file_name"]))
                found = plan(scene)
                assert isinstance(found, Plan)
                yield path, demos, scene, found

    cached: dict[tuple[str, str], Any] = {}
    seconds = 0.0  # the cues' evaluation (in the first pass, where there is one) and the segmenting
    build_seconds = 0.0  # compiling each demo's model (Replay.from_demo), apart
    floor_seconds = 0.0  # mj_kinematics + mj_collision on each demo's states, once: the floor
    durations = DurationModel.load(args.durations) if args.durations else None
    if args.fit:  # a first pass with no bounds; the fit learns from what it cuts
        first = StateSegmenter(jitter=0, durations=DurationModel.unbounded())
        cuts, names = [], []
        for path, demos, scene, found in tasks():
            for demo in demos:
                start = time.perf_counter()
                replay = Replay.from_demo(demo, scene)
                built = time.perf_counter()
                cues = step_cues(demo, scene, found, None, replay)
                seconds += time.perf_counter() - built
                build_seconds += built - start
                floor_seconds += _floor(replay, demo)
                cached[(str(path), demo.demo_id)] = cues
                result = first.segment(demo, scene, found, cues=cues)
                if isinstance(result, Segmentation):
                    cuts.append(result)
                    names.append(scene.task_name)
        durations = DurationModel.from_schema().fit(cuts, tasks=names)
    pairs, stabilities, per_task, rejected = [], [], {}, []
    frames = truth_fails = 0
    segmenter = StateSegmenter(jitter=args.jitter, durations=durations)
    for path, demos, scene, found in tasks():
        ok = 0
        for demo in demos:
            gold = Segmentation.from_data(demo.attrs["segmentation"], f"{path}:{demo.demo_id}")
            cues = cached.get((str(path), demo.demo_id))
            if cues is None:
                start = time.perf_counter()
                replay = Replay.from_demo(demo, scene)
                build_seconds += time.perf_counter() - start
                floor_seconds += _floor(replay, demo)
                start = time.perf_counter()
                cues = step_cues(demo, scene, found, None, replay)
                seconds += time.perf_counter() - start
            start = time.perf_counter()
            result = segmenter.segment(demo, scene, found, cues=cues)
            seconds += time.perf_counter() - start
            frames += demo.T
            if not isinstance(result, Segmentation):
                rejected.append(f"{path.stem}/{demo.demo_id}: {result}")
                # a rejection is right where the demo's own ground truth does not verify either
                # (a step's effects do not hold where the demo moves on to the next)
                truth_fails += not verify(demo, gold, scene).passed
                continue
            metrics = compare(result, gold)
            pairs.append(metrics)
            ok += metrics.seq_acc == 1.0
            # Stability@Jitter: keyframes every other frame, at jitter 0 and ±jitter
            base = list(range(0, demo.T, 2))
            ref = StateSegmenter(frames=base, jitter=0, durations=durations).segment(
                demo, scene, found, cues=cues
            )
            runs = [
                StateSegmenter(
                    frames=jittered(base, args.jitter, demo.T, seed=s), jitter=0, durations=durations
                ).segment(demo, scene, found, cues=cues)
                for s in (1, 2, 3)
            ]
            runs = [r for r in runs if isinstance(r, Segmentation)]
            if isinstance(ref, Segmentation) and runs:
                stabilities.append(stability_at_jitter(ref, runs))
        per_task[path.stem] = {"demos": len(demos), "accepted_in_order": ok}
    total = sum(t["demos"] for t in per_task.values())
    accepted = sum(t["accepted_in_order"] for t in per_task.values())
    out = {
        "demos": total,
        "segmentation_success": round(accepted / total, 4) if total else 0.0,
        "rejected_whose_truth_fails_verification": truth_fails,
        "segmentation_success_where_the_truth_verifies": (
            round(accepted / (total - truth_fails), 4) if total > truth_fails else 0.0
        ),
        "metrics": {k: round(v, 4) for k, v in mean_metrics(pairs).items()} if pairs else {},
        "stability_at_jitter": round(sum(stabilities) / len(stabilities), 4) if stabilities else None,
        "frames_per_second": round(frames / seconds, 1) if seconds else 0.0,
        "replay_build_seconds": round(build_seconds, 2),
        "frames_per_second_with_replay_build": (
            round(frames / (seconds + build_seconds), 1) if seconds + build_seconds else 0.0
        ),
        "floor_states_per_second": round(frames / floor_seconds, 1) if floor_seconds else 0.0,
        "seconds_over_floor": round(seconds / floor_seconds, 2) if floor_seconds else None,
        "target_frames_per_second": 10000,
        "durations": (durations or DurationModel.from_schema()).to_data()["classes"],
        "rejected": rejected[:20],
        "per_task": per_task,
    }
    json.dump(out, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
