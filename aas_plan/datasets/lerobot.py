"""LeRobot datasets written directly with pyarrow and PyAV (no torch, no ``lerobot`` import):
v3.0 (``data/chunk-XXX/file-YYY.parquet``, one mp4 per camera shared by many episodes,
``meta/episodes/`` with each episode's offsets) or v2.1 (one parquet and one mp4 per episode,
``meta/*.jsonl``). Features follow LeRobot's LIBERO datasets: ``observation.state`` (eef
position, axis-angle, gripper), ``action``, ``observation.images.image`` / ``image2`` (agentview
and wrist, turned 180° as LeRobot's LIBERO env turns them). Subtask language goes per frame in
``subtask_index`` (+ ``meta/subtasks``) and, in v3.0, in ``language_persistent`` rows of style
``subtask``. Resumable: ``meta/aas_episodes.jsonl`` lists what is in, is written last, and a
re-run adds only episodes it lacks; every file is written to a temp name and renamed."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from aas_plan._files import PendingFile, write_text_atomic
from aas_plan.datasets.episodes import Episode, cameras_of, frames
from aas_plan.datasets.stats import image_stats, numeric_stats, pooled, to_lists
from aas_plan.datasets.video import VideoCodec, VideoWriter, video_info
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


@dataclass(frozen=True)
class LeRobotSummary:
    """What one `write_lerobot` call did."""

    root: Path
    version: str
    written: int  # episodes added
    already_there: int
    episodes: int  # in the dataset now
    frames: int
    video_frames: int = 0  # encoded in this call, all cameras
    video_seconds: float = 0.0  # spent encoding them

    @property
    def encode_rate(self) -> float:
        """Video frames encoded per second of encoding."""
        return self.video_frames / self.video_seconds if self.video_seconds else 0.0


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


def _pa() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise LeRobotError("LeRobot datasets need pyarrow: pip install 'aas_plan[lerobot]'") from None
    return pa, pq


def _vectors(pa: Any, values: np.ndarray) -> Any:
    values = np.asarray(values, dtype=np.float32)
    return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), values.shape[1])


def _language_types(pa: Any) -> tuple[Any, Any]:
    """LeRobot's row structs (``lerobot.datasets.language``), ``tool_calls`` as JSON text."""
    common = [pa.field("role", pa.string(), nullable=False), pa.field("content", pa.string())]
    common.append(pa.field("style", pa.string()))
    tail = [pa.field("camera", pa.string()), pa.field("tool_calls", pa.list_(pa.string()))]
    persistent = pa.struct([*common, pa.field("timestamp", pa.float32(), nullable=False), *tail])
    return pa.list_(persistent), pa.list_(pa.struct([*common, *tail]))


