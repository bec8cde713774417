"""LeRobot datasets written directly with pyarrow and PyAV (no torch, no ``lerobot`` import):
v3.0 (``data/chunk-XXX/file-YYY.parquet``, one mp4 per camera shared by many episodes,
``meta/episodes/`` with each episode's offsets) or v2.1 (one parquet and one mp4 per episode,
``meta/*.jsonl``). Features follow LeRobot's LIBERO datasets: ``observation.state`` (eef
position, axis-angle, gripper), ``action``, ``observation.images.image`` / ``image2`` (agentview
and wrist, turned 180° as LeRobot's LIBERO env turns them). Subtask language goes per frame in
``subtask_index`` (+ ``meta/subtasks``) and, in v3.0, in ``language_persistent`` rows of style
``subtask``. Resumable: ``meta/aas_episodes.jsonl`` lists what is in, is written last, and a
re-run adds only episodes it lacks; every file is written to a temp name and renamed."""

from aas_plan.datasets.lerobot.layout import FPS, IMAGE_FEATURES, VERSIONS, LeRobotError, Version, features
from aas_plan.datasets.lerobot.write import LeRobotSummary, write_lerobot

__all__ = [
    "FPS",
    "IMAGE_FEATURES",
    "VERSIONS",
    "LeRobotError",
    "LeRobotSummary",
    "Version",
    "features",
    "write_lerobot",
]
