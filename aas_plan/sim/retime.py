"""Human timing for scripted demos: pauses, slowed motion and second attempts at a grasp put into
a demo's recorded actions, re-simulated in LIBERO (the ``libero`` extra) and kept only where
LIBERO still judges the task done, with the ground-truth segmentation carried through the
inserted frames.

LIBERO's human demos are slower than the scripted ones, with holds and uneven speed; their files
are not at hand, so this is how the segmenter is tested on such timing. A pause holds the pose
(a zero OSC delta, the gripper command kept) and always falls inside a step, away from its ends,
so it stays in that step's segment; slowing by ``slow`` spreads each action's motion over
``slow`` times as many frames. A second attempt comes just after a grasp closes: the hand lifts
the thing a little, lets it slip, goes back down and takes it again, all inside the grasping step.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN
from aas_plan.segments.model import Segment, Segmentation
from aas_plan.sim.demos import Demo, DemoFile, DemoFileError, DemoRecord, write_demo_file
from aas_plan.sim.libero_env import recording_env
from aas_plan.sim.proprio import with_proprio

EDGE = 8  # a pause starts at least this many frames inside its step's segment
CALM = 0.1  # and where the arm was hardly moving (the position command's size, of at most 1)
MOTION = slice(0, 6)  # an OSC_POSE action's position and rotation deltas; the last is the gripper
SETTLE = 8  # frames after a grasp's close command before a second attempt starts (fingers shut)
SHUT = 12  # frames a second attempt gives the fingers to open, and then to close
LIFT = (8, 0.3)  # a slipping attempt lifts for 8 frames at this z command, then lets go
_FILE_ATTRS = ("problem_info", "env_args", "bddl_file_name", "bddl_file_content", "plan", "generator")


@dataclass(frozen=True)
class Timing:
    """How to retime a demo: ``pauses`` holds of ``pause_frames`` (low, high) frames each, at
    random points inside random steps, every motion slowed ``slow`` times (1: as recorded), and
    ``regrasps`` grasping steps (chosen at random) given a slip and a second grasp."""

    pauses: int = 0
    pause_frames: tuple[int, int] = (10, 40)
    slow: float = 1.0
    regrasps: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.pauses < 0 or self.regrasps < 0:
            raise ValueError(f"pauses and regrasps must be 0 or more, got {self.pauses}, {self.regrasps}")
        low, high = self.pause_frames
        if not 1 <= low <= high:
            raise ValueError(f"pause_frames must be 1 <= low <= high, got {self.pause_frames}")
        if self.slow < 1.0:
            raise ValueError(f"slow must be 1 or more (a stretch), got {self.slow}")


def _second_attempt(width: int) -> list[np.ndarray]:
    """The actions of a slip and a second grasp, from a closed grasp: lift, let go, go back
    down, close again (the position held at the end of it)."""
    frames, up = LIFT

    def row(z: float, grip: float) -> np.ndarray:
        out = np.zeros(width)
        out[2], out[-1] = z, grip
        return out

    return (
        [row(up, 1.0)] * frames + [row(0.0, -1.0)] * SHUT + [row(-up, -1.0)] * frames + [row(0.0, 1.0)] * SHUT
    )


def _grasp_closes(actions: np.ndarray, truth: Segmentation, domain: Domain) -> list[int]:
    """Per grasping step (its operator adds the domain's `holding`), the first frame inside its
    segment where the gripper command turns to closing, when a second attempt fits after it
    inside the step."""
    schema = domain.schema
    grasping = {op.name for op in schema.operators if not schema.lets_go(op)}
    grip = actions[:, -1]
    out = []
    for seg in truth.segments:
        if seg.op not in grasping:
            continue
        closes = [
            t for t in range(max(seg.start, 1), min(seg.end, len(actions))) if grip[t] > 0 >= grip[t - 1]
        ]
        if closes and closes[0] + SETTLE < seg.end:
            out.append(closes[0] + SETTLE)
    return out


def retime(
    actions: np.ndarray, truth: Segmentation, timing: Timing, domain: Domain = LIBERO_DOMAIN
) -> tuple[np.ndarray, np.ndarray]:
    """The retimed ``actions`` (those between a demo's frames: one fewer than its frames) and, for
    each recorded frame, the retimed frame it now is (a segment starting at frame ``s`` starts at
    ``index[s]``; the last frame, after the last action, is ``index[-1]``). Second attempts go
    into the steps whose ``domain`` operator ends holding something."""
    actions = np.asarray(actions, dtype=float)
    rng = np.random.default_rng(timing.seed)
    inserted: dict[int, list[np.ndarray]] = {}  # recorded frame -> actions put in before it
    # OSC takes each command from where the hand is, so a hold while it lags behind a fast move
    # would shift all that follows: pauses come where it was hardly moving (as a person hesitates
    # before a grasp or a release), inside a step
    calm = np.flatnonzero(np.linalg.norm(actions[:, :3], axis=1) < CALM) + 1
    inner = [s for s in truth.segments if s.end - s.start > 2 * EDGE]
    last = len(actions) - 1
    spots = [[int(t) for t in calm if seg.start + EDGE <= t <= min(seg.end - EDGE, last)] for seg in inner]
    chosen = [at for at in spots if at]
    for _ in range(timing.pauses if chosen else 0):
        at_calm = chosen[int(rng.integers(len(chosen)))]
        at = at_calm[int(rng.integers(len(at_calm)))]
        low, high = timing.pause_frames
        hold = np.zeros(actions.shape[1])
        hold[MOTION.stop :] = actions[at - 1][MOTION.stop :] if at else actions[at][MOTION.stop :]
        inserted.setdefault(at, []).extend([hold] * int(rng.integers(low, high + 1)))
    grasps = _grasp_closes(actions, truth, domain)
    for at in rng.permutation(grasps)[: timing.regrasps]:
        inserted.setdefault(int(at), []).extend(_second_attempt(actions.shape[1]))
    out: list[np.ndarray] = []
    index = np.zeros(len(actions) + 1, dtype=int)
    owed = 0.0  # frames of slowed motion carried over, so the stretch is exact on average
    for t, action in enumerate(actions):
        out.extend(inserted.get(t, []))
        index[t] = len(out)
        owed += timing.slow
        n = max(1, int(np.floor(owed)))
        owed -= n
        slowed = action.copy()
        slowed[MOTION] = action[MOTION] / timing.slow
        out.extend([slowed] * n)
    index[len(actions)] = len(out)
    return np.asarray(out).reshape(-1, actions.shape[1]), index


def carried(truth: Segmentation, index: np.ndarray, T: int, demo: str) -> Segmentation:
    """``truth`` with each segment's start moved to its retimed frame, over a demo of ``T`` frames."""
    starts = [int(index[s.start]) for s in truth.segments]
    ends = [*(s - 1 for s in starts[1:]), T - 1]
    segments = tuple(
        Segment(op=s.op, args=s.args, start=a, end=b, confidence=s.confidence, failed=s.failed)
        for s, a, b in zip(truth.segments, starts, ends, strict=True)
    )
    return Segmentation(demo=demo, T=T, segments=segments, order=truth.order)


def resimulate(env: Any, demo: Demo, actions: np.ndarray) -> tuple[np.ndarray, bool]:
    """Run ``actions`` in ``env`` from the demo's first state in its own saved model (as LIBERO's
    replay does): the states before each action and after the last, and whether LIBERO's check
    passes at the end."""
    env.reset()
    env.env.reset_from_xml_string(demo.model_xml)
    for robot in env.env.robots:  # the gripper's accumulated command starts at zero, as recorded
        robot.gripper.current_action = np.zeros_like(robot.gripper.current_action)
    env.sim.set_state_from_flattened(demo.states_at([0])[0])
    env.sim.forward()
    states = []
    for action in actions:
        states.append(env.sim.get_state().flatten())
        env.step(action)
    states.append(env.sim.get_state().flatten())
    env.sim.forward()
    return np.asarray(states), bool(env.env._check_success())


@dataclass(frozen=True)
class RetimeReport:
    """What `retime_file` wrote: the file (None when nothing succeeded) and, per source demo, the
    retimed demo's id or why it was dropped."""

    path: Path | None
    kept: tuple[str, ...]
    dropped: tuple[str, ...]


def _bddl(demos: DemoFile) -> Iterator[str]:
    """A BDDL path for the file's task: the recorded one, or its stored text in a temporary file."""
    source, text = demos.task()
    if text is None:
        yield source
        return
    with tempfile.TemporaryDirectory(prefix="aas-retime-") as folder:
        path = Path(folder) / (Path(source).name if source.endswith(".bddl") else "task.bddl")
        path.write_text(text, encoding="utf-8")
        yield str(path)


def retime_file(
    source: str | os.PathLike[str],
    out: str | os.PathLike[str],
    timing: Timing,
    domain: Domain = LIBERO_DOMAIN,
    demos: Sequence[str] | None = None,
) -> RetimeReport:
    """Retime every demo of a generated file (each needs its ``segmentation``), re-simulate it, and
    write the ones LIBERO still judges a success to ``out`` with the ground truth carried along
    (``segmentation``) and the timing used (``timing``). ``demos`` names the demos to retime (by
    default every one); each keeps the seed of its place in the file either way."""
    records: list[DemoRecord] = []
    kept: list[str] = []
    dropped: list[str] = []
    with DemoFile(source) as file:
        attrs = file.attrs
        wanted = None if demos is None else set(demos)
        unknown = sorted((wanted or set()) - {demo.demo_id for demo in file})
        if unknown:
            known = [demo.demo_id for demo in file]
            raise DemoFileError(f"{source}: no demo {', '.join(unknown)} in it; it has {', '.join(known)}")
        for bddl in _bddl(file):
            env, _ = recording_env(bddl)
            try:
                for k, demo in enumerate(file):
                    if wanted is not None and demo.demo_id not in wanted:
                        continue
                    raw = demo.attrs.get("segmentation")
                    if raw is None:
                        dropped.append(f"{demo.demo_id}: no ground-truth segmentation")
                        continue
                    truth = Segmentation.from_data(raw, f"{source}:{demo.demo_id}")
                    step_timing = replace(timing, seed=timing.seed + k)
                    # the last recorded action follows the last frame (zeros): the T - 1 before it move
                    recorded = np.asarray(demo.dataset("actions"))[:-1]
                    actions, index = retime(recorded, truth, step_timing, domain)
                    states, success = resimulate(env, demo, actions)
                    if not success:
                        dropped.append(f"{demo.demo_id}: LIBERO's check fails after retiming")
                        continue
                    demo_id = f"demo_{len(records)}"
                    T = len(states)
                    moved = carried(truth, index, T, demo_id)
                    rewards = np.zeros(T)
                    rewards[-1] = 1.0
                    records.append(
                        with_proprio(
                            DemoRecord(
                                states=states,
                                actions=np.vstack([actions, np.zeros((1, actions.shape[1]))]),
                                model_file=demo.model_xml,
                                rewards=rewards,
                                dones=rewards.astype(np.uint8),
                                attrs={
                                    "success": True,
                                    "segmentation": moved.model_dump_json(),
                                    "source_demo": demo.demo_id,
                                    "timing": asdict(step_timing),
                                },
                            )
                        )
                    )
                    kept.append(demo_id)
            finally:
                env.close()
    if not records:
        return RetimeReport(None, (), tuple(dropped))
    keep = {k: v for k, v in attrs.items() if k in _FILE_ATTRS}
    return RetimeReport(write_demo_file(out, records, attrs=keep), tuple(kept), tuple(dropped))
