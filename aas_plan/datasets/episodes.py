"""Training episodes cut from sliced demonstrations, for the formats trainers read (LeRobot):
one episode per atomic segment with its instruction as the task (the paper's training set), or
one per whole demo with the subtask each frame belongs to. Frames are read from the source
demo files with LIBERO's names; low-dim observations missing there are computed from the states."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from aas_plan.datasets.slicing import AtomicSegment, SliceResult
from aas_plan.sim.assets import compile_model
from aas_plan.sim.demos import DemoFile
from aas_plan.sim.proprio import proprio

#: The per-frame arrays `frames` gives, by LIBERO's names (obs/ datasets without the prefix).
LOW_DIM = ("ee_states", "gripper_states", "joint_states")
#: LIBERO's camera datasets, by the names in a demo group's ``obs/``.
CAMERAS = ("agentview_rgb", "eye_in_hand_rgb")


@dataclass(frozen=True)
class Episode:
    """Frames ``start … end`` (inclusive) of one demo, the task they teach, and the subtasks
    they pass through: ``(first frame counted from start, instruction)``, in order."""

    key: str  # stable: the same episode of the same file always gets it (re-runs skip it)
    source: str
    demo: str
    start: int
    end: int
    task: str
    subtasks: tuple[tuple[int, str], ...]
    record: dict[str, Any] = field(default_factory=dict, compare=False)  # kept in the dataset's ledger

    @property
    def length(self) -> int:
        return self.end - self.start + 1

    def subtask_per_frame(self) -> list[str]:
        """The instruction of the subtask each frame belongs to."""
        firsts = [first for first, _ in self.subtasks]
        ends = [*firsts[1:], self.length]
        return [
            text for (first, text), end in zip(self.subtasks, ends, strict=True) for _ in range(end - first)
        ]


def segment_episodes(segments: Iterable[AtomicSegment]) -> list[Episode]:
    """One episode per atomic segment: its frames, its instruction as task and only subtask."""
    return [
        Episode(
            key=seg.key,
            source=seg.source,
            demo=seg.demo,
            start=seg.start,
            end=seg.end,
            task=seg.instruction,
            subtasks=((0, seg.instruction),),
            record=seg.model_dump(mode="json"),
        )
        for seg in segments
    ]


def demo_episodes(
    results: Iterable[SliceResult], segments: Iterable[AtomicSegment] | None = None
) -> list[Episode]:
    """One episode per whole demo whose every step was kept (of ``segments``, by default each
    result's own; `SliceResult.whole`): the demo's language instruction as task, each step's
    instruction as the subtask of its frames."""
    kept = None if segments is None else list(segments)
    episodes = []
    for result in results:
        whole = result.whole(kept)
        if not whole:
            continue
        with DemoFile(result.source) as demos:
            language = demos.scene().language
        for demo, (cut, steps) in whole.items():
            episodes.append(
                Episode(
                    key=f"{Path(result.source).stem}/{demo}",
                    source=result.source,
                    demo=demo,
                    start=0,
                    end=cut.T - 1,
                    task=language or steps[0].task,
                    subtasks=tuple((s.start, s.instruction) for s in steps),
                    record={"task": steps[0].task, "steps": [s.model_dump(mode="json") for s in steps]},
                )
            )
    return episodes


def frames(episodes: Iterable[Episode]) -> Iterator[tuple[Episode, dict[str, np.ndarray]]]:
    """Each episode with its per-frame arrays, by LIBERO's names: ``actions`` (7),
    ``ee_states`` (6: eef position, axis-angle), ``gripper_states`` (2), ``joint_states`` (7) and
    whichever of `CAMERAS` the demo has (n, H, W, 3 uint8, as recorded). A run of episodes from
    one demo (its atomic segments) reads the demo once."""
    episodes = list(episodes)
    k = 0
    models: dict[str, Any] = {}
    while k < len(episodes):
        source = episodes[k].source
        with DemoFile(source) as demos:
            while k < len(episodes) and episodes[k].source == source:
                demo = episodes[k].demo
                whole = _read(demos, demo, models)
                while k < len(episodes) and (episodes[k].source, episodes[k].demo) == (source, demo):
                    ep = episodes[k]
                    yield ep, {name: values[ep.start : ep.end + 1] for name, values in whole.items()}
                    k += 1


def _read(demos: DemoFile, demo_id: str, models: dict[str, Any]) -> dict[str, np.ndarray]:
    """A demo's arrays, every frame."""
    demo = demos[demo_id]
    out = {"actions": np.asarray(demo.dataset("actions"), dtype=np.float64)}
    if all(demo.has(f"obs/{name}") for name in LOW_DIM):
        out.update({name: np.asarray(demo.dataset(f"obs/{name}"), dtype=np.float64) for name in LOW_DIM})
    else:  # not recorded: computed from the states, as robosuite's observables are
        if demo.model_xml not in models:
            models[demo.model_xml] = compile_model(demo.model_xml)
        low = proprio(models[demo.model_xml], np.asarray(demo.states))
        out.update({name: low[f"obs/{name}"] for name in LOW_DIM})
    for camera in CAMERAS:
        if demo.has(f"obs/{camera}"):
            out[camera] = np.asarray(demo.dataset(f"obs/{camera}"), dtype=np.uint8)
    return out


def cameras_of(episodes: Iterable[Episode]) -> dict[str, tuple[str, ...]]:
    """Per source file, which of `CAMERAS` its demos record (read from its first episode's demo)."""
    seen: dict[str, tuple[str, ...]] = {}
    for ep in episodes:
        if ep.source not in seen:
            with DemoFile(ep.source) as demos:
                seen[ep.source] = tuple(c for c in CAMERAS if demos[ep.demo].has(f"obs/{c}"))
    return seen
