"""Layouts of LIBERO's tasks the options were not developed on (`aas_plan.bddl.layouts`): each
start region of a movable object moved by the distance asked, inside its workspace's area, the
fixtures left where they were; the file written parses back; LIBERO places the object there."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from aas_plan.bddl import BDDLWarning, load_bddl
from aas_plan.bddl.layouts import moved_layout, start_regions
from aas_plan.bddl.writer import save_bddl


def _scene(path: Path):  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        return load_bddl(path)


@pytest.mark.libero
@pytest.mark.parametrize("distance", [0.05, 0.12])
def test_start_regions_move_by_the_distance_inside_the_area(
    libero_task: Callable[[str, str], Path], tmp_path: Path, distance: float
) -> None:
    scene = _scene(libero_task("libero_goal", "put_the_bowl_on_the_plate"))
    starts = {r.key for r in start_regions(scene)}
    assert "main_table_akita_black_bowl_region" in starts and "main_table_cabinet_region" not in starts
    moved, moves = moved_layout(scene, distance, np.random.default_rng(3))
    assert {m.region for m in moves} == starts
    boxes = [b for r in scene.regions.values() for b in r.ranges]
    xs, ys = [(b[0] + b[2]) / 2 for b in boxes], [(b[1] + b[3]) / 2 for b in boxes]
    for key, region in moved.regions.items():
        (box,), (old,) = region.ranges or ((0, 0, 0, 0),), scene.regions[key].ranges or ((0, 0, 0, 0),)
        shift = math.hypot(box[0] - old[0], box[1] - old[1])
        assert shift == pytest.approx(distance if key in starts else 0.0, abs=1e-9)
        assert box[2] - box[0] == pytest.approx(old[2] - old[0])
        cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
        assert min(xs) - 1e-9 <= cx <= max(xs) + 1e-9 and min(ys) - 1e-9 <= cy <= max(ys) + 1e-9
    again = _scene(save_bddl(moved, tmp_path / "moved.bddl"))
    assert again.regions == moved.regions and again.init == scene.init and again.goal == scene.goal


@pytest.mark.slow
@pytest.mark.libero
def test_libero_places_the_object_in_its_moved_region(
    libero_task: Callable[[str, str], Path], tmp_path: Path
) -> None:
    from aas_plan.sim.libero_env import libero_env

    scene = _scene(libero_task("libero_goal", "put_the_bowl_on_the_plate"))
    moved, _ = moved_layout(scene, 0.1, np.random.default_rng(0))
    path = save_bddl(moved, tmp_path / "moved.bddl")
    (box,) = moved.regions["main_table_akita_black_bowl_region"].ranges
    (old,) = scene.regions["main_table_akita_black_bowl_region"].ranges
    env = libero_env(path)
    try:
        env.seed(0)
        env.reset()
        model, data = env.sim.model._model, env.sim.data._data
        bowl = np.array(data.xpos[model.body("akita_black_bowl_1_main").id][:2])
        table = np.array(data.xpos[model.body("table").id][:2])
    finally:
        env.close()
    here = bowl - table
    centre_new = np.array([(box[0] + box[2]) / 2, (box[1] + box[3]) / 2])
    centre_old = np.array([(old[0] + old[2]) / 2, (old[1] + old[3]) / 2])
    assert np.linalg.norm(here - centre_new) < 0.03 < np.linalg.norm(here - centre_old)
