"""Write a `Scene` back to BDDL text in LIBERO's layout (two-space indent, one item a line)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from aas_plan._files import write_text_atomic
from aas_plan.bddl.model import Scene
from aas_plan.bddl.nodes import DEFAULT_RGBA, DEFAULT_YAW, Region


def _numbers(values: tuple[float, ...]) -> str:
    return "(" + " ".join(repr(float(v)) for v in values) + ")"


def _region_lines(region: Region) -> list[str]:
    lines = [f"    ({region.name}", f"      (:target {region.target})"]
    if region.ranges:
        lines.append("      (:ranges (")
        lines.extend(f"        {_numbers(box)}" for box in region.ranges)
        lines.append("      ))")
    if region.yaw_rotation != DEFAULT_YAW:
        lines.append(f"      (:yaw_rotation ({_numbers(region.yaw_rotation)}))")
    if region.rgba != DEFAULT_RGBA:
        lines.append(f"      (:rgba {_numbers(region.rgba)})")
    lines.append("    )")
    return lines


def _typed_lines(table: dict[str, str]) -> list[str]:
    """One line per category, its names together (``a_1 a_2 - a``): LIBERO's reader keeps, for a
    category named on two lines, only the last line's names."""
    names: dict[str, list[str]] = {}
    for name, category in table.items():
        names.setdefault(category, []).append(name)
    return [f"    {' '.join(group)} - {category}" for category, group in names.items()]


def bddl_text(scene: Scene) -> str:
    """The scene as BDDL; `parse_bddl` of the result equals the scene."""
    out = [f"(define (problem {scene.problem})", f"  (:domain {scene.domain})"]
    if scene.requirements:
        out.append(f"  (:requirements {' '.join(scene.requirements)})")
    out.append(f"  (:language {scene.language})")
    out.append("  (:regions")
    for region in scene.regions.values():
        out.extend(_region_lines(region))
    out.append("  )")
    out.extend(["  (:fixtures", *_typed_lines(scene.fixtures), "  )"])
    out.extend(["  (:objects", *_typed_lines(scene.objects), "  )"])
    out.extend(["  (:obj_of_interest", *(f"    {n}" for n in scene.obj_of_interest), "  )"])
    out.extend(["  (:init", *(f"    {atom}" for atom in scene.init), "  )"])
    out.extend(["  (:goal", f"    {_formula(scene.goal.as_list())}", "  )", ")", ""])
    return "\n".join(out)


def _formula(node: list[Any]) -> str:
    return "(" + " ".join(_formula(x) if isinstance(x, list) else str(x) for x in node) + ")"


def save_bddl(scene: Scene, path: str | os.PathLike[str]) -> Path:
    """Write the scene to ``path`` atomically."""
    return write_text_atomic(path, bddl_text(scene))
