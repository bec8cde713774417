"""Executable options in real LIBERO scenes: generated demos succeed by LIBERO's own check, replay
in LIBERO, carry their ground-truth segmentation, pass verification; the state segmenter finds
their boundaries; the grasp planner on synthetic height maps."""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from aas_plan import LIBERO_SCHEMA, BDDLWarning, load_bddl, plan
from aas_plan.bddl.model import Scene
from aas_plan.errors import OptionError
from aas_plan.options.generate import GenerationReport
from aas_plan.options.geometry import HeightMap, plan_grasp
from aas_plan.options.pushing import plan_push
from aas_plan.planning.result import Plan
from aas_plan.segments import compare, validate
from aas_plan.segments.model import Segmentation
from aas_plan.sim import DemoFile
from aas_plan.sim.verify import verify

Generated = dict[str, tuple[Path, GenerationReport]]


def _scene_plan(path: Path) -> tuple[Scene, Plan]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        scene = load_bddl(path)
    found = plan(scene)
    assert isinstance(found, Plan)
    return scene, found


@pytest.mark.libero
@pytest.mark.slow
def test_generated_demos_succeed_and_carry_their_segmentation(
    generated: Generated,
) -> None:
    for key, (bddl, report) in generated.items():
        assert report.successes == report.attempts, (key, report.failures)
        scene, found = _scene_plan(bddl)
        assert report.path is not None
        with DemoFile(report.path) as demos:
            assert len(demos) == report.attempts
            assert demos.attrs["bddl_file_content"] == bddl.read_text()
            for demo in demos:
                truth = Segmentation.from_data(demo.attrs["segmentation"])
                assert truth.T == demo.T
                assert [s.start for s in truth.segments[1:]] == list(demo.attrs["boundaries"])
                assert validate(truth, found, task=scene.task_name).accepted
                # every effect holds where its option ends and the goal at the last frame. Of the
                # preconditions only a pick's at(o, l) may fail: LIBERO's own init states leave the
                # object outside its BDDL init region in many cases (LIBERO's On agrees: e.g. 29 of
                # the 50 states of "put the bowl on the plate"), which verification rightly reports.
                checked = verify(demo, truth, scene)
                assert all(c.passed for seg in checked.segments for c in seg.post), checked.table()
                assert all(g.passed for g in checked.goal), checked.table()
                failing = [c.atom for seg in checked.segments for c in seg.pre if not c.passed]
                assert all(atom.startswith("at(") for atom in failing), checked.table()


@pytest.mark.libero
@pytest.mark.slow
def test_generated_demo_replays_in_libero(generated: Generated) -> None:
    """Every demo, rebuilt from its model XML in a fresh env (as LIBERO's create_dataset does)
    and driven by its recorded actions, reproduces the recorded states (the later rollouts too,
    which `generate` runs without a recompile) and LIBERO's own success check passes at the end;
    its low-dim datasets, computed on the live model, are those of the file's model compiled."""
    from libero.libero.envs.env_wrapper import ControlEnv

    from aas_plan.sim.assets import compile_model
    from aas_plan.sim.proprio import proprio

    bddl, report = generated["bowl"]
    assert report.path is not None
    with DemoFile(report.path) as demos:
        assert len(demos) >= 2
        for demo in demos:
            env = ControlEnv(
                bddl_file_name=str(bddl),
                use_camera_obs=False,
                has_offscreen_renderer=False,
                has_renderer=False,
            )
            try:
                states = demo.states_at(list(range(demo.T)))
                actions = np.asarray(demo.dataset("actions"))
                for name, low in proprio(compile_model(demo.model_xml), states).items():
                    np.testing.assert_allclose(demo.dataset(name), low, rtol=0, atol=1e-12, err_msg=name)
                env.reset()
                env.env.reset_from_xml_string(demo.model_xml)
                env.sim.set_state_from_flattened(states[0])
                env.sim.forward()
                worst = 0.0
                for t in range(demo.T - 1):
                    env.step(actions[t])
                    error = np.abs(env.sim.get_state().flatten()[1:] - states[t + 1][1:]).max()
                    worst = max(worst, float(error))
                assert worst < 1e-6, (demo.demo_id, worst)
                env.sim.set_state_from_flattened(states[-1])
                env.sim.forward()
                assert env.env._check_success()
            finally:
                env.close()


