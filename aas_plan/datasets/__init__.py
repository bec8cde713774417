"""The atomic dataset: validated, verified segments of demonstrations, exported one segment per
demo (LIBERO/robomimic HDF5), as a JSONL manifest, as per-segment frame folders, as LeRobot
datasets (v3.0, v2.1) and as MimicGen source demos."""

from aas_plan.datasets.episodes import Episode, demo_episodes, segment_episodes
from aas_plan.datasets.export import ExportSummary, export
from aas_plan.datasets.lerobot import LeRobotError, LeRobotSummary, write_lerobot
from aas_plan.datasets.slicing import AtomicSegment, SliceResult, demo_scene, slice_file

__all__ = [
    "AtomicSegment",
    "Episode",
    "ExportSummary",
    "LeRobotError",
    "LeRobotSummary",
    "SliceResult",
    "demo_episodes",
    "demo_scene",
    "export",
    "segment_episodes",
    "slice_file",
    "write_lerobot",
]
