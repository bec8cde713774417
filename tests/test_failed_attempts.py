"""Failed attempts in a ground truth (issue 40): a segment marked as one (`Segment.failed`) is kept
in the segmentation, checked by `verify` to have failed as marked, and not counted against the
demo; `aas-plan verify DEMO` reads the stored truth; a rollout is a success only where its truth
verifies on its states (`verify_record`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from aas_plan.bddl import load_bddl
from aas_plan.cli import main
from aas_plan.segments import Segment, Segmentation, SegmentationError
from aas_plan.sim import DemoFile, DemoRecord
from aas_plan.sim.verify import verify


def test_a_failed_mark_round_trips_and_is_left_out_of_json_when_absent() -> None:
    plain = Segment(op="pick", args=("bowl_1",), start=0, end=9)
    marked = plain.model_copy(update={"failed": "termination not reached: grasped(bowl_1)"})
    assert "failed" not in json.loads(plain.model_dump_json())
    assert Segment.model_validate_json(marked.model_dump_json()) == marked
    cut = Segmentation(
        demo="demo_0", T=20, segments=(marked, plain.model_copy(update={"start": 10, "end": 19}))
    )
    assert Segmentation.from_json(cut.model_dump_json()) == cut


def test_the_segments_that_count_take_the_failed_attempts_frames_and_metrics_read_them() -> None:
    """`counted` gives an attempt's frames to what follows it (a trailing one to what precedes
    it); `compare` reads the counted steps unless asked to keep attempts."""
    from aas_plan.segments.metrics import compare

    def seg(op: str, start: int, end: int, failed: str | None = None) -> Segment:
        return Segment(op=op, args=("bowl_1",), start=start, end=end, failed=failed)

    segs = (seg("pick", 0, 9, "slip"), seg("pick", 10, 19), seg("place", 20, 34), seg("place", 35, 39, "x"))
    truth = Segmentation(demo="demo_0", T=40, segments=segs)
    assert truth.attempts == [0, 3]
    counted = truth.counted()
    assert [(s.op, s.start, s.end) for s in counted.segments] == [("pick", 0, 19), ("place", 20, 39)]
    assert counted.counted() is counted and not counted.attempts
    pred = Segmentation(demo="demo_0", T=40, segments=(seg("pick", 0, 19), seg("place", 20, 39)))
    assert compare(pred, truth).seq_acc == 1.0 and compare(pred, truth).iou == 1.0
    assert compare(pred, truth, attempts=True).seq_acc == 0.0
    with pytest.raises(SegmentationError, match="every segment is a failed attempt"):
        Segmentation(demo="d", T=5, segments=(seg("pick", 0, 4, "no"),)).counted()


def test_stage_iii_and_the_metrics_command_read_the_segments_that_count(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`validate` accepts a truth whose failed attempt precedes its retry; `aas-plan metrics`
    merges attempts by default and keeps them with --attempts."""
    from aas_plan.segments import validate

    def seg(op: str, start: int, end: int, failed: str | None = None) -> Segment:
        return Segment(op=op, args=("bowl_1",), start=start, end=end, failed=failed)

    truth = Segmentation(
        demo="demo_0",
        T=200,
        segments=(seg("pick", 0, 59, "slip"), seg("pick", 60, 119), seg("place_on", 120, 199)),
    )
    labels = [("pick", ("bowl_1",)), ("place_on", ("bowl_1",))]
    assert validate(truth, labels).accepted
    assert not validate(
        truth.model_copy(
            update={"segments": tuple(s.model_copy(update={"failed": None}) for s in truth.segments)}
        ),
        labels,
    ).accepted
    pred = Segmentation(demo="demo_0", T=200, segments=(seg("pick", 0, 119), seg("place_on", 120, 199)))
    (tmp_path / "gold.json").write_text(truth.model_dump_json())
    (tmp_path / "pred.json").write_text(pred.model_dump_json())
    argv = ["metrics", str(tmp_path / "pred.json"), str(tmp_path / "gold.json"), "--json"]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["seq_acc"] == 1.0
    assert main([*argv, "--attempts"]) == 0
    assert json.loads(capsys.readouterr().out)["seq_acc"] == 0.0


