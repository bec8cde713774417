"""Demonstrations with known boundaries: plan a task, run the options in the real LIBERO env
(the ``libero`` extra) from LIBERO's own init states or sampled ones, judge success with
LIBERO's ``_check_success``, and write LIBERO-format HDF5 with the ground-truth segments."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import h5py
import numpy as np

from aas_plan.bddl.model import Scene
from aas_plan.bddl.parser import load_bddl
from aas_plan.errors import NoPlanError
from aas_plan.libero_paths import libero_root
from aas_plan.options.execute import MAX_RECOVERIES, Episode, OptionRun, execute
from aas_plan.options.world import World
from aas_plan.planning.planners import plan as make_plan
from aas_plan.planning.result import NoPlan, Plan
from aas_plan.provenance import write_provenance
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN
from aas_plan.segments.model import Segment, Segmentation
from aas_plan.sim.demos import FAILURES_SUFFIX, Demo, DemoRecord, write_demo_file, write_demo_group
from aas_plan.sim.libero_env import libero_env
from aas_plan.sim.mj import free_joints, warning_counts
from aas_plan.sim.proprio import proprio, with_proprio
from aas_plan.sim.replay import Replay
from aas_plan.sim.verify import VerificationReport, verify

#: LIBERO's objects drop after a reset (~7 cm on the kitchen tables, ~35 cm on the living room's
#: low table): before recording, step at least this many times (a falling object moves at
#: ~0.5 m/s after one 20 Hz step) and on until nothing moves faster than ``SETTLED`` (m/s), at
#: most ``SETTLE_MAX`` steps.
SETTLE_STEPS = 3
SETTLE_MAX = 80
SETTLED = 0.01
CAMERAS = {"agentview": "agentview_rgb", "robot0_eye_in_hand": "eye_in_hand_rgb"}
#: What a demo file `generate` wrote says made it (its ``generator`` attribute).
GENERATOR = "aas_plan.options"


@dataclass
class Rollout:
    """One generated demonstration and how it went."""

    index: int
    init: str  # "libero:<i>" or "sampled:<seed>"
    success: bool
    episode: Episode
    model_xml: str
    obs: dict[str, list[np.ndarray]] = field(default_factory=dict)
    #: An error that ended the rollout outside the options (the env itself), as text.
    error: str = ""
    #: LIBERO's low-dim datasets of the states (`proprio`), computed on the model that ran them.
    low_dim: dict[str, np.ndarray] = field(default_factory=dict)
    #: MuJoCo's warnings raised while the rollout ran (``mjWARN_CONTACTFULL``: how often): a
    #: rollout simulated under any is no success, whatever LIBERO's check says.
    warnings: dict[str, int] = field(default_factory=dict)
    #: Where LIBERO judged the task done but the ground truth did not verify on the states
    #: (`verify_record`): what failed. Such a rollout is no success.
    unverified: str = ""

    @property
    def reason(self) -> str:
        """Why a failed rollout failed ("" for a success): why execution stopped, or the last
        option's reason where it did not reach its termination (a recovery found the goal holding
        and nothing left to do), or that LIBERO's check failed."""
        if self.success:
            return ""
        if self.unverified:
            return f"LIBERO judged it done, but its ground truth does not verify: {self.unverified}"
        runs = self.episode.options
        if not (self.episode.stopped or self.error) and runs and not runs[-1].terminated:
            return f"{runs[-1].step}: {runs[-1].reason}"
        if self.warnings and not (self.episode.stopped or self.error):
            said = ", ".join(f"{name} x{times}" for name, times in sorted(self.warnings.items()))
            return f"MuJoCo warned while it ran: {said}"
        return self.episode.stopped or self.error or "goal not reached"

    def segmentation(self, demo_id: str) -> Segmentation | None:
        """The ground truth: every option that ran, in order, over its frames (the last one also
        holds the final frame), one that did not reach its termination marked a failed attempt
        with why (`Segment.failed`); None when execution stopped before its plan's end."""
        if not self.episode.completed:
            return None
        T = len(self.episode.states)
        runs = self.episode.options
        ends = [r.end for r in runs[:-1]] + [T - 1]
        segments = [
            Segment(op=r.step.op, args=r.step.args, start=r.start, end=end, failed=_failed(r))
            for r, end in zip(runs, ends, strict=True)
        ]
        return Segmentation(demo=demo_id, T=T, segments=tuple(segments))


