"""The ``aas-plan parse`` command: summaries, JSON, located errors with exit 2, tree checks."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from aas_plan.cli import main

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / "bddl" / "kitchen_bowl_in_drawer.bddl"


def test_summary_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parse", str(TASK)]) == 0
    out = capsys.readouterr().out.strip()
    assert out.startswith(f"{TASK}: libero_kitchen_tabletop_manipulation: 1 object, 2 fixtures, 4 regions")
    assert out.endswith('"open the bottom drawer, put the black bowl in it and close it"')


def test_json_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parse", "--json", str(TASK)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) >= {
        "problem",
        "domain",
        "language",
        "fixtures",
        "objects",
        "regions",
        "obj_of_interest",
        "init",
        "goal",
    }
    assert data["init"][0] == ["on", "akita_black_bowl_1", "kitchen_table_akita_black_bowl_init_region"]
    assert data["goal"] == [
        "and",
        ["close", "wooden_cabinet_1_bottom_region"],
        ["in", "akita_black_bowl_1", "wooden_cabinet_1_bottom_region"],
    ]
    assert data["regions"]["kitchen_table_wooden_cabinet_init_region"]["ranges"] == [
        [-0.01, -0.31, 0.01, -0.29]
    ]


def test_json_needs_one_file(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["parse", "--json", str(TASK), str(TASK)]) == 2
    assert "exactly one file" in capsys.readouterr().err


def test_error_is_located_and_exits_2_without_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.bddl"
    bad.write_text(TASK.read_text().replace("(Close wooden", "(Shut wooden"))
    run = subprocess.run(
        [sys.executable, "-m", "aas_plan.cli", "parse", str(bad)], capture_output=True, text=True, check=False
    )
    assert run.returncode == 2
    first = run.stderr.splitlines()[0]
    assert first.startswith(f"{bad}:44:") and ": error: unknown predicate 'shut'" in first
    assert "Traceback" not in run.stderr and run.stdout == ""


def test_check_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "good.bddl").write_text(TASK.read_text())
    (tmp_path / "broken.bddl").write_text(TASK.read_text()[:-20])
    assert main(["parse", "--check", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert captured.out.strip() == "1 ok, 1 failed"
    assert "broken.bddl:" in captured.err
    assert main(["parse", "--check", str(tmp_path / "sub")]) == 0
    assert capsys.readouterr().out.strip() == "1 ok, 0 failed"


@pytest.mark.slow
@pytest.mark.libero
def test_check_every_libero_file(libero_files: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    root = libero_files[0].parents[1]
    assert main(["parse", "--check", str(root)]) == 0
    assert capsys.readouterr().out.strip() == "724 ok (51 with warnings), 0 failed"
    assert main(["parse", "--check", str(root), "--strict"]) == 2
    assert capsys.readouterr().out.strip() == "673 ok, 51 failed"
