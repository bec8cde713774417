"""The HTN decomposer and HDDL: the same atomic plans as classical planning, as task trees."""

from __future__ import annotations

import dataclasses
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import pytest

from aas_plan import BDDLWarning, NoPlan, Plan, Scene, TaskTree, decompose, load_bddl, parse_bddl, plan, to_up
from aas_plan.htn import LIBERO_HTN, Call, HTNDomain, to_hddl
from aas_plan.htn.hddl import hddl_domain_text
from aas_plan.planning.validation import check_plan
from aas_plan.schema.notation import lits, params

ROOT = Path(__file__).resolve().parents[1]


def _load(path: Path) -> Scene:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        return load_bddl(path)


def _tree(scene: Scene) -> TaskTree:
    tree = decompose(scene)
    assert isinstance(tree, TaskTree), tree
    assert tree.plan.valid, tree.plan.validation
    return tree


def _outline(tree: TaskTree) -> list[str]:
    return [f"{'  ' * d}{n} {n.method or ''}".rstrip() for d, n in tree.nodes()]


def test_checked_in_hddl_domain_is_generated() -> None:
    assert (ROOT / "domains" / "libero.hddl").read_text() == hddl_domain_text(LIBERO_HTN), (
        "domains/libero.hddl drifted: run `aas-plan domain --hddl -o domains/libero.hddl`"
    )


@pytest.mark.slow
@pytest.mark.libero
def test_htn_plans_match_optimal_classical_plans(classical_plans: dict[Path, Plan | NoPlan]) -> None:
    """On every shipped task: valid under UP's validator and as short as the optimal plan."""
    disagreements = []
    for path, classical in classical_plans.items():
        assert isinstance(classical, Plan), path
        htn = plan(_load(path), planner="htn")
        if not isinstance(htn, Plan) or not htn.valid:
            disagreements.append(f"{path.parent.name}/{path.name}: {htn}")
        elif len(htn) != len(classical):
            disagreements.append(
                f"{path.parent.name}/{path.name}: htn {len(htn)} vs optimal {len(classical)}"
            )
    assert not disagreements, disagreements


@pytest.mark.libero
def test_a_plate_is_pushed_not_picked(libero_task: Callable[[str, str], Path]) -> None:
    tree = _tree(_load(libero_task("libero_goal", "push_the_plate_to_the_front_of_the_stove")))
    assert _outline(tree) == [
        "put_on(plate_1, main_table_stove_front_region) put_on_by_pushing",
        "  push(plate_1, main_table_plate_region, main_table_stove_front_region)",
    ]