def _failed(run: OptionRun) -> str | None:
    """A failed attempt's mark (why it failed), or None for an option that reached β."""
    return None if run.terminated else run.reason or "termination not reached"


def verify_record(
    record: DemoRecord,
    truth: Segmentation,
    scene: Scene,
    domain: Domain = LIBERO_DOMAIN,
    replay: Replay | None = None,
) -> VerificationReport:
    """`verify` of ``truth`` on ``record``'s states as a demo file holds them (written to an
    HDF5 file in memory, no images): a rollout is a success only where this passes. ``replay``:
    on the model that ran them (compiled from the record's XML when None)."""
    with h5py.File(f"{truth.demo}.hdf5", "w", driver="core", backing_store=False) as file:
        group = file.create_group("data").create_group(truth.demo)
        write_demo_group(group, replace(record, obs={}))
        return verify(Demo(group, f"<rollout {truth.demo}>"), truth, scene, replay=replay, domain=domain)


def unverified(report: VerificationReport) -> str:
    """What fails in a verification report, in a line: each failing segment's atoms, the goal's."""
    parts = []
    for seg in report.segments:
        if not seg.passed:
            atoms = [c.atom for c in (*seg.pre, *seg.post) if not c.passed]
            what = "not a failed attempt" if seg.attempt is not None else ", ".join(atoms)
            parts.append(f"[{seg.index}] {seg.step}: {what}")
    parts += [f"goal {g.atom}" for g in report.goal if not g.passed]
    return "; ".join(parts)


def init_states(bddl: str | os.PathLike[str]) -> np.ndarray | None:
    """LIBERO's benchmark init states for a shipped task (``init_files/<suite>/<task>.pruned_init``)."""
    path = Path(bddl)
    candidate = libero_root() / "init_files" / path.parent.name / f"{path.stem}.pruned_init.npz"
    if not candidate.exists():
        return None
    with np.load(candidate, allow_pickle=False) as data:
        return np.asarray(data["states"])


#: ``disturb(world, frame)``, called after each step: change the live scene (a robustness study
#: knocking a held object away, say); `execute` then sees what happened and recovers.
Disturb = Callable[[World, int], None]


class _Recorder:
    """Steps the env and keeps the camera images each step returns (``obs[t]`` follows ``actions[t]``)."""

    def __init__(self, env: Any, images: bool, world: World, disturb: Disturb | None = None) -> None:
        self.env, self.world, self.disturb, self.frame = env, world, disturb, 0
        self.obs: dict[str, list[np.ndarray]] = {name: [] for name in CAMERAS.values()} if images else {}

    def __call__(self, action: np.ndarray) -> None:
        out = self.env.step(action)
        self.frame += 1
        if self.disturb is not None:
            self.disturb(self.world, self.frame)
        for camera, name in CAMERAS.items():
            if name in self.obs:
                self.obs[name].append(np.asarray(out[0][f"{camera}_image"], dtype=np.uint8))


