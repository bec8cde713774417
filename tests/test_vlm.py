"""The VLM path: prompts, the reply schema, the strict parser on recorded replies, and retries."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aas_plan import Plan, load_bddl, plan
from aas_plan.segments import (
    DemoInfo,
    Rejection,
    ReplyProblems,
    Segmentation,
    VLMSegmenter,
    build_prompt,
    parse_response,
    response_schema,
)

ROOT = Path(__file__).resolve().parents[1]
SCENE = load_bddl(ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl")
PLAN = plan(SCENE)
assert isinstance(PLAN, Plan)
T = 300

OPEN = {"op": "open", "args": ["wooden_cabinet_1_bottom_region"]}
PICK = {"op": "pick", "args": ["akita_black_bowl_1", "kitchen_table_akita_black_bowl_init_region"]}
PLACE = {"op": "place_in", "args": ["akita_black_bowl_1", "wooden_cabinet_1_bottom_region"]}
CLOSE = {"op": "close", "args": ["wooden_cabinet_1_bottom_region"]}


def reply(*segments: tuple[dict[str, object], int, int], fence: bool = True) -> str:
    body = json.dumps(
        {"segments": [{**lab, "start": s, "end": e, "confidence": 0.9} for lab, s, e in segments]}
    )
    return f"Here is the segmentation:\n```json\n{body}\n```\n" if fence else body


# Recorded replies, one per kind of fault.
CORRECT = reply((OPEN, 0, 79), (PICK, 80, 159), (PLACE, 160, 239), (CLOSE, 240, 299))
OFF_BY_ONE = reply((OPEN, 0, 79), (PICK, 80, 159), (PLACE, 160, 239), (CLOSE, 240, 300), fence=False)
OVERLAPPING = reply((OPEN, 0, 85), (PICK, 80, 159), (PLACE, 160, 239), (CLOSE, 240, 299))
MISSING_STEP = reply((OPEN, 0, 99), (PICK, 100, 199), (PLACE, 200, 299))
WRONG_LABEL = reply((OPEN, 0, 79), (PLACE, 80, 159), (PICK, 160, 239), (CLOSE, 240, 299))
NOT_JSON = "I think the robot first opens the drawer, then picks up the bowl."


def test_prompt_carries_scene_schema_plan_and_keyframes() -> None:
    messages = build_prompt(SCENE, PLAN, [0, 100, 299], T)
    assert [m["role"] for m in messages] == ["system", "user"]
    text = " ".join(p["text"] for m in messages for p in m["content"] if p["type"] == "text")
    assert "exactly 4 contiguous segments" in text
    assert SCENE.language in text and "akita_black_bowl_1 (akita_black_bowl)" in text
    assert "place_in(?o: movable, ?c: region)" in text
    assert "2. place_in(akita_black_bowl_1, wooden_cabinet_1_bottom_region) — put the black bowl in" in text
    assert "T=300 frames at 20 Hz" in text
    images = [p["frame"] for p in messages[1]["content"] if p["type"] == "image"]
    assert images == [0, 100, 299]


def test_response_schema_fixes_count_and_labels() -> None:
    schema = response_schema(PLAN, T)
    segments = schema["properties"]["segments"]
    assert segments["minItems"] == segments["maxItems"] == 4 and segments["items"] is False
    assert [i["properties"]["op"]["const"] for i in segments["prefixItems"]] == [
        "open",
        "pick",
        "place_in",
        "close",
    ]
    assert segments["prefixItems"][2]["properties"]["args"]["const"] == PLACE["args"]
    assert segments["prefixItems"][0]["properties"]["end"]["maximum"] == T - 1


def test_correct_reply_in_markdown_fences() -> None:
    result = parse_response(CORRECT, PLAN, T, "demo_7")
    assert isinstance(result, Segmentation)
    assert result.demo == "demo_7" and [s.duration for s in result.segments] == [80, 80, 80, 60]
    assert result.segments[0].confidence == 0.9


@pytest.mark.parametrize(
    ("text", "problem", "steps"),
    [
        (OFF_BY_ONE, "the last segment ends at 300, expected T-1 = 299", (3,)),
        (OVERLAPPING, "segment 1 starts at 80, expected 86: it overlaps the previous segment", (0, 1)),
        (MISSING_STEP, "expected 4 segments, one per plan step, got 3", (3,)),
        (
            WRONG_LABEL,
            "segment 1 is labelled place_in(akita_black_bowl_1, wooden_cabinet_1_bottom_region), "
            "plan step 1 is pick(",
            (1, 2),
        ),
        (NOT_JSON, "the reply is not JSON", (0, 1, 2, 3)),
    ],
    ids=["off_by_one", "overlapping", "missing_step", "wrong_label", "not_json"],
)
def test_faulty_replies_say_exactly_what_is_wrong(text: str, problem: str, steps: tuple[int, ...]) -> None:
    result = parse_response(text, PLAN, T)
    assert isinstance(result, ReplyProblems) and not result
    assert any(p.startswith(problem) for p in result.problems), result.problems
    assert result.steps == steps


def test_segmenter_retries_failing_steps_with_a_refined_prompt() -> None:
    replies = iter([OVERLAPPING, CORRECT])
    seen: list[list[dict[str, object]]] = []

    def client(messages: list[dict[str, object]]) -> str:
        seen.append(messages)
        return next(replies)

    result = VLMSegmenter(client).segment(DemoInfo("demo_3", T), SCENE, PLAN)
    assert isinstance(result, Segmentation) and result.demo == "demo_3"
    assert len(seen) == 2
    refined = seen[1][-1]["content"][0]["text"]  # type: ignore[index]
    assert "overlaps the previous segment" in refined
    assert "Revise the boundaries of step(s) 0 (open(wooden_cabinet_1_bottom_region)), 1 (pick(" in refined
    assert all(0.0 <= s.confidence <= 1.0 for s in result.segments)
    # no jittered runs: c = (0.5 · 0.9 + 0.25 · slack) / 0.75, slack of 80 frames in [30, 250] = 50/110
    assert result.segments[0].confidence == pytest.approx((0.5 * 0.9 + 0.25 * 50 / 110) / 0.75)


def test_segmenter_rejects_after_its_retries_with_every_reason() -> None:
    calls = []

    def client(messages: list[dict[str, object]]) -> str:
        calls.append(1)
        return NOT_JSON

    result = VLMSegmenter(client, max_retries=2).segment(DemoInfo("demo_4", T), SCENE, PLAN)
    assert isinstance(result, Rejection) and not result
    assert len(calls) == 3 and result.reasons[0].startswith("the reply is not JSON")


def test_segmenter_rejects_spans_outside_the_duration_bounds() -> None:
    too_fast = reply((OPEN, 0, 9), (PICK, 10, 159), (PLACE, 160, 239), (CLOSE, 240, 299))
    result = VLMSegmenter(lambda _: too_fast, max_retries=0).segment(DemoInfo("d", T), SCENE, PLAN)
    assert isinstance(result, Rejection)
    assert "segment 0 open(wooden_cabinet_1_bottom_region) lasts 10 frames, 20 too short" in result.reasons[0]
