"""Segments and segmentations: the Stage II contract, in one frame convention.

Frames are 0-based and spans inclusive: a segment covers ``start … end`` and lasts
``end - start + 1`` frames. A segmentation of a T-frame demo partitions ``0 … T-1``: the first
segment starts at 0, the last ends at T-1, each next one starts right after the previous ends.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    ValidationError,
    model_serializer,
    model_validator,
)

from aas_plan._files import write_text_atomic
from aas_plan.errors import AASError

Label = tuple[str, tuple[str, ...]]


class SegmentationError(AASError, ValueError):
    """A segmentation file or reply that does not hold a valid segmentation; names the field."""


def _unless_none(data: Any, key: str, value: object) -> Any:
    """Serialised ``data`` without ``key`` where its field is None (a default JSON leaves out)."""
    if value is None and isinstance(data, dict):
        data.pop(key, None)
    return data


class Segment(BaseModel):
    """One plan step realised over frames ``start … end`` (inclusive), with a confidence."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    op: str
    args: tuple[str, ...] = ()
    start: int = Field(ge=0)
    end: int = Field(ge=0)
    confidence: float = Field(default=1.0, ge=0.0, le=1.0)
    #: A failed attempt at the step, and why (the literals that did not hold): kept, as humans
    #: and recovering options retry; `verify` checks it failed and does not count it. Left out of
    #: JSON when None.
    failed: str | None = None

    @model_serializer(mode="wrap")
    def _without_default_failed(self, handler: SerializerFunctionWrapHandler) -> Any:
        return _unless_none(handler(self), "failed", self.failed)

    @model_validator(mode="after")
    def _ordered(self) -> Segment:
        if self.end < self.start:
            raise ValueError(f"end {self.end} is before start {self.start}")
        return self

    @property
    def label(self) -> Label:
        """The step this segment realises: operator and arguments."""
        return (self.op, self.args)

    @property
    def duration(self) -> int:
        """Frames covered, ``end - start + 1``."""
        return self.end - self.start + 1

    def __str__(self) -> str:
        return f"{self.op}({', '.join(self.args)})[{self.start}-{self.end}]"


class Segmentation(BaseModel):
    """A demo of ``T`` frames cut into contiguous segments, one per plan step, in order;
    ``order``: which plan step each segment is, where not the plan's own order (None)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    demo: str
    T: int = Field(ge=1)
    segments: tuple[Segment, ...]
    #: The plan's step indices in the order the segments realise them (an ordering the plan
    #: allows, `aas_plan.planning.orders`); None: the plan's order. Left out of JSON when None.
    order: tuple[int, ...] | None = None

    @model_serializer(mode="wrap")
    def _without_default_order(self, handler: SerializerFunctionWrapHandler) -> Any:
        return _unless_none(handler(self), "order", self.order)

    @model_validator(mode="after")
    def _partition(self) -> Segmentation:
        if not self.segments:
            raise ValueError("segments: at least one segment is needed")
        expected_start = 0
        for i, seg in enumerate(self.segments):
            if seg.start != expected_start:
                what = (
                    "the first segment must start at frame 0"
                    if i == 0
                    else (f"must start at {expected_start}, right after segment {i - 1} ends")
                )
                raise ValueError(f"segments[{i}].start is {seg.start}: {what}")
            expected_start = seg.end + 1
        if self.segments[-1].end != self.T - 1:
            raise ValueError(
                f"segments[{len(self.segments) - 1}].end is {self.segments[-1].end}: "
                f"the last segment must end at T-1 = {self.T - 1}"
            )
        if self.order is not None and sorted(self.order) != list(range(len(self.segments))):
            raise ValueError(f"order {list(self.order)} is no ordering of the {len(self.segments)} segments")
        return self

    @property
    def labels(self) -> list[Label]:
        """The labels of the segments, in order."""
        return [s.label for s in self.segments]

    @property
    def attempts(self) -> list[int]:
        """The indices of the segments marked as failed attempts (`Segment.failed`)."""
        return [i for i, s in enumerate(self.segments) if s.failed is not None]

    def counted(self) -> Segmentation:
        """The segments that count: each failed attempt's frames given to the segment after it
        (the retry, or whatever the demo did next; a trailing one to the segment before), so
        every frame stays covered. Itself where there are none; ``order`` is dropped otherwise
        (it numbered the attempts too)."""
        if not self.attempts:
            return self
        kept: list[Segment] = []
        start = 0
        for seg in self.segments:
            if seg.failed is not None:
                continue
            kept.append(seg.model_copy(update={"start": start}))
            start = seg.end + 1
        if not kept:
            raise SegmentationError(f"{self.demo}: every segment is a failed attempt; none counts")
        kept[-1] = kept[-1].model_copy(update={"end": self.T - 1})
        return Segmentation(demo=self.demo, T=self.T, segments=tuple(kept))

    # -- JSON ------------------------------------------------------------------------------

    @classmethod
    def from_data(cls, data: Any, source: str = "<data>") -> Segmentation:
        """Build from parsed JSON (``{"demo", "T", "segments": [...]}``); errors name the field."""
        try:
            return cls.model_validate(data)
        except ValidationError as err:
            raise SegmentationError(f"{source}: {_describe(err)}") from None

    @classmethod
    def from_json(cls, text: str, source: str = "<json>") -> Segmentation:
        """Parse a JSON segmentation."""
        return cls.from_data(_loads(text, source), source)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Segmentation:
        """Read a JSON file holding one segmentation."""
        return cls.from_json(_read(path), os.fspath(path))

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write as JSON, atomically."""
        return write_text_atomic(path, self.model_dump_json(indent=2) + "\n")


def _read(path: str | os.PathLike[str]) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise SegmentationError(f"{os.fspath(path)}: cannot read: {err}") from None


def _loads(text: str, source: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise SegmentationError(f"{source}:{err.lineno}:{err.colno}: not JSON: {err.msg}") from None


def _describe(err: ValidationError) -> str:
    parts = []
    for e in err.errors():
        where = ".".join(str(x) for x in e["loc"]) or "segmentation"
        message = e["msg"].removeprefix("Value error, ")
        parts.append(f"{where}: {message}")
    return "; ".join(parts)


def load_segmentations(path: str | os.PathLike[str]) -> list[Segmentation]:
    """A JSON file holding one segmentation or a list of them."""
    source = os.fspath(path)
    data = _loads(_read(path), source)
    items: Sequence[Any] = data if isinstance(data, list) else [data]
    return [
        Segmentation.from_data(item, f"{source}[{i}]" if isinstance(data, list) else source)
        for i, item in enumerate(items)
    ]