def rollouts(
    bddl: str | os.PathLike[str],
    n: int,
    seed: int = 0,
    init: Literal["libero", "sampled"] = "libero",
    images: bool = False,
    scene: Scene | None = None,
    plan: Plan | None = None,
    max_recoveries: int = MAX_RECOVERIES,
    disturb: Disturb | None = None,
    domain: Domain = LIBERO_DOMAIN,
) -> Iterator[Rollout]:
    """Run the plan ``n`` times; rollout ``i`` starts from LIBERO's init state ``(seed + i) mod 50``
    (or a reset with seed ``seed + i`` when the task has none or ``init="sampled"``), each step
    by ``domain``'s policies. A rollout that the options (`OptionError`) or the env (robosuite's
    errors, MuJoCo's fatal ones) cannot complete is a failed rollout with its reason; any other
    exception is a bug and propagates. ``disturb`` may change the scene after each step (see
    `Disturb`). A task with no plan raises `NoPlanError`."""
    from mujoco import FatalError
    from robosuite.utils.errors import robosuiteError

    path = os.fspath(bddl)
    scene = scene or load_bddl(path)
    if plan is None:
        found = make_plan(scene, domain=domain)
        if isinstance(found, NoPlan):
            raise NoPlanError(f"{path}: no plan: {found.message}")
        plan = found
    states = init_states(path) if init == "libero" else None
    env = None
    try:
        for i in range(n):
            label = f"sampled:{seed + i}" if states is None else f"libero:{(seed + i) % len(states)}"
            try:
                rebuild = env is None  # a new env's model is not yet one compiled from saved XML
                env = env or libero_env(path, cameras=list(CAMERAS) if images else (), observables=False)
                yield _rollout(
                    env, scene, plan, i, seed + i, states, label, images, max_recoveries, disturb,
                    rebuild, domain,
                )  # fmt: skip
            except (robosuiteError, FatalError) as err:  # the env itself failed (no placement found)
                if env is not None:
                    env.close()
                env = None  # a fresh one for the next rollout
                yield Rollout(i, label, False, Episode(), "", error=f"{type(err).__name__}: {err}")
    finally:
        if env is not None:
            env.close()


def _settle(env: Any) -> None:
    """Zero actions until the objects have landed (see `SETTLE_STEPS`)."""
    model, data = env.sim.model._model, env.sim.data._data
    free = [int(model.jnt_dofadr[j]) for j in free_joints(model)]
    linear = np.array([a + k for a in free for k in range(3)], dtype=int)
    for step in range(SETTLE_MAX):
        env.step(np.zeros(7))
        moving = float(np.abs(data.qvel[linear]).max()) if len(linear) else 0.0
        if step + 1 >= SETTLE_STEPS and moving < SETTLED:
            return


def _restart_from(env: Any, xml: str, rebuild: bool) -> None:
    """Put the env where a replay of the saved ``xml`` and the current state starts (LIBERO's
    ``reset_from_xml_string``, then the state): recorded steps then replay exactly. The recompile
    is needed once per env: a model built by robosuite differs from one compiled from its saved
    XML (inertia frames, constraint weights), while later resets only move fixed fixtures, which
    the XML records. The gripper's accumulated command starts at zero, as in a fresh env."""
    flat = env.sim.get_state().flatten()
    if rebuild:
        env.env.reset_from_xml_string(xml)
    else:  # reset_from_xml_string without the compile (~0.5 s) and the garbage collection
        env.env.deterministic_reset = True
        try:
            env.env.reset()
        finally:
            env.env.deterministic_reset = False
    for robot in env.env.robots:
        robot.gripper.current_action = np.zeros_like(robot.gripper.current_action)
    env.sim.set_state_from_flattened(flat)
    env.sim.forward()


