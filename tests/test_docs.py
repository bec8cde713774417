"""The Python examples in README.md and docs/ run, and print what their comments say.

Every ```python block runs; a ```py block is an illustration that needs data the docs cannot
ship (a recorded demo file) and is exercised by the tests named in it instead."""

from __future__ import annotations

import contextlib
import io
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"```python\n(.*?)```", re.S)


def _blocks() -> list[tuple[str, str]]:
    return [(f"{p.name}#{i}", code) for p in DOCS for i, code in enumerate(BLOCK.findall(p.read_text()))]


@pytest.mark.parametrize(("where", "code"), _blocks(), ids=[w for w, _ in _blocks()])
def test_example_runs_and_prints_what_it_says(where: str, code: str, tmp_path: Path) -> None:
    expected = [
        line.split("#", 1)[1].strip()
        for line in code.splitlines()
        if line.lstrip().startswith("print(") and "#" in line
    ]
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code, where, "exec"), {"__name__": "__doc_example__"})
    finally:
        os.chdir(cwd)
    printed = out.getvalue().splitlines()
    assert len(printed) == len(expected), printed
    for got, want in zip(printed, expected, strict=True):
        assert got.startswith(want.split("…")[0].rstrip()), (got, want)
