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


def test_every_libero_predicate_has_one_reading_in_the_schema() -> None:
    """The registry: each BDDL predicate a goal may use reads as one schema predicate, and each
    predicate the simulator decides names one of the replay's tests."""
    from aas_plan.bddl import PREDICATE_ARITY
    from aas_plan.schema.model import Reading
    from aas_plan.sim.replay import TESTS

    reading = LIBERO_SCHEMA.from_libero()
    assert set(reading) == set(PREDICATE_ARITY)
    for word, name in reading.items():
        assert LIBERO_SCHEMA.predicate(name).arity == PREDICATE_ARITY[word]
    for pred in LIBERO_SCHEMA.predicates:
        if pred.reading is Reading.SIM:
            assert pred.sim in TESTS and TESTS[pred.sim] == pred.arity, pred.name
        assert pred.static == (pred.reading is Reading.STATIC)
    closed = {p.name for p in LIBERO_SCHEMA.predicates if p.closed_world}
    assert closed == {"closed", "turned_off"}
    assert LIBERO_SCHEMA.lets_go(LIBERO_SCHEMA.operator("place_in"))
    assert not LIBERO_SCHEMA.lets_go(LIBERO_SCHEMA.operator("pick"))


def test_the_registry_refuses_a_predicate_it_cannot_decide() -> None:
    from aas_plan.schema.model import Reading

    x = (Param(name="?x", type="thing"),)
    assert Predicate(name="p", params=x).reading is None  # planning only: the sim cannot decide it
    assert Predicate(name="p", params=x, sim="open").reading is Reading.SIM
    assert Predicate(name="p", params=x, static=True).reading is Reading.STATIC
    with pytest.raises(ValidationError, match="names none"):
        Predicate(name="p", params=x, reading=Reading.SIM)
    with pytest.raises(ValidationError, match="evaluator"):
        Predicate(name="p", params=x, reading=Reading.CUSTOM)
    with pytest.raises(ValidationError, match="static=True"):
        Predicate(name="p", params=x, reading=Reading.STATIC)
    with pytest.raises(ValidationError, match="complement"):
        Predicate(name="p", params=x, sim="open", closed_world=True)

    def schema(*preds: Predicate, holding: str = "h") -> Schema:
        hand = Predicate(name="h", params=x, sim="grasped")
        return Schema(
            name="s", types={"thing": None}, predicates=(hand, *preds), operators=(), holding=holding
        )

    with pytest.raises(ValidationError, match="name it back"):
        schema(Predicate(name="a", params=x, sim="open", complement="h"))
    with pytest.raises(ValidationError, match="reads as both"):
        schema(
            Predicate(name="a", params=x, sim="open", libero=("open",)),
            Predicate(name="b", params=x, sim="close", libero=("open",)),
        )
    with pytest.raises(ValidationError, match="holding"):
        schema(holding="held")
    assert schema().from_libero() == {}
