"""Stage I on real LIBERO tasks: every task planned and validated, hand-checked plans, NoPlan reasons."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from aas_plan import (
    BDDLWarning,
    NoPlan,
    Plan,
    PlannerError,
    Scene,
    load_bddl,
    parse_bddl,
    plan,
    to_pddl,
    to_up,
)
from aas_plan.domain import scene_problem
from aas_plan.planning.validation import check_plan
from aas_plan.schema.libero_domain import LIBERO_DOMAIN

ROOT = Path(__file__).resolve().parents[1]


def _load(path: Path) -> Scene:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        return load_bddl(path)


def _plan(path: Path, planner: str = "pyperplan") -> Plan:
    result = plan(_load(path), planner=planner)
    assert isinstance(result, Plan), result
    assert result.valid, result.validation
    return result


def _steps(result: Plan) -> list[str]:
    return [str(s) for s in result.steps]


@pytest.mark.slow
@pytest.mark.libero
def test_every_shipped_task_has_a_valid_plan(classical_plans: dict[Path, Plan | NoPlan]) -> None:
    no_plan, invalid, empty = [], [], []
    for path, result in classical_plans.items():
        if isinstance(result, NoPlan):
            no_plan.append(f"{path.parent.name}/{path.name}: {result.reason} {result.blocked}")
        elif not result.valid:
            invalid.append(f"{path.name}: {result.validation.reason}")
        elif not result.steps:  # only right when the goal already holds in the initial state
            problem = scene_problem(_load(path))
            assert set(problem.goal) <= problem.init, path
            empty.append(path)
        else:
            assert all(s.text for s in result.steps)
    assert len(classical_plans) == 724
    assert not invalid, invalid
    assert not no_plan, no_plan
    assert len(empty) < 5, empty


@pytest.mark.slow
@pytest.mark.libero
def test_standard_suites_plan_lengths(
    standard_tasks: list[Path], classical_plans: dict[Path, Plan | NoPlan]
) -> None:
    lengths: dict[str, list[int]] = {}
    for path in standard_tasks:
        result = classical_plans[path]
        assert isinstance(result, Plan)
        lengths.setdefault(path.parent.name, []).append(len(result))
    assert min(min(v) for v in lengths.values()) >= 1
    mean_long = sum(lengths["libero_10"]) / len(lengths["libero_10"])
    assert 3.0 <= mean_long <= 4.0  # the paper reports 3.46 atomic segments per LIBERO-Long demo
    assert all(n == 2 for n in lengths["libero_object"])  # pick X, place it in the basket


# (suite, file part, expected steps) — each checked by hand against the BDDL's init and goal.
EXPECTED = [
    (
        "libero_10",
        "KITCHEN_SCENE4_put_the_black_bowl_in_the_bottom_drawer",  # the drawer starts open
        [
            "pick(akita_black_bowl_1, kitchen_table_akita_black_bowl_init_region)",
            "place_in(akita_black_bowl_1, white_cabinet_1_bottom_region)",
            "close(white_cabinet_1_bottom_region)",
        ],
    ),
    (
        "libero_goal",
        "open_the_top_drawer_and_put_the_bowl_inside",  # the drawer starts closed
        [
            "open(wooden_cabinet_1_top_region)",
            "pick(akita_black_bowl_1, main_table_akita_black_bowl_region)",
            "place_in(akita_black_bowl_1, wooden_cabinet_1_top_region)",
        ],
    ),
    (
        "libero_10",
        "KITCHEN_SCENE6_put_the_yellow_and_white_mug_in_the_microwave",  # microwave open
        [
            "pick(white_yellow_mug_1, kitchen_table_white_yellow_mug_init_region)",
            "place_in(white_yellow_mug_1, microwave_1_heating_region)",
            "close(microwave_1)",
        ],
    ),
    ("libero_goal", "turn_on_the_stove", ["turn_on(flat_stove_1)"]),
    (
        "libero_goal",
        "push_the_plate_to_the_front_of_the_stove",  # a plate slides: no pinch fits it
        ["push(plate_1, main_table_plate_region, main_table_stove_front_region)"],
    ),
    ("libero_goal", "open_the_middle_drawer", ["open(wooden_cabinet_1_middle_region)"]),
    (
        "libero_goal",
        "put_the_cream_cheese_in_the_bowl",
        [
            "pick(cream_cheese_1, main_table_cream_cheese_region)",
            "place_on(cream_cheese_1, akita_black_bowl_1)",
        ],
    ),
    (
        "libero_goal",
        "put_the_wine_bottle_on_the_rack",
        [
            "pick(wine_bottle_1, main_table_wine_bottle_region)",
            "place_on(wine_bottle_1, wine_rack_1_top_region)",
        ],
    ),
    (
        "libero_10",
        "STUDY_SCENE1_pick_up_the_book_and_place_it_in_the_back",
        [
            "pick(black_book_1, study_table_black_book_init_region)",
            "place_in(black_book_1, desk_caddy_1_back_contain_region)",
        ],
    ),
    (
        "libero_90",
        "KITCHEN_SCENE10_close_the_top_drawer_of_the_cabinet_and_put_the_black_bowl_on_top",
        [
            "close(wooden_cabinet_1_top_region)",  # the bowl goes on top of the closed cabinet
            "pick(akita_black_bowl_1, kitchen_table_akita_black_bowl_init_region)",
            "place_on(akita_black_bowl_1, wooden_cabinet_1_top_side)",
        ],
    ),
    (
        "libero_90",
        "KITCHEN_SCENE4_close_the_bottom_drawer_of_the_cabinet_and_open_the_top",
        ["close(white_cabinet_1_bottom_region)", "open(white_cabinet_1_top_region)"],
    ),
    (
        "libero_90",
        "LIVING_ROOM_SCENE4_stack_the_left_bowl_on_the_right_bowl",  # bowl 2 goes in first
        [
            "pick(akita_black_bowl_2, living_room_table_akita_black_bowl_right_init_region)",
            "place_in(akita_black_bowl_2, wooden_tray_1_contain_region)",
            "pick(akita_black_bowl_1, living_room_table_akita_black_bowl_left_init_region)",
            "place_on(akita_black_bowl_1, akita_black_bowl_2)",
        ],
    ),
    (
        "libero_90",
        "KITCHEN_SCENE10_put_the_butter_at_the_back_in_the_top_drawer",
        [
            "pick(butter_2, kitchen_table_butter_back_init_region)",
            "place_in(butter_2, wooden_cabinet_1_top_region)",
            "close(wooden_cabinet_1_top_region)",
        ],
    ),
]


@pytest.mark.libero
@pytest.mark.parametrize(("suite", "part", "expected"), EXPECTED, ids=[p for _, p, _ in EXPECTED])
def test_hand_checked_plans(
    suite: str, part: str, expected: list[str], libero_task: Callable[[str, str], Path]
) -> None:
    assert _steps(_plan(libero_task(suite, part))) == expected


@pytest.mark.libero
def test_unordered_goals_two_orders_one_answer(libero_task: Callable[[str, str], Path]) -> None:
    """Both moka pots and both mugs: the steps pair up, whatever order the goal lists."""
    result = _plan(libero_task("libero_10", "KITCHEN_SCENE8_put_both_moka_pots"))
    ops = [s.op for s in result.steps]
    assert ops == ["pick", "place_on", "pick", "place_on"]
    assert {s.args[0] for s in result.steps} == {"moka_pot_1", "moka_pot_2"}
    assert result.steps[0].args[0] == result.steps[1].args[0]


def test_goal_order_does_not_matter() -> None:
    """LIBERO writes (And (Close drawer) (In bowl drawer)): the bowl still goes in first."""
    text = (ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl").read_text()
    assert "(And (Close wooden_cabinet_1_bottom_region) (In akita_black_bowl_1" in text
    swapped = text.replace(
        "(And (Close wooden_cabinet_1_bottom_region) (In akita_black_bowl_1 wooden_cabinet_1_bottom_region))",
        "(And (In akita_black_bowl_1 wooden_cabinet_1_bottom_region) (Close wooden_cabinet_1_bottom_region))",
    )
    expected = [
        "open(wooden_cabinet_1_bottom_region)",
        "pick(akita_black_bowl_1, kitchen_table_akita_black_bowl_init_region)",
        "place_in(akita_black_bowl_1, wooden_cabinet_1_bottom_region)",
        "close(wooden_cabinet_1_bottom_region)",
    ]
    for variant in (text, swapped):
        result = plan(parse_bddl(variant))
        assert isinstance(result, Plan) and _steps(result) == expected
    assert [s.text for s in result.steps] == [
        "open the bottom drawer of the cabinet",
        "pick up the black bowl",
        "put the black bowl in the bottom drawer of the cabinet",
        "close the bottom drawer of the cabinet",
    ]


def _bundled(name: str, old: str = "", new: str = "") -> Scene:
    text = (ROOT / "bddl" / name).read_text()
    assert old in text
    return parse_bddl(text.replace(old, new))


def test_no_plan_names_the_blocked_goal() -> None:
    result = plan(_bundled("kitchen_moka_pot_on_stove.bddl", "(Turnon flat_stove_1)", "(Turnon moka_pot_1)"))
    assert isinstance(result, NoPlan) and not result
    assert result.reason == "goal out of reach"
    assert result.blocked == (
        "(turnon moka_pot_1): turn_on needs switchable(moka_pot_1), false in this scene "
        "(switchable: ?u turns on and off (a stove))",
    )

    result = plan(
        _bundled(
            "tabletop_bowl_on_plate.bddl",
            "(On akita_black_bowl_1 plate_1)",
            "(In akita_black_bowl_1 plate_1)",
        )
    )
    assert isinstance(result, NoPlan)
    assert result.blocked == (
        "(in akita_black_bowl_1 plate_1): place_in takes a region as ?c, and plate_1 is a movable",
    )

    result = plan(
        _bundled("tabletop_bowl_on_plate.bddl", "(On akita_black_bowl_1 main_table_bowl_region)\n", "")
    )
    assert isinstance(result, NoPlan)
    assert result.blocked == (
        "(on akita_black_bowl_1 plate_1): place_on needs grasped(akita_black_bowl_1), out of reach: "
        "pick needs at(akita_black_bowl_1, ?l) for some ?l, and none is reachable; "
        "push takes a region as ?t, and plate_1 is a movable",
    )

    result = plan(
        _bundled(
            "kitchen_bowl_in_drawer.bddl",
            "(Close wooden_cabinet_1_bottom_region)",
            "(Close wooden_cabinet_1_top_side)",
        )
    )
    assert isinstance(result, NoPlan)
    assert result.blocked == (
        "(close wooden_cabinet_1_top_side): close needs openable(wooden_cabinet_1_top_side), false in "
        "this scene (openable: ?u opens and closes (a drawer, a microwave))",
    )


def test_no_plan_when_the_search_space_is_exhausted() -> None:
    """Each bowl on the other: every goal atom is possible alone, together they are not."""
    scene = _bundled(
        "tabletop_bowl_on_plate.bddl",
        "(And (On akita_black_bowl_1 plate_1))",
        "(And (On akita_black_bowl_1 plate_1) (On plate_1 akita_black_bowl_1))",
    )
    result = plan(scene)
    assert isinstance(result, NoPlan) and result.blocked == ()
    assert "search space exhausted" in result.reason


def test_time_limit_gives_no_plan(monkeypatch: pytest.MonkeyPatch) -> None:
    from aas_plan.planning import planners
    from aas_plan.planning.memo import Memo

    monkeypatch.setattr(planners, "_SOLVED", Memo(8))  # not answered from an earlier search
    result = plan(_bundled("kitchen_bowl_in_drawer.bddl"), time_limit=0.0)
    assert isinstance(result, NoPlan) and result.reason == "no plan found within 0 s"
    assert not planners._SOLVED  # and a search cut short is not kept
    assert plan(_bundled("kitchen_bowl_in_drawer.bddl"))


def test_a_problem_planned_again_is_not_searched_again(monkeypatch: pytest.MonkeyPatch) -> None:
    from aas_plan.planning import planners
    from aas_plan.planning.memo import Memo

    monkeypatch.setattr(planners, "_SOLVED", Memo(8))
    searched: list[str] = []
    search = planners.search_pyperplan

    def counted(domain: str, problem: str, deadline: float) -> Any:
        searched.append(problem)
        return search(domain, problem, deadline)

    monkeypatch.setattr(planners, "search_pyperplan", counted)
    first = plan(_bundled("kitchen_bowl_in_drawer.bddl"))
    renamed = _bundled("kitchen_bowl_in_drawer.bddl", "(problem ", "(problem renamed_")
    again = plan(renamed)
    assert len(searched) == 1 and again.steps == first.steps and again.valid
    other = plan(_bundled("tabletop_bowl_on_plate.bddl"))
    assert len(searched) == 2 and other.steps != first.steps


def test_goal_already_true_gives_an_empty_plan() -> None:
    scene = _bundled(
        "tabletop_bowl_on_plate.bddl",
        "(And (On akita_black_bowl_1 plate_1))",
        "(And (On akita_black_bowl_1 main_table_bowl_region))",
    )
    result = plan(scene)
    assert isinstance(result, Plan) and result.steps == () and result.valid


def test_unknown_planner_is_an_error() -> None:
    scene = _bundled("tabletop_bowl_on_plate.bddl")
    with pytest.raises(PlannerError, match="unknown planner"):
        plan(scene, planner="astar")
    with pytest.raises(PlannerError, match="not installed"):
        plan(scene, planner="up:no-such-engine")


def test_validator_rejects_a_broken_plan() -> None:
    scene = _bundled("kitchen_bowl_in_drawer.bddl")
    result = plan(scene)
    assert isinstance(result, Plan)
    ground = [(s.op, *s.ground) for s in result.steps]
    assert check_plan(to_up(scene), ground).valid
    verdict = check_plan(to_up(scene), ground[1:])  # skip opening the drawer
    assert not verdict.valid and verdict.reason


def test_a_plan_checked_again_is_not_simulated_again(monkeypatch: pytest.MonkeyPatch) -> None:
    from aas_plan.planning import validation
    from aas_plan.planning.memo import Memo

    monkeypatch.setattr(validation, "_CHECKED", Memo(8))
    simulated: list[list[tuple[str, ...]]] = []
    check = validation.check_plan

    def counted(up: Any, ground: list[tuple[str, ...]]) -> Any:
        simulated.append(ground)
        return check(up, ground)

    monkeypatch.setattr(validation, "check_plan", counted)
    scene = _bundled("kitchen_bowl_in_drawer.bddl")
    optimal, htn = plan(scene), plan(scene, planner="htn")
    assert htn.steps == optimal.steps and htn.valid and len(simulated) == 1
    ground = [(s.op, *s.ground) for s in optimal.steps]
    problem = scene_problem(scene)
    broken = validation.check_problem_plan(LIBERO_DOMAIN.schema, problem, ground[1:])  # no drawer opened
    assert not broken.valid and len(simulated) == 2  # another plan is checked


@pytest.mark.libero
def test_up_engines_agree_with_pyperplan(standard_tasks: list[Path]) -> None:
    from unified_planning.shortcuts import get_environment

    if "fast-downward-opt" not in get_environment().factory.engines:
        pytest.fail("the planners extra (up-fast-downward) is installed by `make test`")
    for path in standard_tasks[::13]:
        ours = _plan(path)
        theirs = _plan(path, planner="up:fast-downward-opt")
        assert len(theirs) == len(ours), path.name
        assert theirs.planner == "up:fast-downward-opt"


def _same_problem_as_up_reads_it(scene: Scene) -> None:
    from unified_planning.io import PDDLReader

    ours = to_up(scene)
    theirs = PDDLReader().parse_problem_string(*to_pddl(scene))
    assert {str(o) for o in theirs.all_objects} == {str(o) for o in ours.all_objects}
    assert [str(f) for f in theirs.fluents] == [str(f) for f in ours.fluents]
    assert [str(a) for a in theirs.actions] == [str(a) for a in ours.actions]
    assert {str(k): str(v) for k, v in theirs.explicit_initial_values.items()} == {
        str(k): str(v) for k, v in ours.explicit_initial_values.items()
    }
    assert [str(g) for g in theirs.goals] == [str(g) for g in ours.goals]
    assert theirs == ours


def test_pddl_text_reads_back_in_up_as_the_same_problem() -> None:
    for path in sorted((ROOT / "bddl").glob("*.bddl")):
        _same_problem_as_up_reads_it(load_bddl(path))


@pytest.mark.libero
def test_up_problem_equals_pddl_reader_on_libero_tasks(standard_tasks: list[Path]) -> None:
    for path in standard_tasks[::5]:
        _same_problem_as_up_reads_it(_load(path))
