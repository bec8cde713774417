"""Every error class: one `BDDLError` with the right line, column and what was expected."""

from __future__ import annotations

from pathlib import Path

import pytest

from aas_plan import BDDLError, BDDLWarning, load_bddl, parse_bddl

ROOT = Path(__file__).resolve().parents[1]
TEXT = (ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl").read_text()


def _line_of(text: str, needle: str) -> tuple[int, int]:
    """1-based line and column where ``needle`` starts in ``text``."""
    at = text.index(needle)
    return text.count("\n", 0, at) + 1, at - (text.rfind("\n", 0, at) + 1) + 1


def _error(text: str, strict: bool = False) -> BDDLError:
    with pytest.raises(BDDLError) as caught:
        parse_bddl(text, "task.bddl", strict=strict)
    err = caught.value
    assert str(err).startswith(f"task.bddl:{err.line}:{err.column}: error: ")
    assert err.excerpt is not None and "^" in err.excerpt
    return err


def _at(err: BDDLError, text: str, needle: str, offset: int = 0) -> None:
    line, column = _line_of(text, needle)
    assert (err.line, err.column) == (line, column + offset), str(err)


def _swap(old: str, new: str) -> str:
    assert old in TEXT
    return TEXT.replace(old, new, 1)


# -- syntax ---------------------------------------------------------------------------------


def test_extra_close_paren() -> None:
    text = TEXT + ")\n"
    err = _error(text)
    assert "unbalanced parentheses" in err.message
    assert (err.line, err.column) == (text.count("\n"), 1)


def test_missing_close_paren() -> None:
    text = TEXT.rstrip()[:-1]
    err = _error(text)
    assert "end of file" in err.message and "')'" in err.expected
    assert err.line == text.count("\n") + 1


def test_bad_number() -> None:
    text = _swap("(0.0 -0.1 0.05 -0.05)", "(0.0 -0.1x 0.05 -0.05)")
    err = _error(text)
    assert err.message == "expected a number, got '-0.1x'"
    _at(err, text, "-0.1x")


def test_range_with_three_numbers() -> None:
    text = _swap("(0.0 -0.1 0.05 -0.05)", "(0.0 -0.1 0.05)")
    err = _error(text)
    assert "needs 4 numbers, got 3" in err.message
    _at(err, text, "(0.0 -0.1 0.05)")


def test_bad_yaw_expression() -> None:
    text = _swap("(3.141592653589793 3.141592653589793)", "(pi __import__)")
    err = _error(text)
    assert "expected an angle" in err.message
    _at(err, text, "__import__")


def test_unknown_section() -> None:
    text = _swap("(:obj_of_interest", "(:objects_of_interest")
    err = _error(text)
    assert err.message == "unknown section ':objects_of_interest'"
    assert "':obj_of_interest'" in err.expected
    _at(err, text, ":objects_of_interest")


def test_unknown_region_key() -> None:
    text = _swap("(:target wooden_cabinet_1)\n    )\n    (bottom", "(:colour (1 1 1))\n    )\n    (bottom")
    err = _error(text)
    assert err.message == "unknown region key ':colour'"
    _at(err, text, ":colour")


def test_missing_type_after_dash() -> None:
    text = _swap("akita_black_bowl_1 - akita_black_bowl\n", "akita_black_bowl_1 -\n")
    err = _error(text)
    assert "expected a name" in err.message
    line, _ = _line_of(text, "akita_black_bowl_1 -\n")
    assert err.line == line + 1  # the ')' where the type should have been


def test_names_without_a_type() -> None:
    text = _swap("akita_black_bowl_1 - akita_black_bowl\n", "akita_black_bowl_1\n")
    err = _error(text)
    assert "need a type" in err.message


def test_binary_junk_and_odd_characters() -> None:
    text = _swap("akita_black_bowl_1 - akita", "akita\x00_black_bowl_1 - akita")
    err = _error(text)
    assert "character '\\x00'" in err.message
    _at(err, text, "\x00")


def test_not_utf8_file(tmp_path: Path) -> None:
    path = tmp_path / "junk.bddl"
    path.write_bytes(TEXT.encode()[:40] + b"\xff\xfe" + TEXT.encode()[40:])
    with pytest.raises(BDDLError) as caught:
        load_bddl(path)
    line, column = _line_of(TEXT, TEXT[40:])
    assert (caught.value.line, caught.value.column) == (line, column)
    assert "not UTF-8" in caught.value.message


def test_unreadable_file(tmp_path: Path) -> None:
    with pytest.raises(BDDLError, match="cannot read file"):
        load_bddl(tmp_path / "missing.bddl")


def test_deep_nesting_is_an_error_not_a_crash() -> None:
    deep = "(not " * 50_000 + "(up akita_black_bowl_1)" + ")" * 50_000
    text = TEXT[: TEXT.index("(:goal")] + f"(:goal {deep})\n)"
    err = _error(text)
    assert "nested deeper" in err.message
    err = _error("(" * 100_000)
    assert (err.line, err.column) == (1, 2)


def test_empty_input() -> None:
    err = _error("")
    assert (err.line, err.column) == (1, 1) and "end of file" in err.message


# -- semantics --------------------------------------------------------------------------------


def test_unknown_name_in_an_atom() -> None:
    text = _swap("(On akita_black_bowl_1 kitchen", "(On akita_black_bowl_2 kitchen")
    err = _error(text)
    assert (
        "unknown name 'akita_black_bowl_2'" in err.message
        and "did you mean 'akita_black_bowl_1'" in err.message
    )
    _at(err, text, "akita_black_bowl_2")


def test_unknown_name_in_obj_of_interest() -> None:
    text = _swap("    akita_black_bowl_1\n    wooden", "    black_bowl_1\n    wooden")
    err = _error(text)
    assert "unknown name 'black_bowl_1' in :obj_of_interest" in err.message
    _at(err, text, "black_bowl_1\n")


def test_duplicate_object_name() -> None:
    text = _swap(
        "akita_black_bowl_1 - akita_black_bowl", "akita_black_bowl_1 akita_black_bowl_1 - akita_black_bowl"
    )
    err = _error(text)
    assert "duplicate name 'akita_black_bowl_1'" in err.message
    _at(err, text, "akita_black_bowl_1 - akita_black_bowl")


def test_object_and_fixture_sharing_a_name() -> None:
    text = _swap("akita_black_bowl_1 - akita_black_bowl", "wooden_cabinet_1 - akita_black_bowl")
    err = _error(text)
    assert "already declared as fixture" in err.message
    _at(err, text, "wooden_cabinet_1 - akita_black_bowl")


def test_duplicate_region() -> None:
    text = _swap("    (bottom_region\n", "    (top_side\n")
    err = _error(text)
    assert "duplicate region 'wooden_cabinet_1_top_side'" in err.message
    line, column = _line_of(text, "(top_side\n      (:target wooden_cabinet_1)\n    )\n  )")
    assert (err.line, err.column) == (line, column + 1)


def test_region_target_that_does_not_exist() -> None:
    text = _swap(
        "(:target wooden_cabinet_1)\n    )\n    (bottom", "(:target wooden_cabinet_9)\n    )\n    (bottom"
    )
    with pytest.warns(BDDLWarning):
        parse_bddl(text)  # LIBERO drops such a region, so a lenient parse only warns
    err = _error(text, strict=True)
    assert "targets 'wooden_cabinet_9'" in err.message and "wooden_cabinet_1" in err.expected
    _at(err, text, "wooden_cabinet_9")


def test_atom_on_a_region_whose_target_does_not_exist() -> None:
    text = _swap("(:target wooden_cabinet_1)\n    )\n  )", "(:target wooden_cabinet_9)\n    )\n  )")
    text = text.replace("(Close wooden_cabinet_1_bottom_region)", "(Close wooden_cabinet_9_bottom_region)")
    with pytest.warns(BDDLWarning):
        err = _error(text)
    assert "whose target 'wooden_cabinet_9' is not declared" in err.message
    _at(err, text, "wooden_cabinet_9_bottom_region)")


def test_unknown_predicate() -> None:
    text = _swap("(Close wooden", "(Shut wooden")
    err = _error(text)
    assert "unknown predicate 'shut'" in err.message and "close" in err.expected
    _at(err, text, "Shut")


def test_wrong_arity() -> None:
    text = _swap(
        "(Close wooden_cabinet_1_bottom_region)", "(Close wooden_cabinet_1_bottom_region akita_black_bowl_1)"
    )
    err = _error(text)
    assert "'close' takes 1 argument, got 2" in err.message
    _at(err, text, "Close wooden_cabinet_1_bottom_region akita")


def test_inverted_range() -> None:
    text = _swap("(0.0 -0.1 0.05 -0.05)", "(0.0 -0.05 0.05 -0.1)")
    with pytest.warns(BDDLWarning, match="inverted range"):
        parse_bddl(text)
    err = _error(text, strict=True)
    assert "y_min -0.05 > y_max -0.1" in err.message
    _at(err, text, "(0.0 -0.05 0.05 -0.1)")


def test_missing_goal() -> None:
    text = TEXT[: TEXT.index("  (:goal")] + ")\n"
    err = _error(text)
    assert err.message == "missing (:goal …) section"
    _at(err, text, "define")


def test_duplicate_section() -> None:
    text = _swap("(:domain robosuite)", "(:domain robosuite)\n  (:domain robosuite)")
    err = _error(text)
    assert "duplicate section ':domain'" in err.message
    line, column = _line_of(text, ":domain")
    assert (err.line, err.column) == (line + 1, column)


def test_unknown_domain() -> None:
    text = _swap("(:domain robosuite)", "(:domain kitchen)")
    err = _error(text)
    assert err.message == "unknown domain 'kitchen'" and err.expected == ("robosuite",)
    _at(err, text, "kitchen)")


def test_long_lines_are_windowed_in_the_excerpt() -> None:
    err = _error(_swap("(On akita_black_bowl_1 kitchen", " " * 500 + "(On akita_black_bowl_2 kitchen"))
    assert err.excerpt is not None
    assert all(len(line) < 130 for line in err.excerpt.splitlines())
    top, caret = err.excerpt.splitlines()
    assert top[caret.index("^") :].startswith("akita_black_bowl_2")
