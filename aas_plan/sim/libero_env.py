"""Real LIBERO scenes (the ``libero`` extra): an env built without rendering, reset, and
rebuilt from its saved XML the way LIBERO's recorders do, so its states replay exactly."""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from typing import Any


def control_env(bddl: str | os.PathLike[str], **kwargs: Any) -> Any:
    """LIBERO's ``ControlEnv`` for a task (keyword arguments as LIBERO takes them), imported
    without robosuite's notes that it has no private macro file (it needs none here)."""
    noisy = logging.getLogger("robosuite_logs")
    was = noisy.disabled
    noisy.disabled = True
    try:
        from libero.libero.envs.env_wrapper import ControlEnv
    except ImportError as err:
        raise ImportError("real LIBERO scenes need the libero extra: pip install 'aas_plan[libero]'") from err
    finally:
        noisy.disabled = was
    return ControlEnv(bddl_file_name=os.fspath(bddl), **kwargs)


def libero_env(
    bddl: str | os.PathLike[str],
    *,
    cameras: Sequence[str] = (),
    size: int = 128,
    observables: bool = True,
) -> Any:
    """A LIBERO env for a task, built the one way this package builds them: rendering only the
    ``cameras`` asked for (``size`` pixels square), no hard reset (LIBERO's reset moves the
    fixtures in the live model, and the XML saved after it records where; a recompile per reset
    would cost ~0.5 s and change nothing), and with ``observables=False`` robosuite's
    observables off but the cameras' images (`quiet_observables`)."""
    kwargs: dict[str, Any] = {
        "use_camera_obs": bool(cameras),
        "has_offscreen_renderer": bool(cameras),
        "has_renderer": False,
        "hard_reset": False,
    }
    if cameras:
        kwargs.update(camera_names=list(cameras), camera_heights=size, camera_widths=size)
    env = control_env(bddl, **kwargs)
    if not observables:
        quiet_observables(env, keep=[f"{camera}_image" for camera in cameras])
    return env


def quiet_observables(env: Any, keep: Sequence[str] = ()) -> None:
    """Turn off robosuite's observables but ``keep``: it updates each of them on every one of a
    step's 25 physics substeps (~8 % of a step), and generation reads none of them but the camera
    images (the low-dim datasets come from the states, `proprio`). The physics is the same."""
    for name in env.env.observation_names:
        if name not in keep:
            env.env.modify_observable(name, "enabled", False)


def recording_env(bddl: str | os.PathLike[str], seed: int = 0) -> tuple[Any, str]:
    """``(env, xml)``: a LIBERO ``ControlEnv`` for the task, reset with ``seed``, then rebuilt
    from the XML saved after that reset with the reset state restored (LIBERO's
    DataCollectionWrapper does the same), so recorded states and ``xml`` belong together. Built
    by `libero_env` (no recompile at the reset), with robosuite's observables on."""
    env = libero_env(bddl)
    env.seed(seed)
    env.reset()
    xml = env.sim.model.get_xml()
    state = env.sim.get_state().flatten()
    env.env.reset_from_xml_string(xml)
    env.sim.set_state_from_flattened(state)
    env.sim.forward()
    return env, xml
