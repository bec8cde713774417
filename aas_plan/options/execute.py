"""Run a plan's options in sequence on a live env: each option's policy until it ends, then its
termination β (the operator's termination literals on the sim predicates, and for every
operator but pick a gripper that touches nothing) or its timeout."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from aas_plan.domain.facts import Fact
from aas_plan.options.policies import POLICIES
from aas_plan.options.world import World
from aas_plan.planning.result import Plan
from aas_plan.schema.libero import LIBERO_SCHEMA
from aas_plan.schema.model import Operator, Schema
from aas_plan.sim.verify import bind, literal_checks

#: ``step(action)`` advances the env by one control step.
StepFn = Callable[[np.ndarray], object]


@dataclass
class OptionRun:
    """How one option went: its frames ``[start, end]``, whether β held, and why not."""

    step: str
    start: int
    end: int
    terminated: bool
    reason: str = ""


@dataclass
class Episode:
    """States and actions of a run (``states[t]`` before ``actions[t]``) and its options."""

    states: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    options: list[OptionRun] = field(default_factory=list)

    @property
    def boundaries(self) -> list[int]:
        """The frames where each option after the first takes over."""
        return [o.start for o in self.options[1:]]

    @property
    def completed(self) -> bool:
        """Every option reached its termination condition."""
        return bool(self.options) and all(o.terminated for o in self.options)


def termination(op: Operator, binding: dict[str, str]) -> list[tuple[Fact, bool]]:
    """The operator's termination literals, ground, with the truth value each must have."""
    return literal_checks(op.termination, binding)


def _done(w: World, checks: Sequence[tuple[Fact, bool]], lets_go: bool) -> bool:
    """β: the termination literals hold, and an option that lets go has left the arm clear."""
    return all(w.holds(fact) == value for fact, value in checks) and (not lets_go or w.arm_clear())


def execute(
    w: World,
    step_env: StepFn,
    plan: Plan,
    schema: Schema = LIBERO_SCHEMA,
    episode: Episode | None = None,
    reserve_last: int = 0,
) -> Episode:
    """Run every step of ``plan``; stop at the first option that fails to terminate in time.
    Each option may run for its operator's ``max_frames`` (the last one ``reserve_last`` fewer,
    leaving room for frames the caller appends)."""
    episode = episode or Episode()
    static = {p.name for p in schema.predicates if p.static}

    def act(action: np.ndarray) -> None:
        episode.states.append(w.state())
        episode.actions.append(np.asarray(action, dtype=float))
        step_env(action)

    for index, step in enumerate(plan.steps):
        op = schema.operator(step.op)
        binding = bind(op, step.args, w.problem, static)
        checks = termination(op, binding)
        lets_go = not any(lit.predicate == "grasped" for lit in op.add)  # all but pick end empty-handed
        start = len(episode.actions)
        limit = op.duration.max_frames - (reserve_last if index == len(plan.steps) - 1 else 0)
        reason = ""
        try:
            for action in POLICIES[step.op](w, *step.args):
                if len(episode.actions) - start >= limit:
                    reason = f"timed out after {limit} frames"
                    break
                act(action)
        except (ValueError, KeyError) as err:
            reason = str(err)
        done = _done(w, checks, lets_go)
        if done:
            reason = ""  # cut off at the limit, but it got there
        while not done and not reason and len(episode.actions) - start < limit:
            act(w.arm.action(w.arm.pos, w.arm.yaw, 0.0, 0.0))
            done = _done(w, checks, lets_go)
        if not done and not reason:
            failing = [
                f"{'' if v else 'not '}{f[0]}({', '.join(f[1:])})" for f, v in checks if w.holds(f) != v
            ]
            reason = "termination not reached: " + "; ".join(failing)
        episode.options.append(OptionRun(str(step), start, len(episode.actions) - 1, done, reason))
        if not done:
            break
    return episode
