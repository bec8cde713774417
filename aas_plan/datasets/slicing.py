"""From a demonstration file to atomic segments: plan the task, segment every demo from its
replayed states, validate (Stage III), verify pre/postconditions, and keep what passes."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict

from aas_plan.bddl import Scene
from aas_plan.planning import NoPlan, Plan, plan
from aas_plan.segments.contract import Segmenter
from aas_plan.segments.durations import DurationModel
from aas_plan.segments.model import Segmentation
from aas_plan.sim.demos import DemoFile, DemoFileError, demo_order
from aas_plan.sim.replay import Replay
from aas_plan.sim.state_segmenter import StateSegmenter, StepCues
from aas_plan.sim.verify import verify


class AtomicSegment(BaseModel):
    """One atomic action cut out of a demonstration, with where it came from and how sure we are."""

    model_config = ConfigDict(frozen=True)

    source: str  # the demonstration file
    demo: str  # its demo group (``demo_3``)
    index: int  # the step of the plan
    op: str
    args: tuple[str, ...]
    instruction: str  # the step's language (from the schema's template)
    task: str
    start: int
    end: int  # inclusive
    confidence: float
    verified: bool  # preconditions held at ``start`` and effects at ``end`` on the replayed states
    failing: tuple[str, ...] = ()  # the atoms that did not, if any
    bounds: tuple[int, int] | None = None  # the duration bounds Stage III checked it against

    @property
    def key(self) -> str:
        """A stable id: the same segment of the same file always gets it (re-runs skip it)."""
        return f"{Path(self.source).stem}/{self.demo}/{self.index}"


@dataclass
class SliceResult:
    """Segments of one file; each accepted demo's whole segmentation; the demos whose segmentation
    was rejected, and the segments left out (``demo_i/k``) for failing verification, each with why."""

    source: str
    segments: list[AtomicSegment] = field(default_factory=list)
    segmentations: dict[str, Segmentation] = field(default_factory=dict)
    rejected: dict[str, tuple[str, ...]] = field(default_factory=dict)
    left_out: dict[str, tuple[str, ...]] = field(default_factory=dict)
    demos: int = 0
    frames: int = 0  # over all demos read
    plan: Plan | None = None  # the plan every demo was segmented by
    #: Per demo, what its segmenter said of it where it says anything (a VLM's: the tokens it
    #: spent, its own boundaries, the moves of ``vlm+state``: `aas_plan.vlm.asking.Asking.said`).
    said: dict[str, dict[str, Any]] = field(default_factory=dict)

    def whole(
        self, segments: Iterable[AtomicSegment] | None = None
    ) -> dict[str, tuple[Segmentation, list[AtomicSegment]]]:
        """The accepted demos every step of which is among ``segments`` (by default this file's
        kept ones), in demo order: each with its segmentation and its steps' segments in plan order."""
        steps: dict[str, list[AtomicSegment]] = {}
        for seg in self.segments if segments is None else segments:
            if seg.source == self.source:
                steps.setdefault(seg.demo, []).append(seg)
        return {
            demo: (cut, sorted(steps[demo], key=lambda s: s.index))
            for demo, cut in sorted(self.segmentations.items(), key=lambda item: demo_order(item[0]))
            if len(steps.get(demo, ())) == len(cut.segments)
        }

    @property
    def segmented(self) -> int:
        """Demos whose segmentation Stage III accepted."""
        return self.demos - len(self.rejected)


def demo_scene(demos: DemoFile, bddl: str | os.PathLike[str] | None = None) -> Scene:
    """The task of a demo file: ``bddl`` if given, else the one the file records (`DemoFile.scene`)."""
    return demos.scene(bddl)


def slice_file(
    path: str | os.PathLike[str],
    bddl: str | os.PathLike[str] | None = None,
    segmenter: StateSegmenter | Segmenter | None = None,
    verified_only: bool = True,
    cues: Mapping[str, StepCues] | None = None,
) -> SliceResult:
    """Plan → segment → validate → verify every demo of ``path``. A demo whose segmentation is
    rejected gives no segments; with ``verified_only``, a segment whose own pre/postconditions
    fail on the replayed states is left out (and listed in ``left_out`` as ``demo_i/k``).
    ``cues``: the demos' `step_cues`, by demo id, where already computed (the others are)."""
    segmenter = segmenter or StateSegmenter()
    durations = getattr(segmenter, "durations", None) or DurationModel.from_schema()
    result = SliceResult(os.fspath(path))
    with DemoFile(path) as demos:
        scene = demo_scene(demos, bddl)
        found = plan(scene)
        if isinstance(found, NoPlan):
            raise DemoFileError(f"{path}: {scene.task_name} has no plan: {found.message}")
        result.plan = found
        prefetch = getattr(segmenter, "prefetch", None)  # a VLM's asks about every demo at once
        if prefetch is not None:
            prefetch(demos, scene, found)
        for demo in demos:
            result.demos += 1
            result.frames += demo.T
            replay = Replay.from_demo(demo, scene)
            if isinstance(segmenter, StateSegmenter):
                seg = segmenter.segment(
                    demo, scene, found, replay=replay, cues=(cues or {}).get(demo.demo_id)
                )
            else:  # a VLM's (`aas_plan.segments.Segmenter`): from its own view of the demo
                seg = segmenter.segment(demo, scene, found)
            if not isinstance(seg, Segmentation):
                result.rejected[demo.demo_id] = seg.reasons
                continue
            result.segmentations[demo.demo_id] = seg
            report = verify(demo, seg, scene, replay=replay)
            failing = {
                s.index: tuple(c.atom for c in (*s.pre, *s.post) if not c.passed) for s in report.segments
            }
            done = [found.steps[j] for j in seg.order or range(len(found.steps))]  # as the demo did them
            for i, (s, step) in enumerate(zip(seg.segments, done, strict=True)):
                if verified_only and failing[i]:
                    result.left_out[f"{demo.demo_id}/{i}"] = (f"{step}: not verified", *failing[i])
                    continue
                bound = durations.bounds(s.op, scene.task_name)
                result.segments.append(
                    AtomicSegment(
                        source=result.source,
                        demo=demo.demo_id,
                        index=i,
                        op=s.op,
                        args=s.args,
                        instruction=step.text,
                        task=scene.task_name,
                        start=s.start,
                        end=s.end,
                        confidence=s.confidence,
                        verified=not failing[i],
                        failing=failing[i],
                        bounds=(bound.min_frames, bound.max_frames),
                    )
                )
    result.said = dict(getattr(segmenter, "said", {}))
    return result
