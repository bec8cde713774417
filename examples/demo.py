"""The `make demo` job: parse a bundled LIBERO task, plan it as atomic steps, size its PDDL."""

from __future__ import annotations

import sys

from aas_plan import BDDLError, NoPlan, load_bddl, plan, to_pddl
from aas_plan.bddl.model import formula_atoms
from aas_plan.domain import scene_problem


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
    domain, problem = to_pddl(scene)
    grounded = scene_problem(scene)
    print(
        f"pddl      domain {len(domain.splitlines())} lines; problem {len(problem.splitlines())} lines: "
        f"{len(grounded.objects)} objects, {len(grounded.init)} init facts, {len(grounded.goal)} goal facts"
    )
    result = plan(scene)
    if isinstance(result, NoPlan):
        print(f"no plan: {result.reason} {' '.join(result.blocked)}")
        return 3
    print(
        f"plan      {len(result)} atomic steps ({result.planner}; UP validator: "
        f"{'valid' if result.valid else result.validation.reason})"
    )
    for i, step in enumerate(result.steps, start=1):
        print(f"  {i}. {step.text:<55} {step}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "bddl/kitchen_bowl_in_drawer.bddl"))
