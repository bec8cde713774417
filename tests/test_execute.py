"""Execution monitoring: a plan checked against observed facts, planning again from any state,
recoveries recorded as what happened, β = the operator's effects, and rollouts that never raise."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import pytest

from aas_plan import LIBERO_SCHEMA, BDDLWarning, Plan, load_bddl, plan
from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import scene_problem
from aas_plan.options.execute import reaches
from aas_plan.segments.model import Segmentation
from aas_plan.sim import DemoFile
from aas_plan.sim.verify import verify

ROOT = Path(__file__).resolve().parents[1]
STATIC = {p.name for p in LIBERO_SCHEMA.predicates if p.static}


def _scene(path: Path) -> Scene:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        return load_bddl(path)


def test_termination_is_every_declared_effect() -> None:
    for op in LIBERO_SCHEMA.operators:
        beta = {(lit.predicate, lit.args, lit.positive) for lit in op.termination}
        assert beta == {(x.predicate, x.args, True) for x in op.add} | {
            (x.predicate, x.args, False) for x in op.delete
        }, op.name
    pick = LIBERO_SCHEMA.operator("pick")
    assert "¬on(?o, ?l)" in map(str, pick.termination) and "clear(?l)" in map(str, pick.termination)


def test_a_plan_reaches_its_goal_from_its_own_initial_state_only() -> None:
    scene = _scene(ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl")
    problem = scene_problem(scene)
    found = plan(scene)
    assert isinstance(found, Plan)
    assert reaches(LIBERO_SCHEMA, problem.init, found.steps, problem.goal)
    # the drawer already open: the plan's first step (open it) no longer applies
    unit = found.steps[0].args[0]
    opened = (problem.init - {("closed", unit)}) | {("opened", unit), ("accessible", unit)}
    assert not reaches(LIBERO_SCHEMA, opened, found.steps, problem.goal)
    assert not reaches(LIBERO_SCHEMA, problem.init, found.steps[:-1], problem.goal)


def test_plan_from_an_observed_state() -> None:
    """With the bowl already in the hand and the drawer open, the plan starts by putting it in."""
    scene = _scene(ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl")
    problem = scene_problem(scene)
    unit = next(f[1] for f in problem.init if f[0] == "openable")
    bowl = next(n for n, t in problem.objects.items() if t == "movable" and ("slides", n) not in problem.init)
    dynamic = {f for f in problem.init if f[0] not in STATIC}
    held = {f for f in dynamic if not (f[0] in ("at", "on") and f[1] == bowl) and f != ("hand_empty",)}
    held -= {("closed", unit)}
    held |= {("grasped", bowl), ("opened", unit), ("accessible", unit)}
    here = problem.at_state(held, STATIC)
    assert {f for f in here.init if f[0] in STATIC} == {f for f in problem.init if f[0] in STATIC}
    found = plan(here)
    assert isinstance(found, Plan) and found.valid
    assert [s.op for s in found.steps][:1] == ["place_in"]
    assert found.task == scene.task_name and found.language == scene.language


@pytest.mark.libero
@pytest.mark.slow
def test_a_failed_grasp_is_recovered_and_kept_as_what_happened(
    libero_task: Callable[[str, str], Path], tmp_path: Path
) -> None:
    """From LIBERO's init state 0 the first pinch of the shallow white bowl slips: the rollout
    plans again from what it sees and picks it with another grasp. The ground truth keeps both
    picks; the one that reached β verifies, the failed attempt does not (rightly)."""
    from aas_plan.options.generate import generate

    task = libero_task("libero_90", "KITCHEN_SCENE9_put_the_white_bowl_on_top_of_the_cabinet")
    report = generate(task, 1, tmp_path / "demo.hdf5")
    assert report.successes == 1, report.failures
    assert report.recoveries[0] >= 1
    with DemoFile(tmp_path / "demo.hdf5") as demos:
        demo = demos["demo_0"]
        runs = demo.attrs["options"]
        assert demo.attrs["recoveries"] == report.recoveries[0]
        truth = Segmentation.from_data(demo.attrs["segmentation"])
        assert [f"{s.op}({', '.join(s.args)})" for s in truth.segments] == [r["step"] for r in runs]
        assert [s.op for s in truth.segments].count("pick") >= 2
        checked = verify(demo, truth, _scene(task))
        for run, seg in zip(runs, checked.segments, strict=True):
            assert seg.passed == run["terminated"], checked.table()
        assert all(g.passed for g in checked.goal)


@pytest.mark.libero
@pytest.mark.slow
def test_generate_never_raises_where_the_options_cannot(libero_task: Callable[[str, str], Path]) -> None:
    """A bowl resting on a cookie box (an object, not a region) used to crash the pick's β with a
    traceback; now every rollout is judged, whatever happens."""
    from aas_plan.options.generate import generate

    task = libero_task("libero_spatial", "black_bowl_on_the_cookie_box_and_place_it_on_the_plate")
    report = generate(task, 1, None)
    assert report.attempts == 1
    assert report.successes + len(report.failures) == 1
