"""The LeRobot format itself: names, paths, features and columns, and the files of its metadata
(parquet with a pandas index, JSON lines) — what both versions' writers share."""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from aas_plan._files import atomic_target, write_text_atomic
from aas_plan._files import read_jsonl as _read_jsonl
from aas_plan.datasets.episodes import Episode
from aas_plan.datasets.stats import image_stats, numeric_stats
from aas_plan.errors import AASError

Version = Literal["v3.0", "v2.1"]
VERSIONS: tuple[Version, ...] = ("v3.0", "v2.1")
FPS = 20  # LIBERO's control rate
ROBOT_TYPE = "panda"
CHUNKS_SIZE = 1000  # files (v3.0) or episodes (v2.1) per chunk folder
DATA_FILE_MB, VIDEO_FILE_MB = 100, 200  # LeRobot's v3.0 defaults
LEDGER = "meta/aas_episodes.jsonl"

#: LIBERO's camera datasets → LeRobot's feature names (those of its LIBERO env and datasets).
IMAGE_FEATURES = {"agentview_rgb": "observation.images.image", "eye_in_hand_rgb": "observation.images.image2"}
STATE_NAMES = ["x", "y", "z", "axis_angle1", "axis_angle2", "axis_angle3", "gripper_left", "gripper_right"]
JOINT_NAMES = [f"joint_{i}" for i in range(1, 8)]
ACTION_NAMES = ["x", "y", "z", "roll", "pitch", "yaw", "gripper"]
#: The per-frame index columns LeRobot adds to every dataset (after the features).
INDEX_FEATURES = ("timestamp", "frame_index", "episode_index", "index", "task_index")

V30_DATA = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
V30_VIDEO = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
V30_EPISODES = "meta/episodes/chunk-000/file-000.parquet"
V21_DATA = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
V21_VIDEO = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"


class LeRobotError(AASError, ValueError):
    """The dataset folder holds something this writer cannot add to (another version, other
    cameras), or an episode lacks what the dataset needs."""


def features(cameras: dict[str, tuple[int, ...]], version: Version) -> dict[str, dict[str, Any]]:
    """``info.json``'s features for a dataset with these cameras (feature → (H, W, C))."""
    out: dict[str, dict[str, Any]] = {
        key: {"dtype": "video", "shape": list(shape), "names": ["height", "width", "channels"]}
        for key, shape in cameras.items()
    }
    out["observation.state"] = {"dtype": "float32", "shape": [8], "names": STATE_NAMES}
    out["observation.states.joint_state"] = {"dtype": "float32", "shape": [7], "names": JOINT_NAMES}
    out["action"] = {"dtype": "float32", "shape": [7], "names": ACTION_NAMES}
    out["subtask_index"] = {"dtype": "int64", "shape": [1], "names": None}
    if version == "v3.0":
        for column in ("language_persistent", "language_events"):
            out[column] = {"dtype": "language", "shape": [1], "names": None}
    out["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
    for name in INDEX_FEATURES[1:]:
        out[name] = {"dtype": "int64", "shape": [1], "names": None}
    return out


def arrow() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise LeRobotError("LeRobot datasets need pyarrow: pip install 'aas_plan[lerobot]'") from None
    return pa, pq


def vectors(pa: Any, values: np.ndarray) -> Any:
    values = np.asarray(values, dtype=np.float32)
    return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), values.shape[1])


def language_types(pa: Any) -> tuple[Any, Any]:
    """LeRobot's row structs (``lerobot.datasets.language``), ``tool_calls`` as JSON text."""
    common = [pa.field("role", pa.string(), nullable=False), pa.field("content", pa.string())]
    common.append(pa.field("style", pa.string()))
    tail = [pa.field("camera", pa.string()), pa.field("tool_calls", pa.list_(pa.string()))]
    persistent = pa.struct([*common, pa.field("timestamp", pa.float32(), nullable=False), *tail])
    return pa.list_(persistent), pa.list_(pa.struct([*common, *tail]))


