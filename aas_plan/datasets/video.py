"""MP4 video for datasets, through PyAV: frames encoded as LeRobot encodes them (libsvtav1,
yuv420p, a keyframe every 2 frames, crf 30), one stream whose frame i sits at i / fps — so
several episodes can share one file, each starting where the one before it ended — and the
``video.*`` info LeRobot keeps per camera, read back from the file."""

from __future__ import annotations

import os
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from aas_plan._files import PendingFile
from aas_plan.errors import AASError


class VideoError(AASError, RuntimeError):
    """Video cannot be written or read here (PyAV missing, an unknown codec, a bad file)."""


def _av() -> Any:
    try:
        import av
    except ImportError:
        raise VideoError("video needs PyAV: pip install 'aas_plan[lerobot]'") from None
    return av


@dataclass(frozen=True)
class VideoCodec:
    """How frames are encoded: LeRobot's defaults (``VideoEncoderConfig``) unless told otherwise."""

    codec: str = "libsvtav1"
    pix_fmt: str = "yuv420p"
    g: int = 2  # a keyframe every g frames: cheap random access for training loaders
    crf: int = 30
    preset: int | None = 12  # libsvtav1's speed preset (LeRobot's); other codecs keep their own

    def options(self) -> dict[str, str]:
        """The codec options, as strings (what FFmpeg takes)."""
        out = {"g": str(self.g), "crf": str(self.crf)}
        if self.codec == "libsvtav1":
            if self.preset is not None:
                out["preset"] = str(self.preset)
            out["svtav1-params"] = "fast-decode=0"
        return out

    def info(self) -> dict[str, Any]:
        """The encoder's settings as LeRobot records them beside the stream's own."""
        return {"video.g": self.g, "video.crf": self.crf, "video.preset": self.preset}


class VideoWriter:
    """One MP4 being written: add frames (H, W, 3 uint8 RGB) episode after episode; `close`
    renames it into place. Frame i of the file is at i / fps seconds."""

    def __init__(self, path: str | os.PathLike[str], fps: int, codec: VideoCodec | None = None) -> None:
        self.path, self.fps, self.codec = Path(path), fps, codec or VideoCodec()
        self.frames = 0
        self.bytes = 0  # encoded so far (the file's size, less the container's few hundred bytes)
        self._file = PendingFile(self.path)
        self._container: Any = None
        self._stream: Any = None

    def _open(self, height: int, width: int) -> None:
        av = _av()
        os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1's banner on every file: errors only
        if self.codec.codec not in av.codecs_available:
            raise VideoError(f"{self.path}: this PyAV has no {self.codec.codec!r} encoder")
        self._container = av.open(str(self._file.tmp), mode="w", format="mp4")
        stream = self._container.add_stream(self.codec.codec, rate=self.fps, options=self.codec.options())
        stream.width, stream.height, stream.pix_fmt = width, height, self.codec.pix_fmt
        self._stream = stream

    def add(self, frames: np.ndarray) -> None:
        """Encode ``frames`` (n, H, W, 3) after those already added."""
        av = _av()
        frames = np.asarray(frames)
        if frames.ndim != 4 or frames.shape[-1] != 3:
            raise VideoError(f"{self.path}: frames must be (n, H, W, 3) RGB, got {frames.shape}")
        if self._stream is None:
            self._open(frames.shape[1], frames.shape[2])
        elif (frames.shape[1], frames.shape[2]) != (self._stream.height, self._stream.width):
            raise VideoError(
                f"{self.path}: frames of {frames.shape[1]}×{frames.shape[2]} after"
                f" {self._stream.height}×{self._stream.width} ones: one file, one size"
            )
        for image in frames.astype(np.uint8, copy=False):
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
            frame.pts, frame.time_base = self.frames, Fraction(1, self.fps)
            self._mux(self._stream.encode(frame))
            self.frames += 1

    def _mux(self, packets: Any) -> None:
        for packet in packets:
            self.bytes += packet.size
            self._container.mux(packet)

    def close(self) -> Path:
        """Flush the encoder and rename the file into place."""
        if self._stream is None:
            self.abort()
            raise VideoError(f"{self.path}: no frames to write")
        try:
            self._mux(self._stream.encode())
            self._container.close()
        except BaseException:
            self._file.discard()
            raise
        return self._file.commit()

    def abort(self) -> None:
        """Drop the file being written (the target, if there, stays as it was)."""
        if self._container is not None:
            self._container.close()
        self._file.discard()


def video_info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """What LeRobot records of a video stream (``video.height`` … ``has_audio``), read from the file."""
    av = _av()
    try:
        with av.open(str(path)) as container:
            stream = container.streams.video[0]
            return {
                "video.height": stream.height,
                "video.width": stream.width,
                "video.codec": stream.codec_context.codec.canonical_name,
                "video.pix_fmt": stream.pix_fmt,
                "video.fps": int(stream.base_rate or stream.average_rate),
                "video.channels": 3,
                "video.is_depth_map": False,
                "is_depth_map": False,
                "has_audio": bool(container.streams.audio),
            }
    except (av.FFmpegError, IndexError) as err:
        raise VideoError(f"{path}: not a readable video: {err}") from None


def read_video(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Every frame of a video (n, H, W, 3 uint8) and its time in seconds (n,): to check a file."""
    av = _av()
    frames, times = [], []
    try:
        with av.open(str(path)) as container:
            for frame in container.decode(video=0):
                frames.append(frame.to_ndarray(format="rgb24"))
                times.append(float(frame.pts * frame.time_base))
    except av.FFmpegError as err:
        raise VideoError(f"{path}: not a readable video: {err}") from None
    return np.stack(frames), np.array(times)