def test_tree_bowl_into_closed_drawer_then_close() -> None:
    """The goal lists Close before In: the decomposer still puts the bowl in first."""
    tree = _tree(load_bddl(ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl"))
    assert _outline(tree) == [
        "put_in(akita_black_bowl_1, wooden_cabinet_1_bottom_region) put_in_fetch_place",
        "  reach(wooden_cabinet_1_bottom_region) reach_through_door",
        "    open(wooden_cabinet_1_bottom_region, wooden_cabinet_1_bottom_region)",
        "  fetch(akita_black_bowl_1) fetch_by_picking",
        "    reach(kitchen_table_akita_black_bowl_init_region) reach_done",
        "    pick(akita_black_bowl_1, kitchen_table_akita_black_bowl_init_region)",
        "  place_in(akita_black_bowl_1, wooden_cabinet_1_bottom_region)",
        "make_closed(wooden_cabinet_1_bottom_region) close_it",
        "  close(wooden_cabinet_1_bottom_region, wooden_cabinet_1_bottom_region)",
    ]
    put_in, make_closed = tree.roots
    assert (put_in.first, put_in.stop, make_closed.first, make_closed.stop) == (0, 3, 3, 4)
    assert [str(n) for n in tree.covering(1)] == [
        "put_in(akita_black_bowl_1, wooden_cabinet_1_bottom_region)",
        "fetch(akita_black_bowl_1)",
    ]
    assert [str(s) for s in tree.plan.steps] == [
        "open(wooden_cabinet_1_bottom_region)",
        "pick(akita_black_bowl_1, kitchen_table_akita_black_bowl_init_region)",
        "place_in(akita_black_bowl_1, wooden_cabinet_1_bottom_region)",
        "close(wooden_cabinet_1_bottom_region)",
    ]
    assert "make_closed(wooden_cabinet_1_bottom_region) via close_it [step 4]" in tree.render()


@pytest.mark.libero
def test_tree_stacked_bowls_go_in_the_tray_first(libero_task: Callable[[str, str], Path]) -> None:
    tree = _tree(_load(libero_task("libero_90", "LIVING_ROOM_SCENE4_stack_the_left_bowl_on_the_right_bowl")))
    assert [f"{n} {n.method}" for n in tree.roots] == [
        "put_in(akita_black_bowl_2, wooden_tray_1_contain_region) put_in_fetch_place",
        "put_on(akita_black_bowl_1, akita_black_bowl_2) put_on_fetch_place",
    ]
    assert [(n.first, n.stop) for n in tree.roots] == [(0, 2), (2, 4)]


@pytest.mark.libero
def test_tree_microwave_goal_already_open(libero_task: Callable[[str, str], Path]) -> None:
    tree = _tree(
        _load(libero_task("libero_10", "KITCHEN_SCENE6_put_the_yellow_and_white_mug_in_the_microwave"))
    )
    assert _outline(tree)[:2] == [
        "put_in(white_yellow_mug_1, microwave_1_heating_region) put_in_fetch_place",
        "  reach(microwave_1_heating_region) reach_done",  # the microwave starts open
    ]
    assert str(tree.roots[1]) == "make_closed(microwave_1)"


def test_backtracks_when_a_method_fails() -> None:
    """The bowl starts in the closed drawer: reach_done fails, reach_through_door opens it."""
    text = (ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl").read_text()
    text = text.replace(
        "(On akita_black_bowl_1 kitchen_table_akita_black_bowl_init_region)",
        "(In akita_black_bowl_1 wooden_cabinet_1_bottom_region)",
    ).replace(
        "(And (Close wooden_cabinet_1_bottom_region) (In akita_black_bowl_1 wooden_cabinet_1_bottom_region))",
        "(And (On akita_black_bowl_1 wooden_cabinet_1_top_side))",
    )
    tree = _tree(parse_bddl(text))
    outline = _outline(tree)
    assert "    reach(wooden_cabinet_1_bottom_region) reach_through_door" in outline
    assert [s.op for s in tree.plan.steps] == ["open", "pick", "place_on"]


def test_no_decomposition_and_blocked_goals() -> None:
    text = (ROOT / "bddl" / "tabletop_bowl_on_plate.bddl").read_text()
    cyclic = text.replace(
        "(And (On akita_black_bowl_1 plate_1))",
        "(And (On akita_black_bowl_1 plate_1) (On plate_1 akita_black_bowl_1))",
    )
    result = decompose(parse_bddl(cyclic))
    assert isinstance(result, NoPlan) and "no decomposition" in result.reason
    blocked = text.replace("(And (On akita_black_bowl_1 plate_1))", "(And (Turnon plate_1))")
    result = decompose(parse_bddl(blocked))
    assert isinstance(result, NoPlan) and result.blocked


def test_htn_domain_is_checked() -> None:
    method = LIBERO_HTN.methods[0]

    def with_method(**changes: object) -> HTNDomain:
        return dataclasses.replace(LIBERO_HTN, methods=(method.model_copy(update=changes),))

    assert with_method().methods == (method,)
    with pytest.raises(ValueError, match="unknown subtask 'teleport'"):
        with_method(subtasks=(Call(name="teleport", args=("?o",)),))
    with pytest.raises(ValueError, match="bound by no precondition"):
        with_method(params=params("?o:movable", "?c:thing", "?z:thing"), pre=lits("in ?o ?c"))
    with pytest.raises(ValueError, match="unknown task"):
        with_method(task=Call(name="juggle", args=("?o",)))
    with pytest.raises(ValueError, match="names something unknown"):
        dataclasses.replace(LIBERO_HTN, achieves={"in": "teleport"})


def _up_reads_hddl(scene: Scene) -> object:
    from unified_planning.io import PDDLReader
    from unified_planning.model.htn import HierarchicalProblem

    problem = PDDLReader().parse_problem_string(*to_hddl(scene))
    assert isinstance(problem, HierarchicalProblem)
    assert {t.name for t in problem.tasks} == {t.name for t in LIBERO_HTN.tasks}
    assert {m.name for m in problem.methods} == {m.name for m in LIBERO_HTN.methods}
    return problem


def test_up_reads_the_hddl_of_the_bundled_tasks() -> None:
    for path in sorted((ROOT / "bddl").glob("*.bddl")):
        _up_reads_hddl(load_bddl(path))


@pytest.mark.slow
@pytest.mark.libero
def test_aries_solves_a_sample_of_libero_tasks_from_hddl(
    standard_tasks: list[Path], classical_plans: dict[Path, Plan | NoPlan]
) -> None:
    from unified_planning.shortcuts import OneshotPlanner, get_environment

    if "aries" not in get_environment().factory.engines:
        pytest.fail("the planners extra (up-aries) is installed by `make test`")
    for path in standard_tasks[::16]:
        scene = _load(path)
        hierarchical = _up_reads_hddl(scene)
        with OneshotPlanner(name="aries") as aries, tempfile.TemporaryFile("w+") as log:
            result = aries.solve(hierarchical, output_stream=log, timeout=60)
        assert result.plan is not None, (path.name, result.status)
        ground = [
            (a.action.name, *(str(p) for p in a.actual_parameters)) for a in result.plan.action_plan.actions
        ]
        assert check_plan(to_up(scene), ground).valid, path.name
        classical = classical_plans[path]
        assert isinstance(classical, Plan) and len(ground) >= len(classical)


def test_a_goal_the_decomposer_cannot_take_is_a_no_plan() -> None:
    text = (ROOT / "bddl" / "tabletop_bowl_on_plate.bddl").read_text()
    either = text.replace(
        "(And (On akita_black_bowl_1 plate_1))",
        "(Or (On akita_black_bowl_1 plate_1) (On plate_1 akita_black_bowl_1))",
    )
    for result in (decompose(parse_bddl(either)), plan(parse_bddl(either), planner="htn")):
        assert isinstance(result, NoPlan) and "not a conjunction" in result.reason