def episode_table(
    ep: Episode,
    arrays: dict[str, np.ndarray],
    first: int,
    index: int,
    tasks: dict[str, int],
    subtasks: dict[str, int],
    fps: int,
    version: Version,
) -> Any:
    """One episode's frames as a table, in the features' order (videos have no column)."""
    pa, _ = arrow()
    n = ep.length
    frame = np.arange(n, dtype=np.int64)
    texts = ep.subtask_per_frame()
    columns: dict[str, Any] = {
        "observation.state": vectors(pa, np.hstack([arrays["ee_states"], arrays["gripper_states"]])),
        "observation.states.joint_state": vectors(pa, arrays["joint_states"]),
        "action": vectors(pa, arrays["actions"]),
        "subtask_index": pa.array(np.array([subtasks[t] for t in texts], dtype=np.int64)),
    }
    if version == "v3.0":
        persistent_type, events_type = language_types(pa)
        rows = [
            {
                "role": "assistant",
                "content": text,
                "style": "subtask",
                "timestamp": start / fps,
                "camera": None,
                "tool_calls": None,
            }
            for start, text in ep.subtasks
        ]
        columns["language_persistent"] = pa.array([rows] * n, type=persistent_type)
        columns["language_events"] = pa.array([[]] * n, type=events_type)
    columns["timestamp"] = pa.array((frame / fps).astype(np.float32))
    columns["frame_index"] = pa.array(frame)
    columns["episode_index"] = pa.array(np.full(n, first, dtype=np.int64))
    columns["index"] = pa.array(index + frame)
    columns["task_index"] = pa.array(np.full(n, tasks[ep.task], dtype=np.int64))
    return pa.table(columns)


def episode_stats(table: Any, images: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
    """An episode's statistics: every numeric column's (in one pass over all their dimensions),
    and each camera's."""
    pa, _ = arrow()
    parts: dict[str, np.ndarray] = {}
    for name in table.column_names:
        column = table.column(name).combine_chunks()
        if pa.types.is_fixed_size_list(column.type):
            parts[name] = np.asarray(column.flatten()).reshape(len(column), -1)
        elif pa.types.is_integer(column.type) or pa.types.is_floating(column.type):
            parts[name] = column.to_numpy().reshape(len(column), 1)
    together = numeric_stats(np.hstack(list(parts.values())))
    out: dict[str, dict[str, np.ndarray]] = {}
    at = 0
    for name, values in parts.items():
        width = values.shape[1]
        out[name] = {k: v if k == "count" else v[at : at + width] for k, v in together.items()}
        at += width
    out.update({key: image_stats(frames) for key, frames in images.items()})
    return out


class FileIndex:
    """Chunk and file indices that advance (v3.0): file-000 … file-999, then the next chunk."""

    def __init__(self, chunk: int = 0, file: int = -1) -> None:
        self.chunk, self.file = chunk, file

    def next(self) -> tuple[int, int]:
        self.file += 1
        if self.file >= CHUNKS_SIZE:
            self.chunk, self.file = self.chunk + 1, 0
        return self.chunk, self.file


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """A dataset's JSON-lines file (``meta/*.jsonl``); a bad line is a `LeRobotError` naming it."""
    return _read_jsonl(path, LeRobotError)


def write_jsonl(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    write_text_atomic(path, "".join(json.dumps(r) + "\n" for r in rows))


def write_indexed(path: Path, name: str, strings: Sequence[str]) -> None:
    """``meta/tasks.parquet`` (or ``subtasks``): column ``<name>_index``, and the strings as the
    pandas index ``<name>`` that LeRobot reads them by (``tasks.iloc[i].name``)."""
    pa, pq = arrow()
    table = pa.table(
        {
            f"{name}_index": pa.array(range(len(strings)), type=pa.int64()),
            name: pa.array(strings, pa.string()),
        }
    )
    pandas = {
        "index_columns": [name],
        "column_indexes": [],
        "columns": [
            {
                "name": f"{name}_index",
                "field_name": f"{name}_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": name,
                "field_name": name,
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],
        "attributes": {},
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0",
    }
    table = table.replace_schema_metadata({b"pandas": json.dumps(pandas).encode()})
    with atomic_target(path) as tmp:
        pq.write_table(table, tmp)


def write_parquet(path: Path, tables: Sequence[Any]) -> None:
    """Tables as one parquet file, one row group each (LeRobot reads episode i as row group i)."""
    _, pq = arrow()
    with atomic_target(path) as tmp, pq.ParquetWriter(tmp, tables[0].schema) as writer:
        for table in tables:
            writer.write_table(table, row_group_size=max(len(table), 1))
