"""LeRobot v2.1: one parquet and one mp4 per camera for each episode, ``meta/*.jsonl``."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from aas_plan.datasets.episodes import Episode, frames
from aas_plan.datasets.lerobot.base import Writer
from aas_plan.datasets.lerobot.layout import (
    CHUNKS_SIZE,
    V21_DATA,
    V21_VIDEO,
    read_jsonl,
    write_jsonl,
    write_parquet,
)
from aas_plan.datasets.stats import to_lists
from aas_plan.datasets.video import VideoWriter


class V21Writer(Writer):
    """v2.1: one parquet and one mp4 (per camera) per episode; ``meta/*.jsonl``."""

    version = "v2.1"

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        meta = self.root / "meta"
        self.episodes = [r for r in read_jsonl(meta / "episodes.jsonl") if r["episode_index"] < self.first]
        self.stats = [
            {f: {k: np.asarray(v) for k, v in s.items()} for f, s in r["stats"].items()}
            for r in read_jsonl(meta / "episodes_stats.jsonl")
            if r["episode_index"] < self.first
        ]
        for mapping, file, name in (
            (self.tasks, "tasks.jsonl", "task"),
            (self.subtasks, "subtasks.jsonl", "subtask"),
        ):
            for row in sorted(read_jsonl(meta / file), key=lambda r: r[f"{name}_index"]):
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
                writer = VideoWriter(
                    self.root / V21_VIDEO.format(episode_chunk=chunk, video_key=key, episode_index=index),
                    self.fps,
                    self.codec,
                )
                try:
                    self._encode(writer, pictures)
                    self._close_video(key, writer)
                except BaseException:
                    writer.abort()
                    raise
            write_parquet(self.root / V21_DATA.format(episode_chunk=chunk, episode_index=index), [table])
            self._done(ep, table, images)
            self.episodes.append({"episode_index": index, "tasks": [ep.task], "length": ep.length})
            if progress:
                progress(ep)

    def finish(self) -> None:
        meta = self.root / "meta"
        write_jsonl(meta / "episodes.jsonl", self.episodes)
        write_jsonl(
            meta / "episodes_stats.jsonl",
            ({"episode_index": i, "stats": to_lists(s, quantiles=False)} for i, s in enumerate(self.stats)),
        )
        write_jsonl(meta / "tasks.jsonl", ({"task_index": i, "task": t} for t, i in self.tasks.items()))
        write_jsonl(
            meta / "subtasks.jsonl", ({"subtask_index": i, "subtask": t} for t, i in self.subtasks.items())
        )
        chunks = (len(self.ledger) + CHUNKS_SIZE - 1) // CHUNKS_SIZE
        extra = {
            "total_chunks": chunks,
            "total_videos": len(self.ledger) * len(self.cams),
            "data_path": V21_DATA,
            "video_path": V21_VIDEO if self.cams else None,
        }
        self._write_meta(extra)
