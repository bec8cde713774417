"""Packaging: every subpackage and data file reaches an installed (non-editable) wheel."""

from __future__ import annotations

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "aas_plan").rglob("__init__.py")} | {
        "aas_plan.domains"
    }
    assert listed == found
    assert config["package-dir"]["aas_plan.domains"] == "domains"
    assert (ROOT / "domains" / "libero_catalog.json").is_file()
