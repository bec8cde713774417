"""The category catalog: covers every category LIBERO's files use, and agrees with LIBERO's classes."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import pytest
from conftest import need_extra

from aas_plan import BDDLWarning, load_bddl
from aas_plan.schema import load_catalog

pytestmark = pytest.mark.libero


def test_catalog_covers_every_category_of_the_shipped_files(libero_files: list[Path]) -> None:
    catalog = load_catalog()
    missing = set()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        for path in libero_files:
            scene = load_bddl(path)
            missing |= {c for c in scene.objects.values() if c not in catalog.objects}
            missing |= {
                c
                for c in scene.fixtures.values()
                if c not in catalog.fixtures and c not in catalog.workspaces
            }
            for region in scene.regions.values():
                if region.target not in scene.objects and region.target not in scene.fixtures:
                    continue  # a region LIBERO drops
                category = scene.category_of(region.target)
                if (
                    category not in catalog.workspaces
                    and region.name not in catalog.category(category).regions
                ):
                    missing.add(f"{category}.{region.name}")
    assert not missing, sorted(missing)


@pytest.fixture(scope="module")
def libero_objects() -> dict[str, Any]:
    objects = need_extra("libero.libero.envs.objects", "libero")  # skipped without it, but in CI
    return dict(objects.OBJECTS_DICT)


def _instance(cls: Any) -> tuple[ElementTree.Element, dict[ElementTree.Element, ElementTree.Element]]:
    body = cls(name="probe").worldbody
    parents = {child: parent for parent in body.iter() for child in parent}
    return body, parents


@pytest.mark.slow
def test_catalog_agrees_with_libero_classes(libero_objects: dict[str, Any]) -> None:
    from libero.libero.envs.objects.articulated_objects import ArticulatedObject

    catalog = load_catalog()
    wrong: list[str] = []
    unbuildable: list[str] = []
    for name, category in {**catalog.fixtures, **catalog.objects}.items():
        cls = libero_objects.get(name)
        if cls is None:
            wrong.append(f"{name}: not a LIBERO object class")
            continue
        try:
            body, parents = _instance(cls)
        except FileNotFoundError as err:  # LIBERO-PRO ships a few classes whose asset file is absent
            unbuildable.append(f"{name}: {Path(err.filename).name}")
            if category.regions or category.openable or category.switchable:
                wrong.append(f"{name}: capabilities claimed but LIBERO's asset is missing")
            continue
        sites = {s.get("name"): s for s in body.iter("site")}
        doors = []
        for region, role in category.regions.items():
            site = sites.get(f"probe_{region}")
            if site is None:
                wrong.append(f"{name}.{region}: no such site in LIBERO's asset")
                continue
            holder = parents[site]
            has_joint = any(child.tag == "joint" for child in holder)
            if (role.door == "region") != has_joint:
                wrong.append(
                    f"{name}.{region}: door={role.door} but LIBERO's site body has_joint={has_joint}"
                )
            doors.append(role.door)
        opens = cls.is_open is not ArticulatedObject.is_open if issubclass(cls, ArticulatedObject) else False
        if opens != (category.openable or "region" in doors):
            wrong.append(f"{name}: LIBERO defines open/close thresholds={opens}, catalog disagrees")
        if hasattr(cls, "turn_on") != category.switchable:
            wrong.append(
                f"{name}: LIBERO switchable={hasattr(cls, 'turn_on')}, catalog {category.switchable}"
            )
    assert not wrong, wrong
    if unbuildable:
        warnings.warn(f"LIBERO classes without their asset, not checked: {unbuildable}", stacklevel=1)