def _rollout(
    env: Any,
    scene: Scene,
    plan: Plan,
    index: int,
    seed: int,
    states: np.ndarray | None,
    label: str,
    images: bool,
    max_recoveries: int,
    disturb: Disturb | None = None,
    rebuild: bool = True,
    domain: Domain = LIBERO_DOMAIN,
) -> Rollout:
    env.seed(seed)
    env.reset()
    if states is not None:
        env.set_init_state(states[seed % len(states)])
    _settle(env)
    xml = env.sim.model.get_xml()
    _restart_from(env, xml, rebuild)
    world = World(env.sim.model._model, env.sim.data._data, scene, domain)
    warned = warning_counts(world.data)  # since the data's last reset: count this rollout's own
    record = _Recorder(env, images, world, disturb)
    episode = execute(world, record, plan, reserve_last=1, max_recoveries=max_recoveries)
    episode.states.append(world.state())  # the final frame, after the last action
    episode.actions.append(np.zeros(7))
    if images:
        record(np.zeros(7))  # the final frame's images
    env.sim.forward()  # LIBERO's own check on fresh kinematics, as a replay of the file sees it
    raised = {k: n - warned.get(k, 0) for k, n in warning_counts(world.data).items() if n > warned.get(k, 0)}
    success = bool(env.env._check_success()) and episode.completed and not raised
    # on the live model, compiled from ``xml`` (or, after a later reset, moved as it records):
    # the same poses as the file's model gives, without compiling it again
    states = np.asarray(episode.states)
    low = proprio(env.sim.model._model, states)
    roll = Rollout(index, label, success, episode, xml, record.obs, low_dim=low, warnings=raised)
    truth = roll.segmentation("demo_0") if success else None
    if truth is not None:  # a success only where its ground truth verifies on its states
        written = DemoRecord(states, np.asarray(episode.actions), xml)
        # on the live model: compiled from ``xml`` (`_restart_from`), as a replay of the file is
        check = verify_record(written, truth, scene, domain, Replay(env.sim.model._model, scene))
        if not check.passed:
            roll = replace(roll, success=False, unverified=unverified(check))
    return roll


@dataclass(frozen=True)
class GenerationReport:
    """What ``generate`` wrote: the file, and per rollout whether it succeeded."""

    path: Path | None
    task: str
    attempts: int
    successes: int
    failures: tuple[str, ...]
    #: Per rollout, how often it planned again from observed facts.
    recoveries: tuple[int, ...] = ()
    #: Frames simulated over every rollout, failed ones included.
    frames: int = 0
    #: Where the failed rollouts were kept (``keep_failures``), if any were.
    failed_path: Path | None = None
    #: MuJoCo's warnings over the run: per warning, in how many rollouts and how often in all.
    warnings: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def success_rate(self) -> float:
        return self.successes / self.attempts if self.attempts else 0.0