def _table(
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
    pa, _ = _pa()
    n = ep.length
    frame = np.arange(n, dtype=np.int64)
    texts = ep.subtask_per_frame()
    columns: dict[str, Any] = {
        "observation.state": _vectors(pa, np.hstack([arrays["ee_states"], arrays["gripper_states"]])),
        "observation.states.joint_state": _vectors(pa, arrays["joint_states"]),
        "action": _vectors(pa, arrays["actions"]),
        "subtask_index": pa.array(np.array([subtasks[t] for t in texts], dtype=np.int64)),
    }
    if version == "v3.0":
        persistent_type, events_type = _language_types(pa)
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


def _episode_stats(table: Any, images: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
    """An episode's statistics: every numeric column's, and each camera's."""
    pa, _ = _pa()
    out = {}
    for name in table.column_names:
        column = table.column(name).combine_chunks()
        if pa.types.is_fixed_size_list(column.type):
            out[name] = numeric_stats(np.asarray(column.flatten()).reshape(len(column), -1))
        elif pa.types.is_integer(column.type) or pa.types.is_floating(column.type):
            out[name] = numeric_stats(column.to_numpy())
    out.update({key: image_stats(frames) for key, frames in images.items()})
    return out


class _Files:
    """Chunk and file indices that advance (v3.0): file-000 … file-999, then the next chunk."""

    def __init__(self, chunk: int = 0, file: int = -1) -> None:
        self.chunk, self.file = chunk, file

    def next(self) -> tuple[int, int]:
        self.file += 1
        if self.file >= CHUNKS_SIZE:
            self.chunk, self.file = self.chunk + 1, 0
        return self.chunk, self.file


def _read_jsonl(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    rows = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if line.strip():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError as err:
                raise LeRobotError(f"{path}:{number}:{err.colno}: not a JSON line ({err.msg})") from None
    return rows


def _write_jsonl(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    write_text_atomic(path, "".join(json.dumps(r) + "\n" for r in rows))


def _indexed_parquet(path: Path, name: str, strings: Sequence[str]) -> None:
    """``meta/tasks.parquet`` (or ``subtasks``): column ``<name>_index``, and the strings as the
    pandas index ``<name>`` that LeRobot reads them by (``tasks.iloc[i].name``)."""
    pa, pq = _pa()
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
    pending = PendingFile(path)
    try:
        pq.write_table(table, pending.tmp)
    except BaseException:
        pending.discard()
        raise
    pending.commit()


def _write_parquet(path: Path, tables: Sequence[Any]) -> None:
    """Tables as one parquet file, one row group each (LeRobot reads episode i as row group i)."""
    _, pq = _pa()
    pending = PendingFile(path)
    try:
        with pq.ParquetWriter(pending.tmp, tables[0].schema) as writer:
            for table in tables:
                writer.write_table(table, row_group_size=max(len(table), 1))
    except BaseException:
        pending.discard()
        raise
    pending.commit()


def write_lerobot(
    episodes: Iterable[Episode],
    out: str | os.PathLike[str],
    version: Version = "v3.0",
    fps: int = FPS,
    codec: VideoCodec | None = None,
    data_file_mb: float = DATA_FILE_MB,
    video_file_mb: float = VIDEO_FILE_MB,
    progress: Callable[[Episode], None] | None = None,
) -> LeRobotSummary:
    """Add ``episodes`` to the LeRobot dataset in folder ``out`` (created if missing; one it
    already holds, by key, is skipped). Cameras are those every episode's demo records; each
    becomes a video feature. ``data_file_mb`` / ``video_file_mb`` bound a v3.0 file's size."""
    if version not in VERSIONS:
        raise LeRobotError(f"unknown LeRobot version {version!r}: expected one of {', '.join(VERSIONS)}")
    root = Path(out)
    ledger = _read_jsonl(root / LEDGER)
    info = json.loads((root / "meta/info.json").read_text(encoding="utf-8")) if ledger else None
    if info is not None and info.get("codebase_version") != version:
        raise LeRobotError(
            f"{root}: holds a LeRobot {info.get('codebase_version')} dataset;"
            f" write {version} to another folder"
        )
    done = {str(r["key"]) for r in ledger}
    episodes = list(episodes)
    todo, seen = [], 0
    for ep in episodes:
        if ep.key in done:
            seen += 1
        else:
            todo.append(ep)
            done.add(ep.key)
    total_frames = sum(int(r["length"]) for r in ledger)
    if not todo:
        return LeRobotSummary(root, version, 0, seen, len(ledger), total_frames)
    per_file = cameras_of(todo)
    have = sorted(set.intersection(*(set(c) for c in per_file.values())), key=list(IMAGE_FEATURES).index)
    lacking = [f for f, c in per_file.items() if set(c) != set().union(*per_file.values())]
    if lacking:
        raise LeRobotError(
            f"{lacking[0]}: records cameras {list(per_file[lacking[0]]) or 'none'}, other files"
            f" {sorted(set().union(*per_file.values()))}: a dataset's videos must exist for every episode"
            " (generate --images records both)"
        )
    if info is not None:
        cams = [c for c, key in IMAGE_FEATURES.items() if key in info["features"]]
        if not set(cams) <= set(have):
            raise LeRobotError(
                f"{root}: the dataset has videos of {cams}; the new episodes' demos only {list(have)}"
            )
    else:
        cams = list(have)
    writer = (_V30 if version == "v3.0" else _V21)(root, fps, codec or VideoCodec(), cams, ledger, info)
    writer.data_bytes, writer.video_bytes = data_file_mb * 2**20, video_file_mb * 2**20
    writer.add(todo, progress)
    writer.finish()
    _write_jsonl(root / LEDGER, writer.ledger)  # last: what it lists is in the dataset
    return LeRobotSummary(
        root,
        version,
        len(todo),
        seen,
        len(writer.ledger),
        writer.total_frames,
        writer.video_frames,
        writer.video_seconds,
    )


class _Writer:
    """What both versions share: tasks, subtasks, episode stats, the ledger, and info.json."""

    def __init__(
        self,
        root: Path,
        fps: int,
        codec: VideoCodec,
        cams: list[str],
        ledger: list[dict[str, Any]],
        info: dict[str, Any] | None,
    ) -> None:
        self.root, self.fps, self.codec, self.cams = root, fps, codec, cams
        self.ledger = list(ledger)
        self.version: Version = "v3.0"
        self.first = len(ledger)
        self.total_frames = sum(int(r["length"]) for r in ledger)
        self.tasks: dict[str, int] = {}
        self.subtasks: dict[str, int] = {}
        self.shapes: dict[str, tuple[int, ...]] = {}
        self.video_info: dict[str, dict[str, Any]] = {}
        known = info["features"] if info is not None else {}
        for key in (IMAGE_FEATURES[c] for c in cams if IMAGE_FEATURES[c] in known):
            self.shapes[key] = tuple(known[key]["shape"])
            self.video_info[key] = known[key].get("info", {})
        self.stats: list[dict[str, Any]] = []  # per episode, in order
        self.video_frames, self.video_seconds = 0, 0.0
        self.data_bytes = self.video_bytes = 0.0

    def _index(self, mapping: dict[str, int], text: str) -> int:
        return mapping.setdefault(text, len(mapping))

    def _prepare(self, ep: Episode, arrays: dict[str, np.ndarray]) -> tuple[Any, dict[str, np.ndarray]]:
        """The episode's table and its images (turned 180°, LeRobot's LIBERO orientation)."""
        self._index(self.tasks, ep.task)
        for _, text in ep.subtasks:
            self._index(self.subtasks, text)
        images = {IMAGE_FEATURES[c]: np.ascontiguousarray(arrays[c][:, ::-1, ::-1]) for c in self.cams}
        for key, pictures in images.items():
            shape = tuple(pictures.shape[1:])
            if self.shapes.setdefault(key, shape) != shape:
                raise LeRobotError(
                    f"{ep.source}: {ep.demo}: {key} is {shape}, the dataset's {self.shapes[key]}"
                )
        episode = len(self.ledger)
        table = _table(
            ep, arrays, episode, self.total_frames, self.tasks, self.subtasks, self.fps, self.version
        )
        return table, images

    def _done(self, ep: Episode, table: Any, images: dict[str, np.ndarray]) -> dict[str, Any]:
        stats = _episode_stats(table, images)
        self.stats.append(stats)
        index = len(self.ledger)
        self.ledger.append(
            {
                "episode_index": index,
                **ep.record,
                "key": ep.key,
                "length": ep.length,
                "task": ep.task,
                "subtasks": [list(s) for s in ep.subtasks],
            }
        )
        self.total_frames += ep.length
        return stats

    def _info(self, extra: dict[str, Any]) -> dict[str, Any]:
        feats = features(self.shapes, self.version)
        for key in self.shapes:
            feats[key]["info"] = self.video_info.get(key, {})
        return {
            "codebase_version": self.version,
            "robot_type": ROBOT_TYPE,
            "total_episodes": len(self.ledger),
            "total_frames": self.total_frames,
            "total_tasks": len(self.tasks),
            "chunks_size": CHUNKS_SIZE,
            "fps": self.fps,
            "splits": {"train": f"0:{len(self.ledger)}"},
            **extra,
            "features": feats,
        }


class _V30(_Writer):
    """v3.0: episodes appended into new data and video files after the dataset's own."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.version = "v3.0"
        self.rows: list[dict[str, Any]] = []
        self.data_files, self.video_files = _Files(), {IMAGE_FEATURES[c]: _Files() for c in self.cams}
        path = self.root / V30_EPISODES
        if self.ledger and path.exists():
            _, pq = _pa()
            self.rows = [r for r in pq.read_table(path).to_pylist() if r["episode_index"] < self.first]
            for row in self.rows:
                self.stats.append(_stats_of_row(row))
                self.data_files = _later(self.data_files, row["data/chunk_index"], row["data/file_index"])
                for key in self.video_files:
                    self.video_files[key] = _later(
                        self.video_files[key],
                        row[f"videos/{key}/chunk_index"],
                        row[f"videos/{key}/file_index"],
                    )
        tasks_path, subtasks_path = self.root / "meta/tasks.parquet", self.root / "meta/subtasks.parquet"
        if self.ledger:
            _, pq = _pa()
            for mapping, file, name in (
                (self.tasks, tasks_path, "task"),
                (self.subtasks, subtasks_path, "subtask"),
            ):
                for row in sorted(pq.read_table(file).to_pylist(), key=lambda r: r[f"{name}_index"]):
                    mapping[row[name]] = row[f"{name}_index"]
        self._clean()

    def _clean(self) -> None:
        """Remove data and video files no committed episode points at (a stopped run's)."""
        keep = {self.root / V30_EPISODES}
        for row in self.rows:
            keep.add(
                self.root
                / V30_DATA.format(chunk_index=row["data/chunk_index"], file_index=row["data/file_index"])
            )
            for key in self.video_files:
                keep.add(
                    self.root
                    / V30_VIDEO.format(
                        video_key=key,
                        chunk_index=row[f"videos/{key}/chunk_index"],
                        file_index=row[f"videos/{key}/file_index"],
                    )
                )
        for folder in ("data", "videos"):
            for path in (self.root / folder).rglob("*") if (self.root / folder).exists() else ():
                if path.is_file() and path not in keep:
                    path.unlink()

    def add(self, todo: list[Episode], progress: Callable[[Episode], None] | None) -> None:
        tables: list[Any] = []
        data_at = self.data_files.next()
        size = 0
        videos: dict[str, VideoWriter] = {}
        video_at: dict[str, tuple[int, int]] = {}
        try:
            for ep, arrays in frames(todo):
                table, images = self._prepare(ep, arrays)
                if tables and size + table.nbytes > self.data_bytes:
                    self._flush(tables, data_at)
                    tables, size, data_at = [], 0, self.data_files.next()
                row: dict[str, Any] = {
                    "episode_index": len(self.ledger),
                    "tasks": [ep.task],
                    "length": ep.length,
                    "data/chunk_index": data_at[0],
                    "data/file_index": data_at[1],
                    "dataset_from_index": self.total_frames,
                    "dataset_to_index": self.total_frames + ep.length,
                }
                for key, pictures in images.items():
                    writer = videos.get(key)
                    if writer is not None and writer.bytes > self.video_bytes:
                        self._close_video(key, writer)
                        writer = None
                    if writer is None:
                        video_at[key] = self.video_files[key].next()
                        chunk, file = video_at[key]
                        writer = videos[key] = VideoWriter(
                            self.root / V30_VIDEO.format(video_key=key, chunk_index=chunk, file_index=file),
                            self.fps,
                            self.codec,
                        )
                    began = time.perf_counter()
                    row[f"videos/{key}/chunk_index"], row[f"videos/{key}/file_index"] = video_at[key]
                    row[f"videos/{key}/from_timestamp"] = writer.frames / self.fps
                    writer.add(pictures)
                    row[f"videos/{key}/to_timestamp"] = writer.frames / self.fps
                    self.video_seconds += time.perf_counter() - began
                    self.video_frames += len(pictures)
                tables.append(table)
                size += table.nbytes
                stats = self._done(ep, table, images)
                row.update(
                    {f"stats/{f}/{k}": np.asarray(v).tolist() for f, s in stats.items() for k, v in s.items()}
                )
                row["meta/episodes/chunk_index"], row["meta/episodes/file_index"] = 0, 0
                self.rows.append(row)
                if progress:
                    progress(ep)
            self._flush(tables, data_at)
            for key, writer in videos.items():
                self._close_video(key, writer)
            videos.clear()
        finally:
            for writer in videos.values():
                writer.abort()

    def _close_video(self, key: str, writer: VideoWriter) -> None:
        began = time.perf_counter()
        path = writer.close()
        self.video_seconds += time.perf_counter() - began
        self.video_info[key] = {**video_info(path), **self.codec.info()}

    def _flush(self, tables: list[Any], at: tuple[int, int]) -> None:
        if tables:
            _write_parquet(self.root / V30_DATA.format(chunk_index=at[0], file_index=at[1]), tables)

    def finish(self) -> None:
        pa, pq = _pa()
        _indexed_parquet(self.root / "meta/tasks.parquet", "task", list(self.tasks))
        _indexed_parquet(self.root / "meta/subtasks.parquet", "subtask", list(self.subtasks))
        pending = PendingFile(self.root / V30_EPISODES)
        try:
            pq.write_table(pa.Table.from_pylist(self.rows), pending.tmp)
        except BaseException:
            pending.discard()
            raise
        pending.commit()
        write_text_atomic(self.root / "meta/stats.json", json.dumps(to_lists(pooled(self.stats)), indent=1))
        extra = {
            "data_files_size_in_mb": round(self.data_bytes / 2**20, 3),
            "video_files_size_in_mb": round(self.video_bytes / 2**20, 3),
            "data_path": V30_DATA,
            "video_path": V30_VIDEO if self.cams else None,
        }
        write_text_atomic(self.root / "meta/info.json", json.dumps(self._info(extra), indent=4))


def _later(files: _Files, chunk: int, file: int) -> _Files:
    return files if (files.chunk, files.file) >= (chunk, file) else _Files(chunk, file)


def _stats_of_row(row: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """An episode's statistics back from its ``stats/<feature>/<stat>`` columns."""
    out: dict[str, dict[str, Any]] = {}
    for column, value in row.items():
        if column.startswith("stats/"):
            feature, stat = column[len("stats/") :].rsplit("/", 1)
            out.setdefault(feature, {})[stat] = np.asarray(value)
    return out


class _V21(_Writer):
    """v2.1: one parquet and one mp4 (per camera) per episode; ``meta/*.jsonl``."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.version = "v2.1"
        meta = self.root / "meta"
        self.episodes = [r for r in _read_jsonl(meta / "episodes.jsonl") if r["episode_index"] < self.first]
        self.stats = [
            {f: {k: np.asarray(v) for k, v in s.items()} for f, s in r["stats"].items()}
            for r in _read_jsonl(meta / "episodes_stats.jsonl")
            if r["episode_index"] < self.first
        ]
        for mapping, file, name in (
            (self.tasks, "tasks.jsonl", "task"),
            (self.subtasks, "subtasks.jsonl", "subtask"),
        ):
            for row in sorted(_read_jsonl(meta / file), key=lambda r: r[f"{name}_index"]):
                mapping[row[name]] = row[f"{name}_index"]
        for folder in ("data", "videos"):  # a stopped run's files, past the committed episodes
            for path in (self.root / folder).rglob("episode_*") if (self.root / folder).exists() else ():
                if int(path.stem.rsplit("_", 1)[-1]) >= self.first:
                    path.unlink()

    def add(self, todo: list[Episode], progress: Callable[[Episode], None] | None) -> None:
        for ep, arrays in frames(todo):
            table, images = self._prepare(ep, arrays)
            index = len(self.ledger)
            chunk = index // CHUNKS_SIZE
            for key, pictures in images.items():
                began = time.perf_counter()
                writer = VideoWriter(
                    self.root / V21_VIDEO.format(episode_chunk=chunk, video_key=key, episode_index=index),
                    self.fps,
                    self.codec,
                )
                try:
                    writer.add(pictures)
                    path = writer.close()
                except BaseException:
                    writer.abort()
                    raise
                self.video_seconds += time.perf_counter() - began
                self.video_frames += len(pictures)
                self.video_info[key] = {**video_info(path), **self.codec.info()}
            _write_parquet(self.root / V21_DATA.format(episode_chunk=chunk, episode_index=index), [table])
            self._done(ep, table, images)
            self.episodes.append({"episode_index": index, "tasks": [ep.task], "length": ep.length})
            if progress:
                progress(ep)

    def finish(self) -> None:
        meta = self.root / "meta"
        _write_jsonl(meta / "episodes.jsonl", self.episodes)
        _write_jsonl(
            meta / "episodes_stats.jsonl",
            ({"episode_index": i, "stats": to_lists(s, quantiles=False)} for i, s in enumerate(self.stats)),
        )
        _write_jsonl(meta / "tasks.jsonl", ({"task_index": i, "task": t} for t, i in self.tasks.items()))
        _write_jsonl(
            meta / "subtasks.jsonl", ({"subtask_index": i, "subtask": t} for t, i in self.subtasks.items())
        )
        write_text_atomic(
            meta / "stats.json", json.dumps(to_lists(pooled(self.stats), quantiles=False), indent=1)
        )
        chunks = (len(self.ledger) + CHUNKS_SIZE - 1) // CHUNKS_SIZE
        extra = {
            "total_chunks": chunks,
            "total_videos": len(self.ledger) * len(self.cams),
            "data_path": V21_DATA,
            "video_path": V21_VIDEO if self.cams else None,
        }
        write_text_atomic(meta / "info.json", json.dumps(self._info(extra), indent=4))