@pytest.mark.libero
@pytest.mark.slow
def test_state_segmenter_finds_the_boundaries(generated: Generated) -> None:
    from aas_plan.sim.state_segmenter import StateSegmenter

    bddl, report = generated["bowl"]
    scene, found = _scene_plan(bddl)
    assert report.path is not None
    with DemoFile(report.path) as demos:
        for demo in demos:
            truth = Segmentation.from_data(demo.attrs["segmentation"])
            predicted = StateSegmenter().segment(demo, scene, found)
            assert isinstance(predicted, Segmentation), predicted
            metrics = compare(predicted, truth)
            assert metrics.seq_acc == 1.0
            assert metrics.iou >= 0.8, (predicted, truth)
            assert all(0.0 <= s.confidence <= 1.0 for s in predicted.segments)


@pytest.mark.libero
@pytest.mark.slow
def test_cli_segment_json_goes_straight_into_verify(
    generated: Generated, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from aas_plan.cli import main

    _, report = generated["bowl"]
    seg = tmp_path / "seg.json"
    assert main(["segment", str(report.path), "--json", "-o", str(seg)]) == 0
    data = json.loads(seg.read_text())
    assert isinstance(data, list) and [d["demo"] for d in data] == ["demo_0", "demo_1"]
    assert data[0]["segments"][0]["op"] == "pick" and data[0]["segments"][-1]["end"] == data[0]["T"] - 1
    capsys.readouterr()
    assert main(["verify", str(report.path), "--segments", str(seg)]) == 0
    assert capsys.readouterr().out.count(": PASS") == 2
    assert main(["segment", str(report.path), "--demo", "demo_1", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)) == 1  # one demo: still a list
    one = Segmentation.from_data(data[1]).save(tmp_path / "one.json")
    assert verify(report.path, one).passed  # by paths: the demo file's demo_1, its recorded task
    with DemoFile(report.path) as demos:
        assert demos.scene().task_name == "put_the_bowl_on_the_plate"
    # segmentations that cannot be about this demo: refused as bad input, naming the file
    bad = tmp_path / "bad.json"
    for change, why in (
        (lambda d: d.update(T=d["T"] + 5) or d["segments"][-1].update(end=d["T"] - 1), "covers T="),
        (lambda d: d["segments"][0].update(op="juggle"), "unknown operator 'juggle'"),
        (lambda d: d["segments"][0].update(args=["akita_black_bowl_1"]), "takes 2 argument(s)"),
        (
            lambda d: d["segments"][1].update(args=["akita_black_bowl_1", "sofa_1"]),
            "the task has no 'sofa_1'",
        ),
    ):
        one = json.loads(seg.read_text())[0]
        change(one)
        bad.write_text(json.dumps(one))
        assert main(["verify", str(report.path), "--segments", str(bad)]) == 2, why
        err = capsys.readouterr().err.strip().splitlines()[-1]  # after LIBERO's own BDDL warnings
        assert err.startswith(f"{bad}: error: ") and why in err, err


@pytest.mark.libero
@pytest.mark.slow
def test_cli_segment_refuses_another_task_unless_forced(
    generated: Generated, capsys: pytest.CaptureFixture[str]
) -> None:
    """A "put the bowl on the plate" file segmented as "open the middle drawer": refused (the file
    records its task), and with --force rejected, since the drawer never opens."""
    from aas_plan.cli import main

    _, bowl = generated["bowl"]
    drawer, _ = generated["drawer"]
    assert main(["segment", str(bowl.path), "--bddl", str(drawer)]) == 2
    err = capsys.readouterr().err
    assert "records task 'put_the_bowl_on_the_plate'" in err and "--force" in err
    assert main(["segment", str(bowl.path), "--bddl", str(drawer), "--force", "--demo", "demo_0"]) == 1
    assert "its effects do not hold" in capsys.readouterr().out


@pytest.mark.libero
@pytest.mark.slow
def test_cli_generate_writes_a_file(tmp_path: Path, libero_task: Callable[[str, str], Path]) -> None:
    from aas_plan.cli import main

    out = tmp_path / "stove.hdf5"
    code = main(["generate", str(libero_task("libero_goal", "turn_on_the_stove")), "-n", "1", "-o", str(out)])
    with DemoFile(out) as demos:
        assert code == (0 if len(demos) else 1)
        for demo in demos:
            assert demo.attrs["segmentation"]["segments"][0]["op"] == "turn_on"
        written = len(demos)
    stats = json.loads((tmp_path / "stove.generation.json").read_text())  # beside the data
    assert stats["what"] == "aas-plan generate" and stats["attempts"] == 1
    assert stats["successes"] == written and stats["versions"]["mujoco"]
    assert stats["settings"]["init"] == "libero" and len(stats["recoveries"]) == 1


def _box_map(lo: tuple[float, float], hi: tuple[float, float], top: float) -> HeightMap:
    xs = np.arange(-0.15, 0.1501, 0.004)
    ys = np.arange(-0.15, 0.1501, 0.004)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    inside = (gx >= lo[0]) & (gx <= hi[0]) & (gy >= lo[1]) & (gy <= hi[1])
    return HeightMap(xs, ys, np.where(inside, top, 0.0), inside)


@pytest.mark.parametrize("size", [(0.08, 0.04), (0.04, 0.08)])
def test_grasp_closes_across_the_narrow_side(size: tuple[float, float]) -> None:
    hx, hy = size[0] / 2, size[1] / 2
    grasp = plan_grasp(_box_map((-hx, -hy), (hx, hy), 0.05), np.zeros(3), floor=0.0)
    closing = np.array([np.cos(grasp.yaw), np.sin(grasp.yaw)])
    narrow = np.array([1.0, 0.0]) if size[0] < size[1] else np.array([0.0, 1.0])
    assert abs(closing @ narrow) > 0.95
    assert np.linalg.norm(grasp.pos[:2]) < 0.01  # at the centre of mass
    assert 0.0 < grasp.pos[2] < 0.05


def test_grasp_refuses_what_no_pinch_fits() -> None:
    """A solid disc 20 cm across has no edge or corner the fingers can close on (a box that
    size still has corners, which the planner rightly pinches)."""
    xs = np.arange(-0.15, 0.1501, 0.004)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    inside = gx**2 + gy**2 <= 0.1**2
    disc = HeightMap(xs, xs, np.where(inside, 0.05, 0.0), inside)
    with pytest.raises(OptionError, match="no top-down pinch"):
        plan_grasp(disc, np.zeros(3), floor=0.0)


@pytest.mark.libero
@pytest.mark.slow
def test_cues_read_once_per_change_equal_cues_read_on_every_state(generated: Generated) -> None:
    """`step_cues` reads the facts again only where a test they read changes (`Frames`); the
    state-by-state path (kept for custom predicates) reads them on every state: the same cues."""
    from aas_plan.sim import Replay
    from aas_plan.sim.state_segmenter import step_cues

    compared = 0
    for bddl, report in generated.values():
        scene, found = _scene_plan(bddl)
        assert report.path is not None
        with DemoFile(report.path) as demos:
            for demo in demos:
                replay = Replay.from_demo(demo, scene)
                quick = step_cues(demo, scene, found, None, replay)
                every = step_cues(demo, scene, found, None, replay, batched=False)
                assert np.array_equal(quick.beta, every.beta) and np.array_equal(quick.pre, every.pre)
                assert np.array_equal(quick.where, every.where) and np.array_equal(quick.focus, every.focus)
                compared += demo.T
                assert quick.beta.any(axis=1).all() and not quick.beta.all(), "cues that never change"
    assert compared > 200


@pytest.mark.libero
@pytest.mark.slow
def test_state_segmenter_rejects_the_wrong_plan_naming_the_literal(generated: Generated) -> None:
    """The drawer demo segmented as "open the top drawer" (the wrong drawer): β never holds, so
    the segmentation is rejected, saying which step's which effect does not hold."""
    from aas_plan.planning.result import Step
    from aas_plan.sim.state_segmenter import StateSegmenter

    bddl, report = generated["drawer"]
    scene, right = _scene_plan(bddl)
    wrong_unit = right.steps[0].args[0].replace("middle", "top")
    wrong = right.model_copy(
        update={"steps": (Step(op="open", args=(wrong_unit,), text="open the top drawer"),)}
    )
    assert report.path is not None
    with DemoFile(report.path) as demos:
        demo = demos["demo_0"]
        good = StateSegmenter().segment(demo, scene, right)
        bad = StateSegmenter().segment(demo, scene, wrong)
    assert isinstance(good, Segmentation) and good.segments[0].confidence > 0.8
    assert not isinstance(bad, Segmentation)
    assert f"step 0 open({wrong_unit})" in bad.reasons[0]
    assert f"opened({wrong_unit})" in bad.reasons[0]


@pytest.mark.libero
@pytest.mark.slow
def test_generate_records_camera_images(imaged_demo: Path) -> None:
    """Agentview and wrist images rendered without a GPU through OSMesa (see the fixture)."""
    out = imaged_demo
    with DemoFile(out) as demos:
        demo = demos["demo_0"]
        for name in ("agentview_rgb", "eye_in_hand_rgb"):
            frames = np.asarray(demo.dataset(f"obs/{name}"))
            assert frames.shape == (demo.T, 128, 128, 3)
            assert frames.std() > 10  # a picture, not a blank buffer
            assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1  # the arm moved


@pytest.mark.libero
@pytest.mark.slow
def test_close_swings_the_microwave_door_shut(libero_task: Callable[[str, str], Path]) -> None:
    """KITCHEN_SCENE6 starts with the microwave open (q ≈ -1.6 rad); the close option pushes the
    door round its hinge until LIBERO's Close holds, and leaves the gripper clear."""
    from aas_plan.options.generate import init_states
    from aas_plan.options.policies import POLICIES
    from aas_plan.options.world import World
    from aas_plan.sim.libero_env import recording_env

    bddl = libero_task("libero_10", "KITCHEN_SCENE6")
    scene, _ = _scene_plan(bddl)
    states = init_states(bddl)
    assert states is not None
    env, _ = recording_env(bddl, 0)
    try:
        env.set_init_state(states[0])
        for _ in range(10):
            env.step(np.zeros(7))
        world = World(env.sim.model._model, env.sim.data._data, scene)
        joint = world.joint("microwave_1")
        assert world.joint_q(joint) < -1.3 and not world.holds(("closed", "microwave_1"))
        frames = 0
        for action in POLICIES["close"](world, "microwave_1"):
            env.step(action)
            frames += 1
        assert world.holds(("closed", "microwave_1")) and world.arm_clear()
        assert frames <= LIBERO_SCHEMA.operator("close").duration.max_frames
    finally:
        env.close()


@pytest.mark.libero
@pytest.mark.slow
def test_open_pulls_the_microwave_door_by_its_handle_then_pushes_it(
    libero_task: Callable[[str, str], Path], tmp_path: Path
) -> None:
    """KITCHEN_SCENE7 (libero_90): the closed microwave opens past LIBERO's threshold (q < -1.3
    rad) and stays open once the gripper has let go, judged by LIBERO's own success check."""
    from aas_plan.options.generate import generate

    report = generate(
        libero_task("libero_90", "KITCHEN_SCENE7_open_the_microwave"), 1, tmp_path / "mw.hdf5", seed=2
    )
    assert report.successes == 1, report.failures


@pytest.mark.libero
@pytest.mark.slow
def test_a_drawer_whose_handle_no_hand_can_take_is_dragged_open(
    libero_task: Callable[[str, str], Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """KITCHEN_SCENE1's bottom drawer: its handle is 4.6 cm above the table and 1.6 cm off the
    front, so no head-on hand the probe tries clears the table and no finger fits behind the bar
    (`_handle_frame` finds none). The closed fingers press on the bar from the front and friction
    pulls it past LIBERO's Open threshold, judged by LIBERO's own success check."""
    from aas_plan.options import articulated
    from aas_plan.options.generate import generate

    dragged: list[int] = []
    drag = articulated._drag

    def counted(*args: Any) -> Any:
        dragged.append(1)
        return drag(*args)

    monkeypatch.setattr(articulated, "_drag", counted)
    task = libero_task("libero_90", "KITCHEN_SCENE1_open_the_bottom_drawer")
    report = generate(task, 1, tmp_path / "d.hdf5")
    assert dragged, "a head-on grasp was admitted after all"
    assert report.successes == 1, report.failures


def test_a_grasp_leaves_the_wrist_room_for_the_turn_to_come() -> None:
    """With the last joint at 2.13 rad of its ±2.9, the pinch at yaw 0 needs no turn; a door
    that will then turn the hand by −1.55 rad (the wrist joint up by as much) needs the pinch
    taken the other way round (yaw π: the joint goes to −1.01, then to 0.54)."""
    from types import SimpleNamespace

    from aas_plan.options.control import nearest_yaw

    wrist = SimpleNamespace(qpos=np.array([2.13]))
    arm: Any = SimpleNamespace(wrist_qpos=0, wrist_range=(-2.9, 2.9), data=wrist)
    assert nearest_yaw(0.0, 0.0, arm) == 0.0
    assert nearest_yaw(0.0, 0.0, arm, then=-1.55) == pytest.approx(np.pi)


def _table(obstacles: list[tuple[float, float, float, float, float]]) -> HeightMap:
    """A 60 × 60 cm table top at 0 with boxes (x0, y0, x1, y1, height) on it, 1 cm cells."""
    xs = np.arange(-0.3, 0.3001, 0.01)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    height = np.zeros_like(gx)
    for x0, y0, x1, y1, top in obstacles:
        height[(gx >= x0) & (gx <= x1) & (gy >= y0) & (gy <= y1)] = top
    return HeightMap(xs, xs, height, np.zeros_like(gx, dtype=bool))


def test_push_goes_straight_over_a_clear_table() -> None:
    aims = np.array([[0.0, 0.15], [0.0, 0.2]])
    way = plan_push(_table([]), np.array([0.0, -0.15]), 0.07, 0.0, aims, base=np.array([-0.5, 0.0]))
    assert len(way) == 1 and np.allclose(way[0], aims[0])  # the nearer aim, no detour


def test_push_goes_round_a_box_in_the_way() -> None:
    """A 2 cm box (something the plate would shove) straddles the straight line: the path
    detours, and every point of it keeps the plate's disc off the box."""
    box = (-0.04, -0.03, 0.04, 0.03, 0.02)
    start, aim = np.array([0.0, -0.18]), np.array([[0.0, 0.18]])
    way = plan_push(_table([box]), start, 0.07, 0.0, aims=aim, base=np.array([-0.5, 0.0]))
    assert len(way) == 2 and np.allclose(way[-1], aim[0])
    points = np.concatenate([np.linspace(a, b, 50) for a, b in zip([start, *way[:-1]], way, strict=True)])
    gap = np.maximum(np.abs(points) - np.array([0.04, 0.03]), 0.0)  # to the box's nearest point
    assert np.linalg.norm(gap, axis=1).min() >= 0.07


def test_push_keeps_within_the_arms_reach() -> None:
    """The same box, with the arm's base on the left: the detour goes round the near side."""
    box = (-0.04, -0.03, 0.04, 0.03, 0.02)
    start, aim = np.array([0.0, -0.18]), np.array([[0.0, 0.18]])
    way = plan_push(_table([box]), start, 0.07, 0.0, aims=aim, base=np.array([-0.6, 0.0]), reach=0.6)
    assert way[0][0] < 0.0


@pytest.mark.libero
@pytest.mark.slow
def test_a_place_checks_the_spot_again_with_the_object_as_it_hangs(
    libero_task: Callable[[str, str], Path], tmp_path: Path
) -> None:
    """From init state 0 the cream cheese tilts in the fingers on its way to the basket; the spot
    chosen for it as it was (beside the butter) put its lower edge on the far wall, and it went
    over (this failed before). Judged by LIBERO's own success check."""
    from aas_plan.options.generate import generate

    task = libero_task("libero_10", "LIVING_ROOM_SCENE2_put_both_the_cream_cheese_box_and_the_butter")
    report = generate(task, 1, tmp_path / "basket.hdf5", seed=0)
    assert report.successes == 1, report.failures


@pytest.mark.libero
@pytest.mark.slow
def test_push_slides_the_plate_to_the_front_of_the_stove(
    libero_task: Callable[[str, str], Path], tmp_path: Path
) -> None:
    """The plate (no pinch fits it) is pushed, past the cream cheese in its way, until LIBERO's
    own success check passes; the demo is one push segment that verifies."""
    from aas_plan.options.generate import generate

    task = libero_task("libero_goal", "push_the_plate_to_the_front_of_the_stove")
    report = generate(task, 1, tmp_path / "push.hdf5", seed=3)
    assert report.successes == 1, report.failures
    assert report.path is not None
    scene, _ = _scene_plan(task)
    with DemoFile(report.path) as demos:
        demo = demos["demo_0"]
        truth = Segmentation.from_data(demo.attrs["segmentation"])
        assert [s.op for s in truth.segments] == ["push"]
        checked = verify(demo, truth, scene)
        assert all(c.passed for c in checked.segments[0].post) and all(g.passed for g in checked.goal)


def test_written_files_get_the_usual_permissions(tmp_path: Path) -> None:
    """Atomic writes go through a 0o600 temp file; the file left behind has the mode a plain
    write would give it (0o666 less the umask), so others can read generated data."""
    from aas_plan._files import default_mode, write_text_atomic
    from aas_plan.sim import DemoRecord, write_demo_file

    text = write_text_atomic(tmp_path / "a.json", "{}")
    demo = write_demo_file(
        tmp_path / "d.hdf5",
        [DemoRecord(states=np.zeros((2, 3)), actions=np.zeros((2, 7)), model_file="<mujoco/>")],
    )
    for path in (text, demo):
        assert path.stat().st_mode & 0o777 == default_mode()


@pytest.mark.libero
@pytest.mark.slow
@pytest.mark.parametrize("init", [5, 7])
def test_a_carry_near_full_stretch_comes_in_slowly(
    init: int, libero_task: Callable[[str, str], Path], tmp_path: Path
) -> None:
    """From LIBERO's init states 5 and 7 the plate lies near the arm's full stretch; a fast carry
    overshot it into a straight elbow that OSC could not pull back from, and the bowl was dropped
    off the plate (both failed before). Judged by LIBERO's own success check."""
    from aas_plan.options.generate import generate

    task = libero_task("libero_goal", "put_the_bowl_on_the_plate")
    report = generate(task, 1, tmp_path / "demo.hdf5", seed=init)
    assert report.successes == 1, report.failures


@pytest.mark.libero
@pytest.mark.slow
def test_a_book_goes_into_a_narrow_compartment_only_turned_to_it(
    libero_task: Callable[[str, str], Path],
) -> None:
    """The caddy's front compartment is 5.5 cm deep: the book, held by its top edge some 45° off
    it, fits only turned by the wrist. The best release poses turn it, and the rollout puts it in
    (LIBERO's own check; this failed before the placement sampled turns)."""
    from aas_plan.options import placing
    from aas_plan.options.generate import rollouts

    task = libero_task("libero_90", "STUDY_SCENE2_pick_up_the_book_and_place_it_in_the_front_compartment")
    target = "desk_caddy_1_front_contain_region"
    seen: dict[str, list[placing.Placement]] = {}

    def look(w: Any, frame: int) -> None:
        if "found" not in seen and w.holds(("grasped", "black_book_1")) and w.arm.pos[2] > 1.05:
            seen["found"] = placing.candidates(w, "black_book_1", target)

    roll = next(rollouts(task, 1, disturb=look))
    found = seen["found"]
    assert found, "no spot of the compartment holds the book"
    assert all(abs(p.turn) > 0.2 for p in found[:5])  # the best ones turn the book to the compartment
    assert roll.success, roll.reason


@pytest.mark.libero
@pytest.mark.slow
def test_a_pan_goes_onto_the_shelf_held_by_its_handle(libero_task: Callable[[str, str], Path]) -> None:
    """The two-layer shelf's layer is 13.5 cm high and opens sideways: the pan fits only with its
    handle out of the front, the hand outside on the handle. The handle stands off the table, so
    its pinch is seated up onto it (the height map alone put the fingers under it, and the pick
    took the rim instead); the pan comes in from the side high enough for its sag, where the arm
    is not at full stretch. LIBERO's own check; this failed on every init state before."""
    from aas_plan.options.generate import rollouts

    task = libero_task("libero_90", "KITCHEN_SCENE9_put_the_frying_pan_on_the_cabinet_shelf")
    pan = "chefmate_8_frypan_1"
    held: list[float] = []

    def look(w: Any, frame: int) -> None:
        if not held and w.holds(("grasped", pan)):
            held.append(float(np.linalg.norm(w.arm.pos[:2] - w.data.xpos[w.body(pan)][:2])))

    roll = next(rollouts(task, 1, seed=1, disturb=look))
    assert held and held[0] > 0.15  # on the handle, well out from the pan's centre (its bowl: 10 cm)
    assert roll.success, roll.reason


@pytest.mark.libero
@pytest.mark.slow
def test_a_book_goes_into_the_shelf_standing_held_level(libero_task: Callable[[str, str], Path]) -> None:
    """A standing book 12.3 cm tall goes into a shelf's layer 13.5 cm high: held from above it
    would go in only part way (the hand outside) and tip over. So the pick takes it level from
    the side along its own axis, the carry turns it in joint space (asked at once, OSC ran the
    wrist into its limit), and it comes in along the shelf's one open side, trimmed for OSC's
    sag, the hand trailing it under the roof. LIBERO's own check; this failed on every init
    state before."""
    from aas_plan.options.generate import rollouts
    from aas_plan.options.placing import is_level

    task = libero_task("libero_90", "STUDY_SCENE4_pick_up_the_book_on_the_right_and_place_it_on_the_cabinet")
    book = "yellow_book_1"
    level: list[bool] = []

    def look(w: Any, frame: int) -> None:
        if not level and w.holds(("grasped", book)):
            level.append(is_level(w.arm.mat))

    roll = next(rollouts(task, 1, seed=2, disturb=look))
    assert level == [True]  # held by a level hand
    assert roll.success, roll.reason
