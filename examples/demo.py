"""The `make demo` job: parse a bundled LIBERO task and print what it holds."""

from __future__ import annotations

import sys

from aas_plan import BDDLError, load_bddl
from aas_plan.bddl.model import formula_atoms


def main(path: str) -> int:
    try:
        scene = load_bddl(path)
    except BDDLError as err:
        print(err, file=sys.stderr)
        return 2
    print(f"task      {path}")
    print(f"problem   {scene.problem}")
    print(f"language  {scene.language}")
    print(f"fixtures  {', '.join(f'{n} ({c})' for n, c in scene.fixtures.items())}")
    print(f"objects   {', '.join(f'{n} ({c})' for n, c in scene.objects.items())}")
    print(f"regions   {len(scene.regions)}: {', '.join(scene.regions)}")
    print("init      " + " ".join(str(a) for a in scene.init))
    print("goal      " + " ".join(str(a) for a in formula_atoms(scene.goal)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "bddl/kitchen_bowl_in_drawer.bddl"))
