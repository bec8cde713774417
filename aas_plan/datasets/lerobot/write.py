"""`write_lerobot`: add episodes to a LeRobot dataset folder, v3.0 or v2.1, resuming what is there."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from aas_plan.datasets.episodes import Episode, cameras_of
from aas_plan.datasets.lerobot.layout import (
    DATA_FILE_MB,
    FPS,
    IMAGE_FEATURES,
    LEDGER,
    VERSIONS,
    VIDEO_FILE_MB,
    LeRobotError,
    Version,
    read_jsonl,
    write_jsonl,
)
from aas_plan.datasets.lerobot.v21 import V21Writer
from aas_plan.datasets.lerobot.v30 import V30Writer
from aas_plan.datasets.video import VideoCodec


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
    ledger = read_jsonl(root / LEDGER)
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
    union = set().union(*per_file.values())
    lacking = next((f for f, c in per_file.items() if set(c) != union), None)
    if lacking is not None:
        raise LeRobotError(
            f"{lacking}: records cameras {list(per_file[lacking]) or 'none'}, other files {sorted(union)}:"
            " a dataset's videos must exist for every episode (generate --images records both)"
        )
    have = [c for c in IMAGE_FEATURES if c in union]
    if info is not None:
        cams = [c for c, key in IMAGE_FEATURES.items() if key in info["features"]]
        if not set(cams) <= set(have):
            raise LeRobotError(
                f"{root}: the dataset has videos of {cams}; the new episodes' demos only {list(have)}"
            )
    else:
        cams = list(have)
    writer = (V30Writer if version == "v3.0" else V21Writer)(
        root, fps, codec or VideoCodec(), cams, ledger, info
    )
    writer.data_bytes, writer.video_bytes = data_file_mb * 2**20, video_file_mb * 2**20
    writer.add(todo, progress)
    writer.finish()
    write_jsonl(root / LEDGER, writer.ledger)  # last: what it lists is in the dataset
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
