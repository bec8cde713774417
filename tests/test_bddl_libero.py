"""Our parser against LIBERO's own, file by file, on every BDDL file LIBERO ships."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from aas_plan import BDDLError, BDDLWarning, Scene, load_bddl, parse_bddl
from aas_plan.bddl import bddl_text
from aas_plan.bddl.check import range_problem

pytestmark = [pytest.mark.slow, pytest.mark.libero]


def _lenient(path: Path) -> Scene:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        return load_bddl(path)


def _by_type(table: dict[str, str]) -> dict[str, list[str]]:
    grouped: dict[str, list[str]] = {}
    for name, category in table.items():
        grouped.setdefault(category, []).append(name)
    return grouped


def _as_libero(scene: Scene) -> dict[str, Any]:
    """Our scene in the shape of ``robosuite_parse_problem``'s result."""
    return {
        "problem_name": scene.problem,
        "fixtures": _by_type(dict(scene.fixtures)),
        "objects": _by_type(dict(scene.objects)),
        "regions": {
            key: {
                "target": r.target,
                "ranges": [list(box) for box in r.ranges],
                "yaw_rotation": list(r.yaw_rotation),
                "rgba": list(r.rgba),
            }
            for key, r in scene.regions.items()
        },
        "initial_state": [[a.predicate, *a.args] for a in scene.init],
        "goal_state": [[a.predicate, *a.args] for a in scene.goal_atoms()],
        "language_instruction": scene.language.split(),
        "obj_of_interest": list(scene.obj_of_interest),
    }


def _libero_view(parsed: dict[str, Any]) -> dict[str, Any]:
    regions = {
        key: {
            "target": r["target"],
            "ranges": r["ranges"],
            "yaw_rotation": [float(v) for v in r["yaw_rotation"]],
            "rgba": [float(v) for v in r["rgba"]],
        }
        for key, r in parsed["regions"].items()
    }
    keep = (
        "problem_name",
        "fixtures",
        "objects",
        "initial_state",
        "goal_state",
        "language_instruction",
        "obj_of_interest",
    )
    return {**{k: parsed[k] for k in keep}, "regions": regions}


def test_every_shipped_file_matches_libero(
    libero_files: list[Path],
    libero_parser: tuple[Callable[[str], dict[str, Any]], Callable[[str], dict[str, Any]]],
) -> None:
    parse_problem, problem_info = libero_parser
    assert len(libero_files) == 724
    mismatches = []
    for path in libero_files:
        ours = _lenient(path)
        theirs = _libero_view(parse_problem(str(path)))
        mine = _as_libero(ours)
        diff = sorted(k for k in theirs if theirs[k] != mine[k])
        info = problem_info(str(path))
        if info["problem_name"] != ours.problem or info["language_instruction"] != ours.language:
            diff.append("problem_info")
        if info["domain_name"] != ours.domain:
            diff.append("domain")
        if diff:
            mismatches.append((path.name, diff))
    assert not mismatches, mismatches[:10]


def test_round_trip_every_shipped_file(libero_files: list[Path]) -> None:
    failures = []
    for path in libero_files:
        scene = _lenient(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BDDLWarning)
            again = parse_bddl(bddl_text(scene), f"{path.name} (rewritten)")
        if again != scene or again.model_dump_json() != scene.model_dump_json():
            failures.append(path.name)
        if Scene.model_validate_json(scene.model_dump_json()) != scene:
            failures.append(f"{path.name} (json)")
    assert not failures, failures[:10]


def test_strict_refuses_exactly_what_libero_lets_through(
    libero_files: list[Path],
    libero_parser: tuple[Callable[[str], dict[str, Any]], Callable[[str], dict[str, Any]]],
) -> None:
    """Strict mode fails a file iff LIBERO's own parse shows a dangling region or inverted range."""
    parse_problem, _ = libero_parser
    wrong = []
    for path in libero_files:
        parsed = parse_problem(str(path))
        declared = {n for names in (*parsed["fixtures"].values(), *parsed["objects"].values()) for n in names}
        doubtful = any(
            r["target"] not in declared or any(range_problem(tuple(box)) for box in r["ranges"])
            for r in parsed["regions"].values()
        )
        try:
            load_bddl(path, strict=True)
            refused = False
        except BDDLError:
            refused = True
        if refused != doubtful:
            wrong.append((path.name, doubtful, refused))
    assert not wrong, wrong[:10]


def test_lenient_load_warns_with_a_position(kitchen4: Path, libero_files: list[Path]) -> None:
    goal_file = next(p for p in libero_files if p.parent.name == "libero_goal")
    with pytest.warns(BDDLWarning) as caught:
        load_bddl(goal_file)
    error = caught[0].message.error  # type: ignore[union-attr]
    assert error.line is not None and error.column is not None
    assert "bowl_drainer_1" in error.message and error.severity == "warning"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_bddl(kitchen4)  # a clean file warns of nothing


def test_libero_reads_every_rewritten_file_as_the_original(
    libero_files: list[Path],
    libero_parser: tuple[Callable[[str], dict[str, Any]], Callable[[str], dict[str, Any]]],
    tmp_path: Path,
) -> None:
    """`bddl_text` of each shipped file, read by LIBERO's own parser, gives what the original
    gives: several objects of one category stay on one line (LIBERO keeps only the last line of
    a category named twice)."""
    parse_problem, _ = libero_parser
    mismatches = []
    for i, path in enumerate(libero_files):
        rewritten = tmp_path / f"{i}.bddl"
        rewritten.write_text(bddl_text(_lenient(path)))
        theirs, again = _libero_view(parse_problem(str(path))), _libero_view(parse_problem(str(rewritten)))
        diff = sorted(k for k in theirs if theirs[k] != again[k])
        if diff:
            mismatches.append((path.name, diff))
    assert not mismatches, mismatches[:10]
