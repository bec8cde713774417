"""Segments, Stage III validation, confidence and the paper's metrics, on hand-computed cases."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError

from aas_plan.planning.result import Step
from aas_plan.schema import LIBERO_SCHEMA, Duration
from aas_plan.segments import (
    DurationModel,
    Segment,
    Segmentation,
    SegmentationError,
    Weights,
    calibrate,
    change_points,
    compare,
    confident,
    dataset_summary,
    duration_slack,
    jitter_agreement,
    jittered,
    kendalls_w,
    load_segmentations,
    mean_metrics,
    stability_at_jitter,
    uniform,
    validate,
    with_confidence,
)
from aas_plan.segments.metrics import (
    boundary_mae,
    cnt_ord,
    edit_sim,
    interval_iou,
    iou_idx,
    levenshtein,
    seq_acc,
)

PICK = ("pick", ("bowl_1", "table_region"))
PLACE = ("place_in", ("bowl_1", "drawer"))
CLOSE = ("close", ("drawer",))
PLAN = [Step(op=o, args=a, text="") for o, a in (PICK, PLACE, CLOSE)]


def seg(label: tuple[str, tuple[str, ...]], start: int, end: int, confidence: float = 1.0) -> Segment:
    return Segment(op=label[0], args=label[1], start=start, end=end, confidence=confidence)


def segmentation(
    *bounds: tuple[int, int], labels: tuple = (PICK, PLACE, CLOSE), demo: str = "demo_0"
) -> Segmentation:
    segs = tuple(seg(lab, s, e) for lab, (s, e) in zip(labels, bounds, strict=True))
    return Segmentation(demo=demo, T=bounds[-1][1] + 1, segments=segs)


GOLD = segmentation((0, 49), (50, 129), (130, 169))


# -- the contract -------------------------------------------------------------------------


def test_frame_convention_is_inclusive() -> None:
    assert GOLD.segments[0].duration == 50 and GOLD.T == 170
    assert GOLD.labels == [PICK, PLACE, CLOSE]


def test_segmentation_must_partition_the_demo() -> None:
    with pytest.raises(
        ValidationError, match=r"segments\[0\].start is 1: the first segment must start at frame 0"
    ):
        Segmentation(demo="d", T=10, segments=(seg(PICK, 1, 9),))
    with pytest.raises(ValidationError, match=r"segments\[1\].start is 6: must start at 5"):
        Segmentation(demo="d", T=10, segments=(seg(PICK, 0, 4), seg(PLACE, 6, 9)))
    with pytest.raises(ValidationError, match=r"the last segment must end at T-1 = 9"):
        Segmentation(demo="d", T=10, segments=(seg(PICK, 0, 8),))
    with pytest.raises(ValidationError, match="end 3 is before start 5"):
        seg(PICK, 5, 3)
    with pytest.raises(ValidationError):
        seg(PICK, 0, 3, confidence=1.5)


def test_json_round_trip_and_errors_name_the_field(tmp_path: Path) -> None:
    path = GOLD.save(tmp_path / "seg.json")
    assert Segmentation.load(path) == GOLD
    data = json.loads(path.read_text())
    assert set(data) == {"demo", "T", "segments"}
    assert set(data["segments"][0]) == {"op", "args", "start", "end", "confidence"}
    del data["T"]
    with pytest.raises(SegmentationError, match="T: Field required"):
        Segmentation.from_data(data, "x.json")
    data["T"] = 170
    data["segments"][1]["start"] = "soon"
    with pytest.raises(SegmentationError, match=r"segments\.1\.start"):
        Segmentation.from_data(data, "x.json")
    with pytest.raises(SegmentationError, match=r"bad\.json:1:2: not JSON"):
        Segmentation.from_json("{oops", "bad.json")
    (tmp_path / "many.json").write_text(json.dumps([GOLD.model_dump(), GOLD.model_dump()]))
    assert load_segmentations(tmp_path / "many.json") == [GOLD, GOLD]


# -- Stage III --------------------------------------------------------------------------------


def test_validate_accepts_a_fitting_segmentation() -> None:
    report = validate(GOLD, PLAN)
    assert report.accepted and not report.failures


def test_validate_says_which_check_failed_for_which_segment_and_by_how_much() -> None:
    long_place = segmentation((0, 49), (50, 189), (190, 229))
    report = validate(long_place, PLAN)
    assert not report.accepted
    (failure,) = report.failures
    assert (failure.check, failure.segment, failure.amount) == ("duration", 1, 20)
    assert "lasts 140 frames, 20 too long for [30, 120]" in failure.detail

    swapped = segmentation((0, 49), (50, 129), (130, 169), labels=(PLACE, PICK, CLOSE))
    orders = [c for c in validate(swapped, PLAN).failures if c.check == "order"]
    assert [c.segment for c in orders] == [0, 1]

    short = segmentation((0, 49), (50, 129), labels=(PICK, PLACE))
    count = validate(short, PLAN).failures[0]
    assert (count.check, count.amount) == ("count", -1)


def test_duration_model_overrides_and_fit() -> None:
    model = DurationModel.from_schema()
    assert model.bounds("place_in") == Duration(min_frames=30, max_frames=120)
    model = model.with_class("place_in", Duration(min_frames=10, max_frames=200))
    model = model.with_task("kitchen", "place_in", Duration(min_frames=40, max_frames=60))
    assert model.bounds("place_in").max_frames == 200
    assert model.bounds("place_in", task="kitchen").max_frames == 60
    long_place = segmentation((0, 49), (50, 189), (190, 229))
    assert validate(long_place, PLAN, model).accepted
    assert not validate(long_place, PLAN, model, task="kitchen").accepted
    data = [segmentation((0, 49), (50, 50 + d), (51 + d, 90 + d)) for d in range(40, 80)]
    fitted = DurationModel.from_schema().fit(data, quantiles=(0.0, 1.0), margin=0.0)
    assert fitted.bounds("place_in") == Duration(min_frames=41, max_frames=80)
    assert fitted.bounds("pick") == Duration(min_frames=50, max_frames=50)
    with pytest.raises(KeyError, match="no duration bounds for operator 'juggle'"):
        fitted.bounds("juggle")
    # by default the quantiles are widened by a quarter either way: people vary more than a sample
    widened = DurationModel.from_schema().fit(data, quantiles=(0.0, 1.0))
    assert widened.bounds("place_in") == Duration(min_frames=30, max_frames=100)
    with pytest.raises(ValueError, match="margin"):
        DurationModel.from_schema().fit(data, margin=1.5)
    # a slow dataset (every pick and place twice the schema's longest) is slow for the classes it
    # has too few of as well: their bounds stretch by as much
    slow = [segmentation((0, 239), (240, 479), (480, 719)) for _ in range(6)]
    stretched = DurationModel.from_schema().fit(slow, quantiles=(0.0, 1.0), margin=0.0)
    assert stretched.bounds("pick") == Duration(min_frames=240, max_frames=240)
    schema_open = DurationModel.from_schema().bounds("open")
    assert stretched.bounds("open").max_frames == 2 * schema_open.max_frames
    assert stretched.bounds("open").min_frames == schema_open.min_frames


def test_a_fit_with_tasks_gives_each_task_with_enough_samples_its_own_bounds() -> None:
    quick = [segmentation((0, 49), (50, 50 + d), (51 + d, 90 + d)) for d in range(40, 50)]  # 10
    slow = [segmentation((0, 49), (50, 150 + d), (151 + d, 190 + d)) for d in range(4)]  # 4: too few
    data, tasks = [*quick, *slow], ["quick"] * 10 + ["slow"] * 4
    fitted = DurationModel.from_schema().fit(data, quantiles=(0.0, 1.0), margin=0.0, tasks=tasks)
    assert fitted.bounds("place_in", task="quick") == Duration(min_frames=41, max_frames=50)
    assert fitted.bounds("place_in", task="slow") == fitted.bounds("place_in")  # the class's
    assert fitted.bounds("place_in") == Duration(min_frames=41, max_frames=104)
    assert validate(data[-1], PLAN, fitted, task="slow").accepted
    assert not validate(data[-1], PLAN, fitted, task="quick").accepted  # too long for that task
    assert DurationModel.from_data(fitted.to_data()).to_data() == fitted.to_data()
    with pytest.raises(ValueError, match="3 tasks given for 14 segmentations"):
        DurationModel.from_schema().fit(data, tasks=tasks[:3])


def test_duration_bounds_round_trip_and_bad_files_name_the_entry(tmp_path: Path) -> None:
    model = DurationModel.from_schema().with_class("pick", Duration(min_frames=25, max_frames=300))
    model = model.with_task("kitchen", "place_in", Duration(min_frames=40, max_frames=60))
    path = tmp_path / "durations.json"
    model.save(path)
    loaded = DurationModel.load(path)
    assert loaded.bounds("pick") == Duration(min_frames=25, max_frames=300)
    assert loaded.bounds("place_in", task="kitchen") == Duration(min_frames=40, max_frames=60)
    assert loaded.to_data() == model.to_data()
    assert DurationModel.unbounded().bounds("pick").contains(10_000)
    path.write_text('{"classes": {"pick": [30]}}')
    expected = r"durations\.json: classes\.pick: expected \[min_frames, max_frames\]"
    with pytest.raises(ValueError, match=expected):
        DurationModel.load(path)
    path.write_text('{"classes": {"juggle": [1, 2]}}')
    with pytest.raises(ValueError, match=r"classes\.juggle: unknown operator"):
        DurationModel.load(path)
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not a readable JSON file"):
        DurationModel.load(path)


def test_duration_slack_and_calibration() -> None:
    bounds = Duration(min_frames=30, max_frames=120)
    assert duration_slack(75, bounds) == 1.0
    assert duration_slack(30, bounds) == 0.0 and duration_slack(29, bounds) == 0.0
    assert duration_slack(51, bounds) == pytest.approx(21 / 45)
    assert calibrate(1.0, 1.0, 1.0) == 1.0
    assert calibrate(0.8, 0.4, 0.6) == pytest.approx(0.5 * 0.8 + 0.25 * 0.4 + 0.25 * 0.6)
    assert calibrate(0.8, 0.4, 0.6, Weights(model=1, slack=0, jitter=0)) == pytest.approx(0.8)
    assert calibrate(0.8, 0.4, None) == pytest.approx((0.5 * 0.8 + 0.25 * 0.4) / 0.75)
    with pytest.raises(ValueError, match="model_score must lie in"):
        calibrate(1.2, 0, 0)


def test_confidence_blends_slack_and_jitter() -> None:
    jittered_run = segmentation((0, 47), (48, 129), (130, 169))
    assert jitter_agreement(GOLD, [jittered_run], 0) == pytest.approx(48 / 50)
    scored = with_confidence(GOLD, [jittered_run])
    first = scored.segments[0]
    slack = duration_slack(50, LIBERO_SCHEMA.operator(GOLD.segments[0].op).duration)
    assert first.confidence == pytest.approx(0.5 * 1.0 + 0.25 * slack + 0.25 * 48 / 50)
    assert confident([scored], threshold=0.99) == []
    assert confident([scored], threshold=0.5) == [scored]


# -- keyframes --------------------------------------------------------------------------------


def test_keyframes() -> None:
    assert uniform(100, 5) == [0, 25, 50, 74, 99]
    assert uniform(3, 10) == [0, 1, 2]
    frames = uniform(200, 16)
    moved = jittered(frames, 2, 200, seed=7)
    assert moved == jittered(frames, 2, 200, seed=7)
    assert jittered(frames, 0, 200) == frames
    assert all(0 <= f < 200 for f in moved)
    assert all(min(abs(m - f) for f in frames) <= 2 for m in moved)
    gripper = [-1.0] * 10 + [1.0] * 10 + [-1.0] * 5
    assert change_points(gripper, threshold=0.5) == [10, 20]
    assert change_points(gripper, threshold=0.5, min_gap=11) == [10, 21]  # held back until the gap passed
    assert change_points([0.0, 1.0, 0.0, 1.0, 1.0], threshold=0.5, min_gap=3) == [1]


# -- metrics, by hand ---------------------------------------------------------------------------


def test_interval_iou_and_levenshtein() -> None:
    assert interval_iou((0, 9), (5, 14)) == pytest.approx(5 / 15)
    assert interval_iou((0, 9), (10, 19)) == 0.0
    assert interval_iou((3, 3), (3, 3)) == 1.0
    assert levenshtein("abc", "ac") == 1 and levenshtein("kitten", "sitting") == 3


def test_sequence_metrics() -> None:
    gold = [PICK, PLACE, CLOSE]
    assert seq_acc(gold, gold) == 1.0 and seq_acc([PICK, CLOSE], gold) == 0.0
    assert edit_sim([PICK, CLOSE], gold) == pytest.approx(2 / 3)
    assert edit_sim([PICK, PLACE, CLOSE, CLOSE], gold) == pytest.approx(3 / 4)
    assert cnt_ord(gold, gold) == 1.0 and cnt_ord([PLACE, PICK, CLOSE], gold) == 0.0


def test_interval_metrics() -> None:
    pred = segmentation((0, 9), (10, 19), labels=(PICK, PLACE))
    gold = segmentation((0, 11), (12, 19), labels=(PICK, PLACE))
    assert boundary_mae(pred.segments, gold.segments) == (1.0, 1.0, 2.0)
    assert iou_idx(pred.segments, gold.segments) == pytest.approx((10 / 12 + 8 / 10) / 2)
    one = segmentation((0, 19), labels=(PICK,))
    assert iou_idx(one.segments, gold.segments) == pytest.approx((12 / 20) / 2)  # the missing step scores 0
    metrics = compare(pred, gold)
    assert (metrics.seq_acc, metrics.cnt_ord, metrics.mae_dur) == (1.0, 1.0, 2.0)
    means = mean_metrics([metrics, compare(gold, gold)])
    assert means["iou"] == pytest.approx(((10 / 12 + 8 / 10) / 2 + 1) / 2)
    assert set(means) == {"seq_acc", "edit_sim", "cnt_ord", "iou", "mae_start", "mae_end", "mae_dur"}


def test_stability_at_jitter() -> None:
    plus = segmentation((0, 51), (52, 129), (130, 169))
    minus = segmentation((0, 47), (48, 129), (130, 169))
    expected = (iou_idx(plus.segments, GOLD.segments) + iou_idx(minus.segments, GOLD.segments)) / 2
    assert stability_at_jitter(GOLD, [plus, minus]) == pytest.approx(expected)
    assert stability_at_jitter(GOLD, [GOLD]) == 1.0


def test_kendalls_w_by_hand() -> None:
    assert kendalls_w([[1, 2, 3], [1, 2, 3], [1, 2, 3]]) == pytest.approx(1.0)
    # rank sums 5, 6, 7: S = 2, W = 12·2 / (3²·(3³−3)) = 1/9
    assert kendalls_w([[1, 2, 3], [1, 2, 3], [3, 2, 1]]) == pytest.approx(1 / 9)
    # ties: row 1 ranks (1.5, 1.5, 3), T = 2³ − 2 = 6; sums 2.5, 3.5, 6; S = 6.5; W = 78 / (96 − 12)
    assert kendalls_w([[1, 1, 2], [1, 2, 3]]) == pytest.approx(78 / 84)
    with pytest.raises(ValueError, match="at least 2 runs"):
        kendalls_w([[1, 2, 3]])


def test_dataset_summary() -> None:
    summary = dataset_summary([GOLD, segmentation((0, 49), (50, 89), labels=(PICK, PLACE))], demos=4)
    assert (summary.demos, summary.successful, summary.success_rate) == (4, 2, 0.5)
    assert summary.mean_segments_per_demo == 2.5 and summary.mean_trajectory_length == (170 + 90) / 2


# -- properties -----------------------------------------------------------------------------------

spans = st.tuples(st.integers(0, 300), st.integers(0, 300)).map(lambda p: (min(p), max(p)))


@given(spans, spans)
def test_iou_is_symmetric_and_bounded(a: tuple[int, int], b: tuple[int, int]) -> None:
    assert interval_iou(a, b) == interval_iou(b, a)
    assert 0.0 <= interval_iou(a, b) <= 1.0
    assert interval_iou(a, a) == 1.0


@st.composite
def segmentations(draw: st.DrawFn) -> Segmentation:
    k = draw(st.integers(1, 6))
    cuts = sorted(draw(st.lists(st.integers(1, 400), min_size=k, max_size=k, unique=True)))
    starts = [0, *cuts[:-1]]
    ends = [c - 1 for c in cuts]
    labels = [("pick", (f"o{i}",)) for i in range(k)]
    return Segmentation(
        demo="d",
        T=cuts[-1],
        segments=tuple(seg(lab, s, e) for lab, s, e in zip(labels, starts, ends, strict=True)),
    )


@given(segmentations())
def test_identical_inputs_score_one(s: Segmentation) -> None:
    m = compare(s, s)
    assert (m.seq_acc, m.edit_sim, m.cnt_ord, m.iou) == (1.0, 1.0, 1.0, 1.0)
    assert (m.mae_start, m.mae_end, m.mae_dur) == (0.0, 0.0, 0.0)
    assert stability_at_jitter(s, [s]) == 1.0


@given(st.lists(st.lists(st.integers(0, 5), min_size=4, max_size=4), min_size=2, max_size=5))
def test_kendalls_w_is_bounded(scores: list[list[int]]) -> None:
    assert -1e-12 <= kendalls_w(scores) <= 1.0 + 1e-12