def generate(
    bddl: str | os.PathLike[str],
    n: int,
    out: str | os.PathLike[str] | None = None,
    seed: int = 0,
    init: Literal["libero", "sampled"] = "libero",
    images: bool = False,
    keep_failures: bool = False,
    progress: Callable[[Rollout], None] | None = None,
    max_recoveries: int = MAX_RECOVERIES,
    disturb: Disturb | None = None,
    domain: Domain = LIBERO_DOMAIN,
) -> GenerationReport:
    """Generate ``n`` rollouts of the task and write the successful ones as LIBERO-format HDF5
    with the ground-truth segmentation of each demo in its ``segmentation`` attribute (JSON) and
    the hand-over frames in ``boundaries``; with ``keep_failures`` the failed ones go to a file of
    their own beside it (`failures_path`), so the demo file holds successes only. Each step runs
    ``domain``'s policy; an exception inside one that is no `OptionError` propagates (a bug).
    A task with no plan raises `NoPlanError`; MuJoCo's warnings are counted in the report."""
    path = os.fspath(bddl)
    digest = bddl_digest(path)  # of the text read now, whatever becomes of the file meanwhile
    scene = load_bddl(path)
    found = make_plan(scene, domain=domain)
    if isinstance(found, NoPlan):
        raise NoPlanError(f"{path}: no plan: {found.message}")
    records: list[DemoRecord] = []
    failed: list[DemoRecord] = []
    failures: list[str] = []
    recoveries: list[int] = []
    successes = frames = 0
    warned: dict[str, dict[str, int]] = {}
    for roll in rollouts(path, n, seed, init, images, scene, found, max_recoveries, disturb, domain):
        if progress:
            progress(roll)
        successes += roll.success
        for name, times in roll.warnings.items():
            seen = warned.setdefault(name, {"rollouts": 0, "times": 0})
            seen["rollouts"], seen["times"] = seen["rollouts"] + 1, seen["times"] + times
        recoveries.append(roll.episode.recoveries)
        frames += len(roll.episode.states)
        if not roll.success:
            failures.append(f"rollout {roll.index} ({roll.init}): {roll.reason}")
            if not keep_failures or not roll.episode.states:
                continue
        kept = records if roll.success else failed
        demo_id = f"demo_{len(kept)}"
        truth = roll.segmentation(demo_id)
        T = len(roll.episode.states)
        attrs: dict[str, Any] = {
            "success": roll.success,
            "init": roll.init,
            "boundaries": roll.episode.boundaries,
            "recoveries": roll.episode.recoveries,
            "mujoco_warnings": json.dumps(roll.warnings),
            "options": [
                {
                    "step": str(o.step),
                    "text": o.step.text,
                    "start": o.start,
                    "end": o.end,
                    "terminated": o.terminated,
                    "reason": o.reason,
                }
                for o in roll.episode.options
            ],
        }
        if truth is not None:
            attrs["segmentation"] = truth.model_dump_json()
        rewards = np.zeros(T)
        rewards[-1] = float(roll.success)
        kept.append(  # with LIBERO's low-dim observations, which its loaders read
            with_proprio(
                DemoRecord(
                    states=np.asarray(roll.episode.states),
                    actions=np.asarray(roll.episode.actions),
                    model_file=roll.model_xml,
                    rewards=rewards,
                    dones=rewards.astype(np.uint8),
                    obs={k: np.asarray(v) for k, v in roll.obs.items() if v},
                    attrs=attrs,
                ),
                low=roll.low_dim or None,
            )
        )
    written = failures_file = None
    if out is not None:
        problem_info = {
            "problem_name": scene.problem,
            "domain_name": scene.domain,
            "language_instruction": scene.language,
        }
        env_args = {
            "type": 1,
            "env_name": scene.problem,
            "problem_name": scene.problem,
            "bddl_file": path,
            "env_kwargs": {},
        }
        file_attrs = {
            "problem_info": problem_info,
            "env_args": env_args,
            "bddl_file_name": path,
            "bddl_file_content": Path(path).read_text(encoding="utf-8"),
            "plan": json.dumps([str(s) for s in found.steps]),
            "generator": GENERATOR,
        }
        written = write_demo_file(out, records, attrs=file_attrs)
        if failed:
            failures_file = write_demo_file(failures_path(out), failed, attrs=file_attrs)
    report = GenerationReport(
        written, scene.task_name, n, successes, tuple(failures), tuple(recoveries), frames, failures_file,
        warned,
    )  # fmt: skip
    if out is not None:  # the run's statistics and settings beside the data, whatever was kept
        write_provenance(
            stats_path(out),
            "aas-plan generate",
            task=scene.task_name,
            bddl=path,
            bddl_sha256=digest,
            written=None if written is None else os.fspath(written),
            failed_rollouts=None if failures_file is None else os.fspath(failures_file),
            attempts=n,
            successes=successes,
            failures=list(failures),
            recoveries=list(recoveries),
            frames=frames,
            mujoco_warnings=warned,
            settings={
                "seed": seed,
                "init": init,
                "images": images,
                "keep_failures": keep_failures,
                "max_recoveries": max_recoveries,
            },
        )
    return report


def bddl_digest(bddl: str | os.PathLike[str]) -> str:
    """The SHA-256 of a task file's bytes, which `generate` records: demos say which text made them."""
    return hashlib.sha256(Path(bddl).read_bytes()).hexdigest()


def failures_path(out: str | os.PathLike[str]) -> Path:
    """Where `generate` keeps failed rollouts: ``OUT.hdf5`` → ``OUT.failures.hdf5``."""
    return Path(out).with_suffix(FAILURES_SUFFIX)


def stats_path(out: str | os.PathLike[str]) -> Path:
    """Where `generate` writes a run's statistics: ``OUT.hdf5`` → ``OUT.generation.json``."""
    return Path(out).with_suffix(".generation.json")
