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


def _requirements() -> list[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return [
        *project["dependencies"],
        *(r for extra in project["optional-dependencies"].values() for r in extra),
    ]


def test_every_dependency_has_an_upper_bound_that_the_installed_version_meets() -> None:
    from importlib.metadata import PackageNotFoundError, version

    from packaging.requirements import Requirement  # pytest's own dependency

    unbounded, outside = [], []
    for line in _requirements():
        req = Requirement(line)
        if not any(spec.operator in ("<", "<=", "==", "~=") for spec in req.specifier):
            unbounded.append(line)
        try:
            installed = version(req.name)
        except PackageNotFoundError:
            continue  # an extra not installed here
        if not req.specifier.contains(installed, prereleases=True):
            outside.append(f"{line} (installed: {installed})")
    assert not unbounded, f"no upper bound: {unbounded}"
    assert not outside, f"installed outside the declared range: {outside}"
