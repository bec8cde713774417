"""Execution monitoring: a plan checked against observed facts, planning again from any state,
recoveries recorded as what happened, β = the operator's effects, and rollouts that never raise."""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable
from pathlib import Path

import pytest

from aas_plan import LIBERO_SCHEMA, BDDLWarning, Plan, load_bddl, plan
from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import scene_problem
from aas_plan.options.execute import Episode, OptionRun, reaches
from aas_plan.options.generate import Rollout
from aas_plan.planning.result import Step
from aas_plan.segments.model import Segmentation
from aas_plan.sim import DemoFile
from aas_plan.sim.verify import verify

ROOT = Path(__file__).resolve().parents[1]
STATIC = LIBERO_SCHEMA.static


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
def test_a_dropped_object_is_picked_again_and_kept_as_what_happened(
    libero_task: Callable[[str, str], Path], tmp_path: Path
) -> None:
    """The bowl is knocked out of the hand on its way to the plate (put back where it lay, in the
    live sim): the place does not reach β, the rollout plans again from what it observes (pick,
    place) and goes on. The ground truth keeps all four options, the failed place marked a failed
    attempt: it verifies as one, the three that reached β verify, and the goal holds at the end."""
    import mujoco
    import numpy as np

    from aas_plan.options.generate import generate
    from aas_plan.options.world import World

    task = libero_task("libero_goal", "put_the_bowl_on_the_plate")
    bowl = "akita_black_bowl_1"
    start: list[np.ndarray] = []
    knocked: list[int] = []

    def knock(w: World, frame: int) -> None:
        """Once the bowl is carried 10 cm from where it lay, put it back there."""
        body = w.body(bowl)
        here = np.array(w.data.xpos[body])
        if not start:
            start.append(here)
        carried = w.holds(("grasped", bowl)) and np.linalg.norm(here[:2] - start[0][:2]) > 0.10
        if knocked or not carried:
            return
        knocked.append(frame)
        joint = w.model.body_jntadr[body]
        adr, dof = w.model.jnt_qposadr[joint], w.model.jnt_dofadr[joint]
        w.data.qpos[adr : adr + 3] = start[0]
        w.data.qvel[dof : dof + 6] = 0.0
        mujoco.mj_forward(w.model, w.data)

    report = generate(task, 1, tmp_path / "demo.hdf5", disturb=knock)
    assert knocked, "the bowl was never carried"
    assert report.successes == 1, report.failures
    assert report.recoveries == (1,)
    with DemoFile(tmp_path / "demo.hdf5") as demos:
        demo = demos["demo_0"]
        runs = demo.attrs["options"]
        assert [(r["step"].split("(")[0], r["terminated"]) for r in runs] == [
            ("pick", True),
            ("place_on", False),
            ("pick", True),
            ("place_on", True),
        ]
        truth = Segmentation.from_data(demo.attrs["segmentation"])
        assert [f"{s.op}({', '.join(s.args)})" for s in truth.segments] == [r["step"] for r in runs]
        checked = verify(demo, truth, _scene(task))
        for run, seg in zip(runs, checked.segments, strict=True):
            assert (seg.attempt is None) == run["terminated"], checked.table()
            assert seg.passed, checked.table()  # the failed place failed, as marked
        assert checked.passed and all(g.passed for g in checked.goal)
        unmarked = truth.model_copy(
            update={"segments": tuple(s.model_copy(update={"failed": None}) for s in truth.segments)}
        )
        assert not verify(demo, unmarked, _scene(task)).passed  # the attempt, unmarked, fails


