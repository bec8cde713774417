"""New layouts of a task: the regions its objects start in moved, each by a given distance in a
random direction, kept within the area the task's own regions span on their workspace — scenes
the options were not developed on (issue 40), made from LIBERO's tasks. Whether LIBERO can place
the objects there is the simulator's to say (its placement sampler, on a reset)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aas_plan.bddl.model import Scene
from aas_plan.bddl.nodes import Range, Region

#: Tries at a direction that keeps a moved region inside its workspace's area.
TRIES = 64


@dataclass(frozen=True)
class Move:
    """One start region moved: by how much in x and y (m)."""

    region: str
    dx: float
    dy: float


def start_regions(scene: Scene) -> list[Region]:
    """The box regions the task's movable objects start on (``(On obj region)`` in its init)."""
    out = []
    for atom in scene.init:
        if atom.predicate.lower() != "on" or len(atom.args) != 2 or atom.args[0] not in scene.objects:
            continue
        region = scene.regions.get(atom.args[1])
        if region is not None and region.ranges and region not in out:
            out.append(region)
    return out


def _area(scene: Scene, target: str) -> tuple[float, float, float, float]:
    """The box the centres of every ranged region on ``target`` span."""
    boxes = [box for r in scene.regions.values() if r.target == target for box in r.ranges]
    xs = [(b[0] + b[2]) / 2 for b in boxes]
    ys = [(b[1] + b[3]) / 2 for b in boxes]
    return min(xs), min(ys), max(xs), max(ys)


def _shifted(box: Range, dx: float, dy: float) -> Range:
    return (box[0] + dx, box[1] + dy, box[2] + dx, box[3] + dy)


def moved_layout(scene: Scene, distance: float, rng: np.random.Generator) -> tuple[Scene, tuple[Move, ...]]:
    """``scene`` with each start region moved by ``distance`` (m) in a random direction whose
    result keeps the region's centre inside its workspace's area (`_area`); a region no direction
    keeps inside stays, and is not listed among the moves."""
    regions = dict(scene.regions)
    moves = []
    for region in start_regions(scene):
        low_x, low_y, high_x, high_y = _area(scene, region.target)
        for _ in range(TRIES):
            angle = float(rng.uniform(0.0, 2 * math.pi))
            dx, dy = distance * math.cos(angle), distance * math.sin(angle)
            boxes = tuple(_shifted(b, dx, dy) for b in region.ranges)
            centres = [((b[0] + b[2]) / 2, (b[1] + b[3]) / 2) for b in boxes]
            if all(low_x <= x <= high_x and low_y <= y <= high_y for x, y in centres):
                regions[region.key] = region.model_copy(update={"ranges": boxes})
                moves.append(Move(region.key, round(dx, 4), round(dy, 4)))
                break
    return scene.model_copy(update={"regions": type(scene.regions)(regions)}), tuple(moves)
