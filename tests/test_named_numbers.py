"""The policies' tuning numbers have names: no float literal in a function body of
`aas_plan.options` but plain arithmetic (0, ½, 1, 2) and numerical guards (≤ 1e-6). Each
tolerance, offset and share is a module constant with its unit, tuned in one place."""

from __future__ import annotations

import ast
from pathlib import Path

OPTIONS = Path(__file__).resolve().parents[1] / "aas_plan" / "options"
PLAIN = {0.0, 0.5, 1.0, 2.0}


def _unnamed(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            for node in ast.walk(fn):
                number = node.value if isinstance(node, ast.Constant) else None
                if type(number) is float and abs(number) not in PLAIN and abs(number) > 1e-6:
                    found.append(f"{path.name}:{node.lineno}: {number}")
    return found


def test_no_unnamed_tuning_numbers_in_the_policies() -> None:
    files = sorted(OPTIONS.glob("*.py"))
    assert len(files) > 10
    assert [line for f in files for line in _unnamed(f)] == []


def test_the_check_sees_a_bare_number(tmp_path: Path) -> None:
    bare = tmp_path / "bare_number.py"
    code = "LIFT = 0.07\n\ndef lift(z):\n    return z + 0.07 + LIFT * 0.5 + 1e-9\n"
    bare.write_text(code, encoding="utf-8")
    assert _unnamed(bare) == ["bare_number.py:4: 0.07"]
