"""Replay and verification speed, side by side in one run (prints JSON).

1. Per-state atom evaluation (`Replay.atoms` over the recorded states) against the floor,
   `mj_kinematics + mj_collision` on the same model and states: every ground atom of the scene
   (target: at most 3× the floor), the atoms the plan's checks read (each step's preconditions
   and termination, as `SchemaFacts` asks the replay for them; target: at most 1.5×), and the
   goal's atoms alone. ``mj_kinematics`` alone is reported too.
2. Verifying a 50-demo batch of one task (one segment per demo, pre at its start, effects at its
   end, goal at the last frame) against LIBERO's own route: build the env, `reset_from_xml_string`
   per demo, set each state, evaluate the same atoms with `_eval_predicate`. Target: ≥ 20× faster.
"""

from __future__ import annotations

import json
import tempfile
import time
import warnings
from pathlib import Path

import mujoco
import numpy as np

from aas_plan import BDDLWarning, Scene, load_bddl, plan
from aas_plan.domain.facts import scene_problem
from aas_plan.domain.literals import bind, literal_checks
from aas_plan.libero_paths import bddl_files
from aas_plan.planning.result import Plan
from aas_plan.schema.libero_domain import LIBERO_DOMAIN
from aas_plan.segments import Segment, Segmentation
from aas_plan.sim import DemoFile, DemoRecord, Replay, write_demo_file
from aas_plan.sim.facts import SchemaFacts
from aas_plan.sim.libero_env import recording_env
from aas_plan.sim.verify import verify

SUITE, PART = "libero_goal", "open_the_middle_drawer_of_the_cabinet"
T, DEMOS = 60, 50


def _record(bddl: Path) -> tuple[str, np.ndarray]:
    env, xml = recording_env(bddl, seed=3)
    model = env.sim.model._model
    adr = model.jnt_qposadr[model.joint("wooden_cabinet_1_middle_level").id]
    states = []
    for q in np.linspace(float(env.sim.data._data.qpos[adr]), -0.155, T):
        env.sim.data._data.qpos[adr] = q
        env.sim.forward()
        states.append(env.sim.get_state().flatten())
        env.step(np.zeros(7))
    env.close()
    return xml, np.array(states)


def _per_state(replay: Replay, states: np.ndarray, atoms: list[tuple[str, ...]], repeat: int = 5) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        replay.atoms(states=states, atoms=atoms)
        best = min(best, time.perf_counter() - start)
    return best / len(states)


def _floor(model: mujoco.MjModel, states: np.ndarray, repeat: int = 5, collide: bool = True) -> float:
    data = mujoco.MjData(model)
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for state in states:
            data.qpos[:] = state[1 : 1 + model.nq]
            mujoco.mj_kinematics(model, data)
            if collide:
                mujoco.mj_collision(model, data)
        best = min(best, time.perf_counter() - start)
    return best / len(states)


def _plan_atoms(replay: Replay, scene: Scene, state: np.ndarray) -> list[tuple[str, ...]]:
    """The sim atoms the plan's checks read: each step's preconditions and termination, evaluated
    by `SchemaFacts` on one state while the replay logs what it is asked."""
    found = plan(scene)
    assert isinstance(found, Plan)
    problem = scene_problem(scene)
    schema = LIBERO_DOMAIN.schema
    asked: dict[tuple[str, ...], None] = {}
    holds = replay.holds

    def logged(predicate: str, *args: str) -> bool:
        asked[(predicate, *args)] = None
        return holds(predicate, *args)

    replay.holds = logged  # type: ignore[method-assign]
    try:
        replay.set_state(state)
        facts = SchemaFacts(replay, problem)
        for step in found.steps:
            op = schema.operator(step.op)
            binding = bind(op, step.args, problem.init, schema.static)
            changing = [x for x in op.pre if x.predicate not in schema.static]
            for fact, _ in literal_checks(changing, binding):
                facts.holds(fact, precondition=True)
            for fact, _ in literal_checks(op.termination, binding):
                facts.holds(fact)
    finally:
        del replay.holds
    return list(asked)


