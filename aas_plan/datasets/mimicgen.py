"""MimicGen source demos: whole demos annotated per subtask with the ``datagen_info`` MimicGen's
``prepare_src_dataset`` would write — from the planner-aligned, verified segmentation and the
replayed states, which LIBERO's BDDL files cannot give MimicGen on their own.

Per demo, ``data/demo_i/datagen_info/``:

- ``subtask_term_signals/<op>_<n>`` (T,): 0, then 1 from the step's last frame on — MimicGen's
  ``parse_source_dataset`` ends a subtask just after the first 1, so its subtask is exactly the
  step's frames and the next begins where the next step does; one per step but the last, which
  ends the demo;
  names number each operator's steps (``pick_1``, ``place_in_1``, ``pick_2`` …), and the data
  group's ``subtasks`` attribute maps each name to its step;
- ``object_poses/<object>`` (T, 4, 4): each movable object's root body pose;
- ``eef_pose`` (T, 4, 4): the OSC controller's frame, the grip site;
- ``target_pose`` (T, 4, 4): the pose each OSC_POSE delta action asks for (position delta × 0.05 m,
  rotation delta × 0.5 rad, robosuite's OSC output limits);
- ``gripper_action`` (T, 1).
"""

from __future__ import annotations

import json
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path

import h5py
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from aas_plan._files import atomic_target
from aas_plan.bddl.model import Scene
from aas_plan.planning.result import Plan
from aas_plan.segments.model import Segmentation, SegmentationError
from aas_plan.sim.assets import compile_model
from aas_plan.sim.demos import Demo, DemoFile, demo_order
from aas_plan.sim.proprio import EEF_SITE, kinematics

MAX_DPOS, MAX_DROT = 0.05, 0.5  # robosuite's OSC_POSE output limits: an action of 1 is this much


def subtask_names(plan: Plan) -> list[str]:
    """``<op>_<n>`` for each step, n counting that operator's steps from 1."""
    seen: Counter[str] = Counter()
    names = []
    for step in plan.steps:
        seen[step.op] += 1
        names.append(f"{step.op}_{seen[step.op]}")
    return names


def _poses(positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    out = np.zeros((len(positions), 4, 4))
    out[:, :3, :3], out[:, :3, 3], out[:, 3, 3] = rotations, positions, 1.0
    return out


def datagen_info(demo: Demo, segmentation: Segmentation, scene: Scene, plan: Plan) -> dict[str, np.ndarray]:
    """The ``datagen_info`` datasets of one demo (by path under its group), as described above."""
    if segmentation.T != demo.T or len(segmentation.segments) != len(plan.steps):
        raise SegmentationError(
            f"{demo.file}: {demo.demo_id}: the segmentation ({len(segmentation.segments)} steps,"
            f" T={segmentation.T}) is not one of this demo ({demo.T} frames) and plan ({len(plan)} steps)"
        )
    model = compile_model(demo.model_xml)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, EEF_SITE)
    bodies = {}
    for name in scene.objects:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{name}_main")
        body = body if body >= 0 else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body >= 0:
            bodies[name] = body
    index = np.array(list(bodies.values()), dtype=int)
    T = demo.T
    eef_pos, eef_rot = np.zeros((T, 3)), np.zeros((T, 3, 3))
    obj_pos, obj_rot = np.zeros((T, len(index), 3)), np.zeros((T, len(index), 3, 3))
    for t, data in enumerate(kinematics(model, np.asarray(demo.states))):
        eef_pos[t], eef_rot[t] = data.site_xpos[site], data.site_xmat[site].reshape(3, 3)
        obj_pos[t], obj_rot[t] = data.xpos[index], data.xmat[index].reshape(-1, 3, 3)
    eef = _poses(eef_pos, eef_rot)
    objects = {name: _poses(obj_pos[:, i], obj_rot[:, i]) for i, name in enumerate(bodies)}
    actions = np.asarray(demo.dataset("actions"), dtype=float)
    turn = Rotation.from_rotvec(actions[:, 3:6] * MAX_DROT).as_matrix()
    target = _poses(eef[:, :3, 3] + actions[:, :3] * MAX_DPOS, turn @ eef[:, :3, :3])
    out = {"eef_pose": eef, "target_pose": target, "gripper_action": actions[:, 6:7]}
    out.update({f"object_poses/{name}": poses for name, poses in objects.items()})
    for name, step in zip(subtask_names(plan), segmentation.segments[:-1], strict=False):
        signal = np.zeros(T, dtype=np.int64)
        signal[step.end :] = 1
        out[f"subtask_term_signals/{name}"] = signal
    return out


def write_mimicgen(
    source: str | os.PathLike[str],
    out: str | os.PathLike[str],
    segmentations: Mapping[str, Segmentation],
    scene: Scene,
    plan: Plan,
    env_interface: str | None = None,
) -> Path:
    """The demos of ``source`` that have a segmentation (by demo id), copied whole into ``out``
    (atomically) with their ``datagen_info``; the data group keeps the source's attributes
    (``env_args``, ``bddl_file_name`` …) and gains ``subtasks`` (JSON: name → step). Each
    ``datagen_info`` names the MimicGen environment interface to generate with
    (``env_interface_name``: ``env_interface``, by default ``MG_<problem>``, a class the user
    registers for the LIBERO scene; ``env_interface_type``: ``robosuite``), as MimicGen reads it."""
    names: Sequence[str] = subtask_names(plan)
    with (
        DemoFile(source) as demos,
        h5py.File(source, "r") as raw,
        atomic_target(out) as tmp,
        h5py.File(tmp, "w") as h5,
    ):
        data = h5.create_group("data")
        for key, value in raw["data"].attrs.items():
            data.attrs[key] = value
        total = 0
        ordered = sorted(segmentations.items(), key=lambda item: demo_order(item[0]))
        for k, (demo_id, segmentation) in enumerate(ordered):
            group = f"demo_{k}"
            raw.copy(raw["data"][demo_id], data, name=group)
            data[group].attrs["source_demo"] = demo_id
            for path, values in datagen_info(demos[demo_id], segmentation, scene, plan).items():
                data.create_dataset(f"{group}/datagen_info/{path}", data=values)
            info = data[f"{group}/datagen_info"]
            info.attrs["env_interface_name"] = env_interface or f"MG_{scene.problem}"
            info.attrs["env_interface_type"] = "robosuite"
            total += demos[demo_id].T
        data.attrs["num_demos"] = len(segmentations)
        data.attrs["total"] = total
        data.attrs["subtasks"] = json.dumps(dict(zip(names, map(str, plan.steps), strict=True)))
    return Path(out)
