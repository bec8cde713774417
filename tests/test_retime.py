"""Human timing put into scripted demos: pauses, slowed motion and second grasps in the recorded
actions, the ground truth carried through, and the state segmenter on the result (re-simulated in LIBERO)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from aas_plan.segments import compare
from aas_plan.segments.model import Segment, Segmentation
from aas_plan.sim import DemoFile, DemoFileError
from aas_plan.sim.retime import EDGE, SETTLE, Timing, carried, retime


def _truth(*spans: tuple[int, int]) -> Segmentation:
    segments = tuple(
        Segment(op="pick", args=(f"o{i}", "r"), start=a, end=b) for i, (a, b) in enumerate(spans)
    )
    return Segmentation(demo="demo_0", T=spans[-1][1] + 1, segments=segments)


def _actions(n: int) -> np.ndarray:
    out = np.zeros((n, 7))
    out[:, 0] = np.where(np.arange(n) % 20 < 10, 1.0, 0.0)  # moving, then still, every 20 frames
    out[:, 6] = np.where(np.arange(n) > n // 2, 1.0, -1.0)  # the gripper closes halfway
    return out


def test_pauses_fall_inside_steps_where_the_arm_was_still_and_keep_the_grip() -> None:
    truth = _truth((0, 59), (60, 119), (120, 199))
    actions = _actions(199)  # one fewer than the frames: the last frame follows the last action
    out, index = retime(actions, truth, Timing(pauses=3, pause_frames=(10, 40), seed=3))
    assert len(index) == 200 and np.all(np.diff(index) >= 1)
    held = len(out) - len(actions)
    assert 30 <= held <= 120
    inserted = np.flatnonzero(np.diff(index) > 1) + 1  # frames a pause was put before
    assert len(inserted) >= 1
    for t in inserted:
        seg = next(s for s in truth.segments if s.start <= t <= s.end)
        assert seg.start + EDGE <= t <= seg.end - EDGE  # inside its step, away from the ends
        assert np.linalg.norm(actions[t - 1, :3]) < 0.1  # where the arm was hardly moving
        hold = out[index[t] - 1]
        assert not hold[:6].any() and hold[6] == actions[t - 1, 6]  # still, the grip as it was
    moved = carried(truth, index, len(out) + 1, "demo_0")
    assert [s.start for s in moved.segments] == [int(index[s.start]) for s in truth.segments]
    assert moved.segments[-1].end == len(out)


def test_slowing_spreads_each_motion_over_more_frames() -> None:
    truth = _truth((0, 99), (100, 199))
    actions = _actions(199)
    out, index = retime(actions, truth, Timing(slow=1.6))
    assert abs(len(out) - 1.6 * len(actions)) <= 1
    # the same motion in all: each command cut to 1/1.6, as often again
    assert np.isclose(out[:, 0].sum(), actions[:, 0].sum(), rtol=0.01)
    assert np.all(np.abs(out[:, 0]) <= 1.0 / 1.6 + 1e-9)
    assert abs(index[100] - 160) <= 1


def test_a_second_attempt_lets_the_grasp_slip_and_takes_it_again_inside_the_step() -> None:
    truth = _truth((0, 99), (100, 199))  # picks: the gripper closes at frame 100, in the second
    actions = _actions(199)
    out, index = retime(actions, truth, Timing(regrasps=1))
    t = 100 + SETTLE  # where the attempt goes in: the fingers have shut
    assert index[t] - index[t - 1] > 1 and np.array_equal(
        np.diff(index)[np.arange(199) != t - 1], np.ones(198)
    )
    attempt = out[index[t - 1] + 1 : index[t]]
    grip = attempt[:, 6]
    assert grip[0] == 1.0 and grip[-1] == 1.0 and (grip == -1.0).any()  # held, let go, held again
    first_open = int(np.argmax(grip < 0))
    assert attempt[:first_open, 2].sum() > 0  # lifted before the slip
    assert np.isclose(attempt[:, 2].sum(), 0.0)  # and back down where it was
    assert not attempt[:, [0, 1, 3, 4, 5]].any()
    moved = carried(truth, index, len(out) + 1, "demo_0")
    assert moved.segments[1].start == 100 and moved.segments[1].end == len(out)  # inside its step
    # a grasp with no room for an attempt before its step ends gets none
    late = _truth((0, 99), (100, 100 + SETTLE), (101 + SETTLE, 199))
    again, _ = retime(actions, late, Timing(regrasps=1))
    assert len(again) == len(actions)


def test_bad_timings_are_refused() -> None:
    for bad in (
        {"pauses": -1},
        {"regrasps": -1},
        {"pause_frames": (0, 3)},
        {"pause_frames": (5, 2)},
        {"slow": 0.5},
    ):
        with pytest.raises(ValueError):
            Timing(**bad)  # type: ignore[arg-type]


@pytest.mark.libero
@pytest.mark.slow
def test_retimed_demos_replay_in_libero_and_segment_as_their_truth(
    generated: dict[str, Any], tmp_path: Path
) -> None:
    from aas_plan.bddl import load_bddl
    from aas_plan.planning import plan
    from aas_plan.segments.durations import DurationModel
    from aas_plan.sim.retime import retime_file
    from aas_plan.sim.state_segmenter import StateSegmenter

    bddl, report = generated["bowl"]
    same = retime_file(report.path, tmp_path / "same.hdf5", Timing(), demos=["demo_1"])
    assert same.kept == ("demo_0",)  # the one asked for, renumbered in its new file
    with DemoFile(report.path) as a, DemoFile(tmp_path / "same.hdf5") as b:
        # retimed by nothing: the very same states
        assert np.array_equal(np.asarray(a["demo_1"].states)[:, 1:], np.asarray(b["demo_0"].states)[:, 1:])
    scene = load_bddl(bddl)
    found = plan(scene)
    kept = 0
    variants = (  # one re-simulation each, the two demos shared out
        ("pauses", Timing(pauses=3), "demo_0"),
        ("slow", Timing(slow=1.6), "demo_1"),
        ("regrasp", Timing(regrasps=1), "demo_0"),
    )
    for name, timing, demo_id in variants:
        out = retime_file(report.path, tmp_path / f"{name}.hdf5", timing, demos=[demo_id])
        assert len(out.kept) + len(out.dropped) == 1
        if out.path is None:
            continue
        with DemoFile(out.path) as demos:
            for demo in demos:
                assert demo.attrs["source_demo"] == demo_id
                truth = Segmentation.from_data(demo.attrs["segmentation"])
                assert truth.T == demo.T
                # the lengths are human ones now: Stage III takes any, the cut is the test
                segmenter = StateSegmenter(durations=DurationModel.unbounded())
                found_cut = segmenter.segment(demo, scene, found)  # type: ignore[arg-type]
                assert isinstance(found_cut, Segmentation), found_cut
                metrics = compare(found_cut, truth)
                assert metrics.seq_acc == 1.0
                assert metrics.iou >= 0.85, (name, found_cut, truth)
                kept += 1
    with pytest.raises(DemoFileError, match="no demo demo_7 in it; it has demo_0, demo_1"):
        retime_file(report.path, tmp_path / "none.hdf5", Timing(), demos=["demo_7"])
    assert kept >= 2  # most retimed runs still succeed in LIBERO


@pytest.mark.libero
@pytest.mark.slow
def test_cli_perturb_writes_retimed_demos_and_never_overwrites_its_source(
    generated: dict[str, Any], tmp_path: Path
) -> None:
    from aas_plan.cli import main

    _, report = generated["bowl"]
    out = tmp_path / "human.hdf5"
    args = ["--pauses", "2", "--pause-frames", "10-20", "--slow", "1.3", "--regrasps", "1", "--seed", "4"]
    assert main(["perturb", str(report.path), "-o", str(out), *args, "--demo", "demo_0"]) == 0
    with DemoFile(out) as demos, DemoFile(report.path) as source:
        assert len(demos) == 1
        for demo in demos:
            timing = json.loads(demo.attrs["timing"])  # dicts are stored as JSON, as LIBERO does
            assert timing["regrasps"] == 1 and timing["slow"] == 1.3 and timing["pause_frames"] == [10, 20]
            original = next(d for d in source if d.demo_id == demo.attrs["source_demo"])
            assert demo.T > 1.3 * (original.T - 1)  # slowed, and then held and tried again
    before = out.read_bytes()
    assert main(["perturb", str(out), "-o", str(out)]) == 2
    assert out.read_bytes() == before
    assert main(["perturb", str(tmp_path / "missing.hdf5"), "-o", str(tmp_path / "x.hdf5")]) == 2