def _truth(path: Path, demo_id: str = "demo_0") -> Segmentation:
    with DemoFile(path) as demos:
        return Segmentation.from_data(demos[demo_id].attrs["segmentation"], str(path))


def _with_attempt(truth: Segmentation, frames: int, why: str | None) -> Segmentation:
    """``truth`` with a first attempt at its first step over its first ``frames`` frames, before
    the real one (which then starts there)."""
    first = truth.segments[0]
    attempt = first.model_copy(update={"end": frames - 1, "failed": why})
    rest = (first.model_copy(update={"start": frames}), *truth.segments[1:])
    return truth.model_copy(update={"segments": (attempt, *rest)})


@pytest.mark.libero
def test_verify_passes_a_marked_failed_attempt_and_fails_it_unmarked_or_mismarked(generated: dict) -> None:
    """On a generated demo: the first few frames of its pick, as an attempt (the bowl not yet
    grasped), pass marked and fail unmarked; the whole pick marked failed is no failed attempt."""
    bddl, report = generated["bowl"]
    scene = load_bddl(bddl)
    truth = _truth(report.path)
    with DemoFile(report.path) as demos:
        demo = demos["demo_0"]
        marked = verify(
            demo, _with_attempt(truth, 10, "termination not reached: grasped(akita_black_bowl_1)"), scene
        )
        assert marked.passed, marked.table()
        assert marked.segments[0].attempt is not None and "failed attempt, as marked" in marked.table()
        unmarked = verify(demo, _with_attempt(truth, 10, None), scene)
        assert not unmarked.passed and not unmarked.segments[0].passed
        # a whole, successful pick marked as failed (then a one-frame pick): the mark is wrong
        mismarked = _with_attempt(truth, truth.segments[0].end, "not so")
        wrong = verify(demo, mismarked, scene)
        assert not wrong.segments[0].passed and "but it is not one" in wrong.table()
        assert "attempt" not in json.loads(verify(demo, truth, scene).to_json())["segments"][0]


@pytest.mark.libero
def test_aas_plan_verify_reads_the_stored_truth(generated: dict, capsys: pytest.CaptureFixture[str]) -> None:
    _, report = generated["bowl"]
    assert main(["verify", str(report.path), "-q"]) == 0
    out = capsys.readouterr().out
    assert out.count("PASS") == 2
    human = Path(__file__).parent / "fixtures" / "robosuite" / "1.0.1" / "stack" / "panda" / "demo.hdf5"
    bddl = Path(__file__).parents[1] / "bddl" / "robosuite" / "stack.bddl"
    assert main(["verify", str(human), "--bddl", str(bddl)]) == 2
    assert "stores no ground-truth segmentation; give one with --segments" in capsys.readouterr().err


@pytest.mark.libero
def test_a_rollout_whose_truth_does_not_verify_is_no_success(generated: dict) -> None:
    """`verify_record` on a demo's states as written: its truth passes; the truth with the pick
    ended before the grasp fails, and says which atom (what `generate` then reports)."""
    from aas_plan.options.generate import unverified, verify_record

    bddl, report = generated["bowl"]
    scene = load_bddl(bddl)
    truth = _truth(report.path)
    with DemoFile(report.path) as demos:
        demo: Any = demos["demo_0"]
        record = DemoRecord(
            np.asarray(demo.states), np.asarray(demo.dataset("actions")), demo.model_xml, attrs={}
        )
    assert verify_record(record, truth, scene).passed
    segs = list(truth.segments)
    cut = 10
    segs[0] = segs[0].model_copy(update={"end": cut - 1})
    segs[1] = segs[1].model_copy(update={"start": cut})
    early = verify_record(record, truth.model_copy(update={"segments": tuple(segs)}), scene)
    assert not early.passed
    assert "[0] pick(" in unverified(early) and "grasped" in unverified(early)
