"""The Stage II contract: a segmenter turns a demo, its scene and its plan into a segmentation
(or a rejection with reasons). Anything with ``demo_id`` and ``T`` is a `DemoHeader` here (a
replayable `aas_plan.sim.Demo` is one)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from aas_plan.bddl.model import Scene
from aas_plan.planning.result import Plan
from aas_plan.segments.model import Segmentation


@runtime_checkable
class DemoHeader(Protocol):
    """What a segmenter needs to know of a demonstration at least: its id and frame count."""

    @property
    def demo_id(self) -> str: ...

    @property
    def T(self) -> int: ...


@dataclass(frozen=True)
class DemoInfo:
    """A demo known only by id and length (the frames live with the caller, e.g. a VLM client)."""

    demo_id: str
    T: int


@dataclass(frozen=True)
class Rejection:
    """A segmenter's refusal: the demo and every reason."""

    demo: str
    reasons: tuple[str, ...]

    def __bool__(self) -> bool:
        return False

    def __str__(self) -> str:
        return f"{self.demo}: rejected: " + "; ".join(self.reasons)


class Segmenter(Protocol):
    """Segment a demo into one segment per plan step, in plan order, covering every frame."""

    def segment(self, demo: DemoHeader, scene: Scene, plan: Plan) -> Segmentation | Rejection: ...
