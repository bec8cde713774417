"""The notebooks in examples/ run top to bottom (nbclient, a real kernel) without an error."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from conftest import need_extra

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))
NEEDS_LIBERO = {"03_verify_postconditions", "04_generate_and_segment"}


def _run(path: Path) -> Any:
    nbformat = need_extra("nbformat", "notebooks")
    nbclient = need_extra("nbclient", "notebooks")
    book = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") for c in book.cells if c.cell_type == "code"), "outputs are committed"
    client = nbclient.NotebookClient(
        book, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(EXAMPLES)}}
    )
    client.execute()
    return book


def _text(book: Any) -> str:
    return "\n".join(
        o.get("text", "") + str(o.get("data", {}).get("text/plain", ""))
        for c in book.cells
        if c.cell_type == "code"
        for o in c.outputs
    )


def test_the_four_notebooks_are_there() -> None:
    assert [p.stem for p in NOTEBOOKS] == [
        "01_plan_from_bddl",
        "02_htn_and_hddl",
        "03_verify_postconditions",
        "04_generate_and_segment",
    ]


@pytest.mark.slow
@pytest.mark.parametrize("path", [p for p in NOTEBOOKS if p.stem not in NEEDS_LIBERO], ids=lambda p: p.stem)
def test_planning_notebooks_run(path: Path) -> None:
    out = _text(_run(path))
    assert "valid: True" in out or "HTN plan valid: True" in out


@pytest.mark.slow
@pytest.mark.libero
@pytest.mark.parametrize("path", [p for p in NOTEBOOKS if p.stem in NEEDS_LIBERO], ids=lambda p: p.stem)
def test_libero_notebooks_run(path: Path, libero_files: list[Path]) -> None:
    book = _run(path)
    out = _text(book)
    if path.stem == "03_verify_postconditions":
        assert "failing atoms: []" in out  # the ground truth verifies …
        assert "passed: False" in out  # … boundaries moved early do not, and the plot marks why
        images = [
            o
            for c in book.cells
            if c.cell_type == "code"
            for o in c.outputs
            if "image/png" in o.get("data", {})
        ]
        assert len(images) == 2
    else:
        assert "accepted: True" in out and "a second export writes 0 new segments" in out
