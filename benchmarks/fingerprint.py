"""A fingerprint of what the options generate, to show a refactor changed no behaviour: per task,
each rollout's success, frame count, option boundaries and a hash of every state and action.
The same code gives the same fingerprint on the same machine (MuJoCo is deterministic there);
compare two commits by running this on each, on one machine, and diffing the JSON.

    python benchmarks/fingerprint.py [--tasks FILE] [--seeds 1] [--init libero|sampled] > out.json

``--tasks FILE`` lists BDDL files (relative to LIBERO's bddl folder), one per line; by default a
fixed spread over the suites: every operator, drawers, doors, knobs, the push, shelves, a basket.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

DEFAULT_TASKS = (
    "libero_goal/open_the_middle_drawer_of_the_cabinet.bddl",
    "libero_goal/open_the_top_drawer_and_put_the_bowl_inside.bddl",
    "libero_goal/push_the_plate_to_the_front_of_the_stove.bddl",
    "libero_goal/put_the_wine_bottle_on_the_rack.bddl",
    "libero_goal/turn_on_the_stove.bddl",
    "libero_10/KITCHEN_SCENE3_turn_on_the_stove_and_put_the_moka_pot_on_it.bddl",
    "libero_10/KITCHEN_SCENE4_put_the_black_bowl_in_the_bottom_drawer_of_the_cabinet_and_close_it.bddl",
    "libero_10/KITCHEN_SCENE6_put_the_yellow_and_white_mug_in_the_microwave_and_close_it.bddl",
    "libero_10/LIVING_ROOM_SCENE2_put_both_the_alphabet_soup_and_the_tomato_sauce_in_the_basket.bddl",
    "libero_90/KITCHEN_SCENE1_open_the_bottom_drawer_of_the_cabinet.bddl",
    "libero_90/LIVING_ROOM_SCENE6_put_the_chocolate_pudding_to_the_left_of_the_plate.bddl",
    "libero_spatial/pick_up_the_black_bowl_on_the_wooden_cabinet_and_place_it_on_the_plate.bddl",
    "libero_object/pick_up_the_ketchup_and_place_it_in_the_basket.bddl",
)


def _digest(arrays: list[Any]) -> str:
    import numpy as np

    sha = hashlib.sha256()
    for a in arrays:
        sha.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return sha.hexdigest()[:16]


def _task(args: tuple[str, int, str]) -> tuple[str, list[dict[str, Any]]]:
    from aas_plan.libero_paths import bddl_dir
    from aas_plan.options.generate import rollouts

    name, seeds, init = args
    out = []
    for roll in rollouts(bddl_dir() / name, seeds, init=init):  # type: ignore[arg-type]
        ep = roll.episode
        out.append(
            {
                "init": roll.init,
                "success": roll.success,
                "frames": len(ep.states),
                "boundaries": list(ep.boundaries),
                "steps": [str(run.step) for run in ep.options],
                "recoveries": ep.recoveries,
                "reason": roll.reason,
                "states": _digest(ep.states),
                "actions": _digest(ep.actions),
            }
        )
    return name, out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", type=Path, help="a file listing BDDL files, one per line")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--init", choices=("libero", "sampled"), default="libero")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    tasks = args.tasks.read_text().split() if args.tasks else list(DEFAULT_TASKS)
    with ProcessPoolExecutor(args.workers) as pool:
        results = dict(pool.map(_task, [(t, args.seeds, args.init) for t in tasks]))
    json.dump({t: results[t] for t in tasks}, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
