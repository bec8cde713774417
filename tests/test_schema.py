"""The schema Σ: one source of truth, validated, exported, and the checked-in domain in sync."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from aas_plan.domain import domain_text
from aas_plan.schema import LIBERO_SCHEMA, Duration, Lit, Operator, Param, Predicate, Schema

ROOT = Path(__file__).resolve().parents[1]


def test_checked_in_domain_is_generated_from_the_schema() -> None:
    assert (ROOT / "domains" / "libero.pddl").read_text() == domain_text(LIBERO_SCHEMA), (
        "domains/libero.pddl drifted from the schema: run `aas-plan domain -o domains/libero.pddl`"
    )


def test_default_schema_has_the_eight_options() -> None:
    names = [op.name for op in LIBERO_SCHEMA.operators]
    assert names == ["pick", "place_on", "place_in", "push", "open", "close", "turn_on", "turn_off"]
    place_in = LIBERO_SCHEMA.operator("place_in")
    assert place_in.signature() == "place_in(?o: movable, ?c: region)"
    assert {str(x) for x in place_in.pre} >= {"grasped(?o)", "accessible(?c)"}
    assert {str(x) for x in place_in.add} >= {"in(?o, ?c)"}
    assert [str(x) for x in place_in.delete] == ["grasped(?o)"]
    assert (place_in.duration.min_frames, place_in.duration.max_frames) == (30, 120)


def test_one_hand_and_stacking_preconditions() -> None:
    pre = {op.name: {str(x) for x in op.pre} for op in LIBERO_SCHEMA.operators}
    for name in ("pick", "push", "open", "close", "turn_on", "turn_off"):
        assert "hand_empty()" in pre[name], name
    assert {"grasped(?o)"} <= pre["place_on"] and {"grasped(?o)"} <= pre["place_in"]
    assert "clear(?o)" in pre["pick"] and "clear(?o)" in pre["push"]


def test_push_slides_a_flat_thing_between_zones_of_the_table() -> None:
    push = LIBERO_SCHEMA.operator("push")
    assert push.signature() == "push(?o: movable, ?f: region, ?t: region)"
    assert {str(x) for x in push.pre} >= {"slides(?o)", "zone(?f)", "zone(?t)", "at(?o, ?f)"}
    assert {str(x) for x in push.add} >= {"on(?o, ?t)", "at(?o, ?t)"}
    assert "grasped(?o)" not in {str(x) for x in push.add}  # it ends, as it starts, empty-handed


def test_json_schema_fixes_operators_and_arity() -> None:
    schema = LIBERO_SCHEMA.json_schema()
    by_op = {v["properties"]["op"]["const"]: v for v in schema["oneOf"]}
    assert set(by_op) == {op.name for op in LIBERO_SCHEMA.operators}
    assert by_op["open"]["properties"]["args"]["maxItems"] == 1  # the door's container is implied
    assert by_op["place_in"]["properties"]["args"]["minItems"] == 2
    assert by_op["place_in"]["x-duration-frames"] == [30, 120]


def _op(**changes: object) -> Operator:
    fields: dict[str, object] = {
        "name": "poke",
        "params": (Param(name="?x", type="thing"),),
        "pre": (Lit(predicate="p", args=("?x",)),),
        "add": (Lit(predicate="q", args=("?x",)),),
        "duration": Duration(min_frames=1, max_frames=5),
        "template": "poke the {x}",
    }
    fields.update(changes)
    return Operator.model_validate(fields)


def _schema(op: Operator) -> Schema:
    preds = (
        Predicate(name="p", params=(Param(name="?x", type="thing"),)),
        Predicate(name="q", params=(Param(name="?x", type="thing"),)),
        Predicate(name="s", params=(Param(name="?x", type="thing"),), static=True),
    )
    return Schema(name="toy", types={"thing": None}, predicates=preds, operators=(op,))


def test_schema_refuses_inconsistent_operators() -> None:
    assert _schema(_op()).operator("poke").name == "poke"
    with pytest.raises(ValidationError, match="unknown predicate 'r'"):
        _schema(_op(pre=(Lit(predicate="r", args=("?x",)),)))
    with pytest.raises(ValidationError, match="needs 1 arguments"):
        _schema(_op(add=(Lit(predicate="q", args=("?x", "?x")),)))
    with pytest.raises(ValidationError, match="undeclared"):
        _schema(_op(add=(Lit(predicate="q", args=("?y",)),)))
    with pytest.raises(ValidationError, match="static predicate 's'"):
        _schema(_op(add=(Lit(predicate="s", args=("?x",)),)))
    with pytest.raises(ValidationError, match="unknown type"):
        _schema(_op(params=(Param(name="?x", type="gadget"),)))
    with pytest.raises(ValidationError, match="max_frames 2 < min_frames 5"):
        Duration(min_frames=5, max_frames=2)
    with pytest.raises(KeyError, match="unknown operator 'push'"):
        _schema(_op()).operator("push")
