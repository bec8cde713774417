"""Real LIBERO scenes (the ``libero`` extra): an env built without rendering, reset, and
rebuilt from its saved XML the way LIBERO's recorders do, so its states replay exactly."""

from __future__ import annotations

import logging
import os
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


def recording_env(bddl: str | os.PathLike[str], seed: int = 0) -> tuple[Any, str]:
    """``(env, xml)``: a LIBERO ``ControlEnv`` for the task, reset with ``seed``, then rebuilt
    from the XML saved after that reset with the reset state restored (LIBERO's
    DataCollectionWrapper does the same), so recorded states and ``xml`` belong together."""
    env = control_env(bddl, use_camera_obs=False, has_offscreen_renderer=False, has_renderer=False)
    env.seed(seed)
    env.reset()
    xml = env.sim.model.get_xml()
    state = env.sim.get_state().flatten()
    env.env.reset_from_xml_string(xml)
    env.sim.set_state_from_flattened(state)
    env.sim.forward()
    return env, xml
