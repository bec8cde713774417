"""MuJoCo replay: LIBERO demonstration files, asset remapping, and LIBERO's predicates on plain mujoco."""

from aas_plan.sim.assets import SimError, compile_model, remap_assets
from aas_plan.sim.demos import Demo, DemoFile, DemoFileError, DemoRecord, write_demo_file
from aas_plan.sim.replay import Replay, TruthTable

__all__ = [
    "Demo",
    "DemoFile",
    "DemoFileError",
    "DemoRecord",
    "Replay",
    "SimError",
    "TruthTable",
    "compile_model",
    "remap_assets",
    "write_demo_file",
]