@pytest.mark.libero
@pytest.mark.slow
def test_with_no_recovery_left_a_step_never_starts_where_its_preconditions_fail(
    libero_task: Callable[[str, str], Path], tmp_path: Path
) -> None:
    """The drawer is shut (in the live sim) while the bowl is carried to it, and no recovery is
    allowed: the pick still ends (its effects hold), but the place is not started in a state its
    preconditions do not hold in (its segment could never verify); the rollout fails naming it."""
    import mujoco

    from aas_plan.options.generate import generate
    from aas_plan.options.world import World

    task = libero_task("libero_goal", "open_the_top_drawer_and_put_the_bowl_inside")
    region = "wooden_cabinet_1_top_region"
    shut: list[int] = []

    def shut_drawer(w: World, frame: int) -> None:
        if shut or not w.holds(("grasped", "akita_black_bowl_1")):
            return
        shut.append(frame)
        joint = w.joint(region)
        w.data.qpos[w.model.jnt_qposadr[joint]] = 0.0
        w.data.qvel[w.model.jnt_dofadr[joint]] = 0.0
        mujoco.mj_forward(w.model, w.data)

    out = tmp_path / "demo.hdf5"
    report = generate(task, 1, out, disturb=shut_drawer, max_recoveries=0, keep_failures=True)
    assert shut, "the bowl was never grasped"
    assert report.successes == 0
    assert len(report.failures) == 1
    assert f"place_in(akita_black_bowl_1, {region}): preconditions do not hold: " in report.failures[0]
    assert f"accessible({region})" in report.failures[0]
    # the failed rollout is kept apart: the demo file holds successes only, and batch skips the other
    assert report.failed_path == tmp_path / "demo.failures.hdf5"
    with DemoFile(out) as demos:
        assert len(demos) == 0
    with DemoFile(report.failed_path) as failed:
        assert failed.demo_ids == ["demo_0"]
        assert not failed["demo_0"].attrs["success"]
    stats = json.loads((tmp_path / "demo.generation.json").read_text())
    assert stats["failed_rollouts"] == str(report.failed_path) and stats["successes"] == 0
    from aas_plan.datasets.batch import demo_files

    assert demo_files(tmp_path, tmp_path / "atomic") == [str(out)]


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


@pytest.mark.libero
@pytest.mark.slow
def test_a_bottle_that_must_lie_in_the_tray_is_taken_from_the_side_and_laid_down(
    libero_task: Callable[[str, str], Path], tmp_path: Path
) -> None:
    """LIBERO's In tests the tray's box, height included, and a standing ketchup bottle's origin
    is above it: no spot holds it standing. The pick looks ahead, takes it with a level side
    pinch, turns the hand down in the air, and the place lays it in the tray; both segments
    verify and the bottle lies at the end."""
    import mujoco

    from aas_plan.options.generate import generate
    from aas_plan.sim.replay import Replay

    task = libero_task("libero_90", "LIVING_ROOM_SCENE3_pick_up_the_ketchup_and_put_it_in_the_tray")
    report = generate(task, 1, tmp_path / "demo.hdf5")
    assert report.successes == 1, report.failures
    with DemoFile(tmp_path / "demo.hdf5") as demos:
        demo = demos["demo_0"]
        truth = Segmentation.from_data(demo.attrs["segmentation"])
        checked = verify(demo, truth, _scene(task))
        assert [s.passed for s in checked.segments] == [True, True], checked.table()
        assert all(g.passed for g in checked.goal)
        # the bottle's long axis (its local y, see the model): upright at the start, level at the end
        replay = Replay.from_demo(demo, _scene(task))
        body = mujoco.mj_name2id(replay.model, mujoco.mjtObj.mjOBJ_BODY, "ketchup_1_main")
        ups = []
        for state in demo.states_at([0, demo.T - 1]):
            replay.set_state(state)
            ups.append(abs(float(replay.data.xmat[body].reshape(3, 3)[2, 1])))
    assert ups[0] > 0.9 and ups[1] < 0.5, ups  # upright, then lying (over 60 degrees off vertical)


def test_a_failed_rollout_names_the_option_that_did_not_reach_its_termination() -> None:
    pick = Step(op="pick", args=("bowl_1", "table"), text="pick up the bowl")
    place = Step(op="place_in", args=("bowl_1", "basket_1_contain_region"), text="put the bowl in the basket")
    runs = [OptionRun(pick, 0, 50, True), OptionRun(place, 51, 170, False, "the arm still touches something")]
    failed = Rollout(0, "libero:0", False, Episode(options=runs), "")
    assert failed.reason == "place_in(bowl_1, basket_1_contain_region): the arm still touches something"
    stopped = Rollout(0, "libero:0", False, Episode(options=runs, stopped="why it stopped"), "")
    assert stopped.reason == "why it stopped"
    done = Rollout(0, "libero:0", False, Episode(options=runs[:1]), "")
    assert done.reason == "goal not reached"  # every option reached β, LIBERO's check did not pass
    assert Rollout(0, "libero:0", True, Episode(options=runs[:1]), "").reason == ""
