"""A domain of one's own (`examples/stack_domain.py`: LIBERO's plus ``stack`` and ``stacked``,
in one module outside the package) gets PDDL, HDDL, plans, verification and segmentation."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any

from aas_plan import LIBERO_DOMAIN, StateSegmenter, load_bddl, plan, to_pddl, verify
from aas_plan.domain import scene_problem
from aas_plan.htn import to_hddl
from aas_plan.segments.model import Segmentation, SegmentationError
from aas_plan.sim import DemoFile

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))

from stack_domain import STACK_DOMAIN  # noqa: E402

BOWL, PLATE = "akita_black_bowl_1", "plate_1"


def _stack_problem(scene: Any) -> Any:
    """The scene's problem in the stack domain, with the goal in its own predicate."""
    problem = scene_problem(scene, domain=STACK_DOMAIN)
    return dataclasses.replace(problem, goal=(("stacked", BOWL, PLATE),))


def test_the_new_operator_reaches_pddl_hddl_and_both_planners() -> None:
    from unified_planning.io import PDDLReader

    scene = load_bddl(ROOT / "bddl" / "tabletop_bowl_on_plate.bddl")
    domain, _ = to_pddl(scene, STACK_DOMAIN)
    assert "(:action stack" in domain and "(stacked ?a - movable ?b - movable)" in domain
    assert "stack" not in to_pddl(scene)[0].replace("stacked", "")  # LIBERO's own is untouched
    hddl_domain, hddl_problem = to_hddl(scene, STACK_DOMAIN)
    read = PDDLReader().parse_problem_string(hddl_domain, hddl_problem)
    assert "put_stacked_fetch" in {m.name for m in read.methods}
    problem = _stack_problem(scene)
    for planner in ("pyperplan", "htn"):
        found = plan(problem, planner=planner, domain=STACK_DOMAIN)
        assert [s.op for s in found.steps] == ["pick", "stack"], planner
        assert found.validation is not None and found.validation.valid
        assert found.steps[1].text == "stack the black bowl on the plate"  # the operator's template
    assert not [s for s in plan(scene).steps if s.op == "stack"]  # LIBERO's plan has no stack


def test_a_goal_the_new_operator_cannot_reach_is_explained_from_the_domain() -> None:
    problem = _stack_problem(load_bddl(ROOT / "bddl" / "tabletop_bowl_on_plate.bddl"))
    onto_table = dataclasses.replace(problem, goal=(("stacked", BOWL, "main_table"),))
    result = plan(onto_table, domain=STACK_DOMAIN)
    assert not result and result.reason == "goal out of reach"
    assert result.blocked == (
        "stacked(akita_black_bowl_1, main_table): stack takes a movable as ?b, and main_table is a fixture",
    )
    assert plan(problem).blocked == ("stacked(akita_black_bowl_1, plate_1): no action makes stacked true",)


def test_the_new_predicate_is_verified_and_segmented_on_replayed_states(generated: dict[str, Any]) -> None:
    bddl, report = generated["bowl"]
    scene = load_bddl(bddl)
    found = plan(_stack_problem(scene), domain=STACK_DOMAIN)
    assert [s.op for s in found.steps] == ["pick", "stack"]
    with DemoFile(report.path) as demos:
        demo = demos["demo_0"]
        truth = Segmentation.from_data(demo.attrs["segmentation"])
        assert [s.op for s in truth.segments] == ["pick", "place_on"]
        relabelled = truth.segments[1].model_copy(update={"op": "stack"})
        as_stack = truth.model_copy(update={"segments": (truth.segments[0], relabelled)})
        checked = verify(demo, as_stack, scene, domain=STACK_DOMAIN)
        assert checked.passed, checked.table()
        post = {c.atom: c.actual for c in checked.segments[1].post}
        assert post[f"stacked({BOWL}, {PLATE})"] is True  # the evaluator, on the last state
        pre = {c.atom: c.actual for c in checked.segments[0].post}
        assert f"stacked({BOWL}, {PLATE})" not in pre
        try:
            verify(demo, as_stack, scene)
        except SegmentationError as err:  # LIBERO's domain has no stack: refused, not misread
            assert "unknown operator 'stack'" in str(err)
        else:
            raise AssertionError("LIBERO's domain verified a stack segment")
        cut = StateSegmenter(domain=STACK_DOMAIN).segment(demo, scene, found)
        assert isinstance(cut, Segmentation), cut
        assert [s.op for s in cut.segments] == ["pick", "stack"]
        assert abs(cut.segments[1].start - truth.segments[1].start) <= 10, (cut, truth)
    assert LIBERO_DOMAIN.schema.predicate("on") is STACK_DOMAIN.schema.predicate("on")
