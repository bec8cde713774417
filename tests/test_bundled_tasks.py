"""The project's own example tasks under bddl/: LIBERO's parser reads them as we do."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from aas_plan import load_bddl

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = sorted((ROOT / "bddl").glob("*.bddl"))


def test_there_are_bundled_tasks() -> None:
    assert len(BUNDLED) >= 3


@pytest.mark.libero
@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_libero_reads_bundled_tasks_like_we_do(
    path: Path,
    libero_parser: tuple[Callable[[str], dict[str, Any]], Callable[[str], dict[str, Any]]],
) -> None:
    parse_problem, problem_info = libero_parser
    theirs = parse_problem(str(path))
    ours = load_bddl(path, strict=True)
    assert theirs["problem_name"] == ours.problem
    assert (
        " ".join(theirs["language_instruction"])
        == ours.language
        == problem_info(str(path))["language_instruction"]
    )
    assert theirs["initial_state"] == [[a.predicate, *a.args] for a in ours.init]
    assert theirs["goal_state"] == [[a.predicate, *a.args] for a in ours.goal_atoms()]
    assert {k: v["target"] for k, v in theirs["regions"].items()} == {
        k: r.target for k, r in ours.regions.items()
    }
    assert {k: [float(x) for x in v["yaw_rotation"]] for k, v in theirs["regions"].items()} == {
        k: list(r.yaw_rotation) for k, r in ours.regions.items()
    }
