"""Asking a VLM about many demos at once, as `aas-plan segment` and the workers of `aas-plan batch`
do: each demo's prompt read in turn (h5py and rendering are not for threads), then up to
``concurrency`` requests in flight; per demo, its answer and what was said of it (the tokens the
provider reported, the VLM's own boundaries and, for ``vlm+state``, the moves)."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from aas_plan.bddl.model import Scene
from aas_plan.planning.result import Plan
from aas_plan.segments.contract import Rejection
from aas_plan.segments.model import Segmentation
from aas_plan.sim.demos import Demo
from aas_plan.vlm.base import tokens_of
from aas_plan.vlm.refine import VLMThenStates


class Tally:
    """A client as one demo sees it: the usage of each reply it got, though other threads ask
    the same client at once (`VLMClient.last_usage`)."""

    accepts_schema = True

    def __init__(self, client: Any) -> None:
        self.client = client
        self.usage: list[dict[str, Any]] = []

    def __call__(self, messages: list[Any], schema: dict[str, Any] | None = None) -> str:
        text = str(self.client(messages, schema=schema))
        self.usage.append(self.client.last_usage())
        return text


@dataclass
class Asking:
    """A segmenter (`aas_plan.segments.Segmenter`) over a `VLMSegmenter` (``then_states``: its cut
    moved to the states', `VLMThenStates`) that asks about a file's demos at once (`prefetch`)
    and keeps, per demo id, what was said (`said`)."""

    vlm: Any  # a VLMSegmenter
    then_states: bool = False
    concurrency: int = 4
    said: dict[str, dict[str, Any]] = field(default_factory=dict)
    _answers: dict[str, Segmentation | Rejection] = field(default_factory=dict, repr=False)

    @property
    def durations(self) -> Any:
        """The bounds Stage III checks by: the VLM segmenter's."""
        return self.vlm.durations

    def prefetch(self, demos: Iterable[Demo], scene: Scene, plan: Plan) -> None:
        """Ask about every demo of ``demos`` now, ``concurrency`` requests at a time."""
        demos = list(demos)
        prompts = [self.vlm.prompt(demo, scene, plan) for demo in demos]

        def one(job: tuple[Demo, list[Any]]) -> tuple[Segmentation | Rejection, Tally]:
            demo, prompt = job
            tally = Tally(self.vlm.client)
            mine = dataclasses.replace(self.vlm, client=tally)
            return mine.ask(prompt, demo, scene, plan), tally

        with ThreadPoolExecutor(max_workers=max(1, self.concurrency)) as pool:
            answers = list(pool.map(one, zip(demos, prompts, strict=True)))
        refine = VLMThenStates(self.vlm) if self.then_states else None
        for demo, (result, tally) in zip(demos, answers, strict=True):
            said: dict[str, Any] = {"tokens": tokens_of(tally.usage)}
            if isinstance(result, Segmentation):
                said["vlm_starts"] = [s.start for s in result.segments]
                if refine is not None:
                    result, moved = refine.refine(result, demo, scene, plan)
                    said["state_starts"] = [s.start for s in result.segments]
                    said["moved"] = [dataclasses.asdict(m) for m in moved if m.vlm != m.state]
            self.said[demo.demo_id] = said
            self._answers[demo.demo_id] = result

    def segment(self, demo: Demo, scene: Scene, plan: Plan) -> Segmentation | Rejection:
        """The answer `prefetch` got for ``demo`` (asked now where it was not)."""
        if demo.demo_id not in self._answers:
            self.prefetch([demo], scene, plan)
        return self._answers.pop(demo.demo_id)
