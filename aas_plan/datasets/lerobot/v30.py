"""LeRobot v3.0: episodes appended into data and video files shared by many episodes, and
``meta/episodes/`` giving each one's offsets into them."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from aas_plan._files import atomic_target
from aas_plan.datasets.episodes import Episode, frames
from aas_plan.datasets.lerobot.base import Writer
from aas_plan.datasets.lerobot.layout import (
    IMAGE_FEATURES,
    V30_DATA,
    V30_EPISODES,
    V30_VIDEO,
    FileIndex,
    arrow,
    write_indexed,
    write_parquet,
)
from aas_plan.datasets.video import VideoWriter


class V30Writer(Writer):
    """v3.0: episodes appended into new data and video files after the dataset's own."""

    version = "v3.0"

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.rows: list[dict[str, Any]] = []
        self.data_files, self.video_files = FileIndex(), {IMAGE_FEATURES[c]: FileIndex() for c in self.cams}
        path = self.root / V30_EPISODES
        if self.ledger and path.exists():
            _, pq = arrow()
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
            _, pq = arrow()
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
                    row[f"videos/{key}/chunk_index"], row[f"videos/{key}/file_index"] = video_at[key]
                    row[f"videos/{key}/from_timestamp"] = writer.frames / self.fps
                    self._encode(writer, pictures)
                    row[f"videos/{key}/to_timestamp"] = writer.frames / self.fps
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

    def _flush(self, tables: list[Any], at: tuple[int, int]) -> None:
        if tables:
            write_parquet(self.root / V30_DATA.format(chunk_index=at[0], file_index=at[1]), tables)

    def finish(self) -> None:
        pa, pq = arrow()
        write_indexed(self.root / "meta/tasks.parquet", "task", list(self.tasks))
        write_indexed(self.root / "meta/subtasks.parquet", "subtask", list(self.subtasks))
        with atomic_target(self.root / V30_EPISODES) as tmp:
            pq.write_table(pa.Table.from_pylist(self.rows), tmp)
        extra = {
            "data_files_size_in_mb": round(self.data_bytes / 2**20, 3),
            "video_files_size_in_mb": round(self.video_bytes / 2**20, 3),
            "data_path": V30_DATA,
            "video_path": V30_VIDEO if self.cams else None,
        }
        self._write_meta(extra)


def _later(files: FileIndex, chunk: int, file: int) -> FileIndex:
    return files if (files.chunk, files.file) >= (chunk, file) else FileIndex(chunk, file)


def _stats_of_row(row: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """An episode's statistics back from its ``stats/<feature>/<stat>`` columns."""
    out: dict[str, dict[str, Any]] = {}
    for column, value in row.items():
        if column.startswith("stats/"):
            feature, stat = column[len("stats/") :].rsplit("/", 1)
            out.setdefault(feature, {})[stat] = np.asarray(value)
    return out