def main() -> None:
    bddl = next(p for p in bddl_files() if p.parent.name == SUITE and PART in p.name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BDDLWarning)
        scene = load_bddl(bddl)
    xml, states = _record(bddl)
    replay = Replay.from_xml(xml, scene)
    all_atoms = replay.ground_atoms()
    goal_atoms = [(a.predicate, *a.args) for a in scene.goal_atoms()]
    plan_atoms = _plan_atoms(replay, scene, states[0])
    floor = _floor(replay.model, states)
    kinematics = _floor(replay.model, states, collide=False)
    ours_all = _per_state(replay, states, all_atoms)
    ours_plan = _per_state(replay, states, plan_atoms)
    ours_goal = _per_state(replay, states, goal_atoms)

    segmentation = Segmentation(
        demo="demo_0",
        T=T,
        segments=(Segment(op="open", args=("wooden_cabinet_1_middle_region",), start=0, end=T - 1),),
    )
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "batch.hdf5"
        write_demo_file(
            path,
            [DemoRecord(states=states, actions=np.zeros((T, 7)), model_file=xml)] * DEMOS,
            attrs={"bddl_file_name": str(bddl)},
        )
        start = time.perf_counter()
        with DemoFile(path) as demos:
            reports = [verify(d, segmentation.model_copy(update={"demo": d.demo_id}), scene) for d in demos]
        ours_batch = time.perf_counter() - start
        assert all(r.passed for r in reports)
        checks = sum(len(s.pre) + len(s.post) for r in reports for s in r.segments) + sum(
            len(r.goal) for r in reports
        )

        from libero.libero.envs.env_wrapper import ControlEnv

        start = time.perf_counter()
        env = ControlEnv(
            bddl_file_name=str(bddl), use_camera_obs=False, has_offscreen_renderer=False, has_renderer=False
        )
        env.reset()
        libero_atoms = [
            ("close", "wooden_cabinet_1_middle_region"),
            ("open", "wooden_cabinet_1_middle_region"),
        ]
        with DemoFile(path) as demos:
            for demo in demos:
                env.env.reset_from_xml_string(demo.model_xml)
                for frame in (0, T - 1):
                    env.sim.set_state_from_flattened(demo.states_at([frame])[0])
                    env.sim.forward()
                    for atom in libero_atoms:
                        env.env._eval_predicate(list(atom))
        libero_batch = time.perf_counter() - start
        env.close()

    print(
        json.dumps(
            {
                "task": f"{SUITE}/{bddl.name}",
                "ground_atoms": len(all_atoms),
                "plan_atoms": [" ".join(a) for a in plan_atoms],
                "goal_atoms": [" ".join(a) for a in goal_atoms],
                "floor_kinematics_collision_us": round(1e6 * floor, 1),
                "kinematics_alone_us": round(1e6 * kinematics, 1),
                "ours_all_atoms_us": round(1e6 * ours_all, 1),
                "ours_plan_atoms_us": round(1e6 * ours_plan, 1),
                "ours_goal_atoms_us": round(1e6 * ours_goal, 1),
                "ratio_all_atoms_to_floor": round(ours_all / floor, 2),
                "ratio_plan_atoms_to_floor": round(ours_plan / floor, 2),
                "ratio_goal_atoms_to_floor": round(ours_goal / floor, 2),
                "target_ratio_all_atoms": 3.0,
                "target_ratio_plan_atoms": 1.5,
                "batch_demos": DEMOS,
                "batch_checks": checks,
                "ours_batch_s": round(ours_batch, 3),
                "libero_batch_s": round(libero_batch, 3),
                "speedup_batch": round(libero_batch / ours_batch, 1),
                "target_speedup": 20,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
