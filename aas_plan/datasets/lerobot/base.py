"""What both versions' writers do alike: tasks and subtasks, each episode's table, images and
statistics, the ledger of episodes, and ``meta/info.json``."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from aas_plan._files import write_text_atomic
from aas_plan.datasets.episodes import Episode
from aas_plan.datasets.lerobot.layout import (
    CHUNKS_SIZE,
    IMAGE_FEATURES,
    ROBOT_TYPE,
    LeRobotError,
    Version,
    episode_stats,
    episode_table,
    features,
)
from aas_plan.datasets.stats import pooled, to_lists
from aas_plan.datasets.video import VideoCodec, VideoWriter, video_info


class Writer:
    """What both versions share: tasks, subtasks, episode stats, the ledger, encoding a
    camera's frames, and the dataset-wide metadata (stats.json, info.json)."""

    version: Version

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
        table = episode_table(
            ep, arrays, episode, self.total_frames, self.tasks, self.subtasks, self.fps, self.version
        )
        return table, images

    def _done(self, ep: Episode, table: Any, images: dict[str, np.ndarray]) -> dict[str, Any]:
        stats = episode_stats(table, images)
        self.stats.append(stats)
        index = len(self.ledger)
        self.ledger.append(
            {
                "episode_index": index,
                "key": ep.key,
                "source": ep.source,
                "demo": ep.demo,
                "start": ep.start,
                "end": ep.end,
                "length": ep.length,
                "task": ep.task,
                "subtasks": [list(s) for s in ep.subtasks],
                "from": ep.record,  # the segment's fields, or the demo's steps
            }
        )
        self.total_frames += ep.length
        return stats

    def _encode(self, writer: VideoWriter, pictures: np.ndarray) -> None:
        """Add a camera's frames to its video, counting them and the time spent."""
        began = time.perf_counter()
        writer.add(pictures)
        self.video_seconds += time.perf_counter() - began
        self.video_frames += len(pictures)

    def _close_video(self, key: str, writer: VideoWriter) -> None:
        """Finish a camera's video and keep what LeRobot records of its stream."""
        began = time.perf_counter()
        path = writer.close()
        self.video_seconds += time.perf_counter() - began
        self.video_info[key] = {**video_info(path), **self.codec.info()}

    def _write_meta(self, extra: dict[str, Any]) -> None:
        """``meta/stats.json`` (pooled over every episode; v2.1 without quantiles) and, last,
        ``meta/info.json`` with this version's ``extra`` keys."""
        pooled_stats = to_lists(pooled(self.stats), quantiles=self.version != "v2.1")
        write_text_atomic(self.root / "meta/stats.json", json.dumps(pooled_stats, indent=1))
        write_text_atomic(self.root / "meta/info.json", json.dumps(self._info(extra), indent=4))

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
