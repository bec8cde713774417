"""The scene model: immutable, equal by content, JSON in LIBERO's shapes, validated in code too."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import pytest
from pydantic import ValidationError

from aas_plan import Scene, load_bddl, parse_bddl
from aas_plan.bddl import And, Atom, Not, Or, Region

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl"


@pytest.fixture(scope="module")
def scene() -> Scene:
    return load_bddl(TASK)


def test_names_and_predicates_are_canonical_lowercase(scene: Scene) -> None:
    text = TASK.read_text()
    assert "LIBERO_Kitchen" in text and "(On " in text and "(:language Open" in text
    assert scene.problem == "libero_kitchen_tabletop_manipulation"
    assert [a.predicate for a in scene.init] == ["on", "on"]
    assert scene.language.startswith("open the bottom drawer")
    assert scene.goal_atoms()[1] == Atom(
        predicate="in", args=("akita_black_bowl_1", "wooden_cabinet_1_bottom_region")
    )


def test_regions_are_keyed_target_underscore_name(scene: Scene) -> None:
    region = scene.regions["wooden_cabinet_1_bottom_region"]
    assert (region.target, region.name, region.ranges) == ("wooden_cabinet_1", "bottom_region", ())
    table = scene.regions["kitchen_table_akita_black_bowl_init_region"]
    assert table.ranges == ((0.0, -0.1, 0.05, -0.05),)
    assert scene.kind_of("wooden_cabinet_1_bottom_region") == "region"
    assert scene.kind_of("wooden_cabinet_1") == "fixture"
    assert scene.kind_of("akita_black_bowl_1") == "object"
    assert scene.kind_of("nothing") is None


def test_scene_is_immutable_and_hashable(scene: Scene) -> None:
    with pytest.raises(ValidationError):
        scene.problem = "other"  # type: ignore[misc]
    with pytest.raises(TypeError):
        scene.objects["x"] = "y"  # type: ignore[index]
    assert hash(scene) == hash(load_bddl(TASK))
    assert pickle.loads(pickle.dumps(scene)) == scene


def test_equality_ignores_spans_and_source(scene: Scene) -> None:
    moved = parse_bddl("\n\n" + TASK.read_text(), "elsewhere.bddl")
    assert moved == scene
    assert moved.init[0].span is not None and scene.init[0].span is not None
    assert moved.init[0].span.line == scene.init[0].span.line + 2
    assert moved.source == "elsewhere.bddl"
    declared = moved.span_of("akita_black_bowl_1")
    assert declared is not None and scene.span_of("akita_black_bowl_1") is not None
    assert declared.line == scene.span_of("akita_black_bowl_1").line + 2  # type: ignore[union-attr]
    assert moved.span_of("nothing") is None


def test_json_has_the_documented_shape(scene: Scene) -> None:
    data = json.loads(scene.model_dump_json())
    assert data["fixtures"] == {"kitchen_table": "kitchen_table", "wooden_cabinet_1": "wooden_cabinet"}
    assert data["objects"]["akita_black_bowl_1"] == "akita_black_bowl"
    assert data["regions"]["wooden_cabinet_1_bottom_region"]["target"] == "wooden_cabinet_1"
    assert ["open", "wooden_cabinet_1_bottom_region"] not in data["init"]
    assert data["goal"][0] == "and"
    assert ["close", "wooden_cabinet_1_bottom_region"] in data["goal"]
    assert "span" not in json.dumps(data)
    assert Scene.model_validate_json(scene.model_dump_json()) == scene


def test_formulas_read_from_nested_lists() -> None:
    goal = And.model_validate(["and", ["on", "a", "b"], ["not", ["or", ["up", "a"], ["up", "b"]]]])
    assert isinstance(goal.children[1], Not) and isinstance(goal.children[1].child, Or)
    assert goal.model_dump() == ["and", ["on", "a", "b"], ["not", ["or", ["up", "a"], ["up", "b"]]]]


def _scene(**changes: object) -> Scene:
    fields: dict[str, object] = {
        "problem": "libero_tabletop_manipulation",
        "fixtures": {"main_table": "table"},
        "objects": {"plate_1": "plate", "bowl_1": "akita_black_bowl"},
        "regions": {
            "main_table_plate_region": Region(
                name="plate_region", target="main_table", ranges=((0, 0, 0.1, 0.1),)
            ),
        },
        "init": [["on", "plate_1", "main_table_plate_region"]],
        "goal": ["and", ["on", "bowl_1", "plate_1"]],
    }
    fields.update(changes)
    return Scene.model_validate(fields)


def test_a_scene_built_in_code_is_checked_like_a_file() -> None:
    assert _scene().goal_atoms() == (Atom(predicate="on", args=("bowl_1", "plate_1")),)
    with pytest.raises(ValidationError, match="unknown name 'cup_1'"):
        _scene(goal=["on", "cup_1", "plate_1"])
    with pytest.raises(ValidationError, match="takes 2 arguments"):
        _scene(init=[["on", "plate_1"]])
    with pytest.raises(ValidationError, match="unknown predicate"):
        _scene(init=[["inside", "plate_1", "bowl_1"]])
    with pytest.raises(ValidationError, match="keyed by its full name"):
        _scene(regions={"plate_region": Region(name="plate_region", target="main_table")})
    with pytest.raises(ValidationError, match="not a valid name"):
        _scene(objects={"Bowl 1": "bowl"})
    with pytest.raises(ValidationError, match="may not contain"):
        _scene(language="put (it) here")


def test_goal_atoms_refuses_non_conjunctive_goals() -> None:
    with pytest.raises(ValueError, match="not a conjunction"):
        _scene(goal=["or", ["on", "bowl_1", "plate_1"], ["up", "bowl_1"]]).goal_atoms()
