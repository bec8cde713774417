"""``vlm+state``: the VLM's cut checked by the simulator. Each boundary the VLM put between step k
and step k + 1 moves, within ``window`` frames, to where the demo shows one step handing over to
the next. In order, the first cue found there decides:

1. ``rest``: the arm comes to rest with step k done and then moves off: the end of a run of
   frames whose commanded translation rests (below `REST` of the demo's brisk one), where step
   k's effects (β, the hand let go for a step that lets go: `step_cues`) held as the arm came to
   rest and still hold, with step k + 1's preconditions, on the frame it moves off. A rest
   during which the effects come about (fingers closing, a release) belongs to the step. Where
   several rests qualify, the one the next motion leaves most decisively;
2. ``effects``: the frame nearest the VLM's where step k's effects turn true;
3. ``motion``: the end of a rest as in 1, whatever the facts (a demo whose step never shows done);
4. ``vlm``: none of these: the VLM's boundary stays.

Both are recorded (`Moved`). The state segmenter's whole-demo cut is not consulted: with the
VLM's boundary known to a window, the local cues place it better (docs/vlm.md has the figures)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from aas_plan.bddl.model import Scene
from aas_plan.planning.result import Plan
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN
from aas_plan.segments.contract import Rejection
from aas_plan.segments.model import Segmentation
from aas_plan.sim.demos import Demo
from aas_plan.sim.replay import Replay
from aas_plan.sim.state_segmenter import StepCues, step_cues

#: How far (frames) from the VLM's boundary the states are searched.
WINDOW = 20
#: A commanded translation rests below this share of the demo's brisk one (its 95th percentile).
REST = 0.15
#: The translation part of an action: an OSC controller's first three components (LIBERO's and
#: robosuite's demos command the end effector so).
TRANSLATION = slice(0, 3)


@dataclass(frozen=True)
class Moved:
    """One boundary: after step ``step``, the next segment began at ``vlm`` and begins at ``state``
    (the same where the states showed nothing within the window); ``cue``: what placed it
    (``rest``, ``effects``, ``motion`` or ``vlm``, as the module lists them)."""

    step: int
    vlm: int
    state: int
    cue: str = "vlm"


def command_sizes(actions: np.ndarray) -> np.ndarray:
    """Each action's commanded translation, as a share of the demo's brisk one (95th percentile)."""
    size = np.linalg.norm(np.asarray(actions, dtype=float)[:, TRANSLATION], axis=1)
    brisk = float(np.percentile(size, 95)) if size.size else 0.0
    out: np.ndarray = size / brisk if brisk > 0 else np.zeros_like(size)
    return out


def _first_hold(beta: np.ndarray, frames: np.ndarray, low: int, high: int, at: int) -> int | None:
    """The frame in [low, high] nearest ``at`` where ``beta`` turns true (true there and false on
    the frame evaluated before, or true at ``low``); None where it is never true there."""
    inside = np.flatnonzero((frames >= low) & (frames <= high))
    onsets = [int(frames[i]) for i in inside if beta[i] and (i == inside[0] or not beta[i - 1])]
    return min(onsets, key=lambda f: (abs(f - at), f)) if onsets else None


@dataclass(frozen=True)
class _Rests:
    """Where a demo's commanded translation rests, and how decisively each rest is left."""

    size: np.ndarray  # each action's translation, as a share of the brisk one (`command_sizes`)

    @property
    def rest(self) -> np.ndarray:
        """Per action, whether its commanded translation rests (at most `REST`)."""
        out: np.ndarray = self.size <= REST
        return out

    def ends(self, low: int, high: int) -> list[tuple[int, int, float]]:
        """Each rest that ends in [low, high]: (its first frame, the frame the arm moves off, how
        much the next three commands exceed those of the rest)."""
        out = []
        rest = self.rest
        n = len(rest)
        for c in range(max(low, 1), min(high, n - 1) + 1):
            if not rest[c - 1] or rest[c]:
                continue
            first = c - 1
            while first > 0 and rest[first - 1]:
                first -= 1
            onset = float(self.size[c : c + 3].mean() - self.size[first:c].mean())
            out.append((first, c, onset))
        return out


def _rest_end(rests: _Rests, cues: StepCues, k: int, low: int, high: int, need_facts: bool) -> int | None:
    """Cue 1 (``need_facts``) or 3 of the module: the frame in [low, high] where the arm moves off
    after a rest, left most decisively (the earlier of equals)."""

    def at(table: np.ndarray, frame: int) -> bool:
        return bool(table[max(int(np.searchsorted(cues.frames, frame, side="right")) - 1, 0)])

    found = []
    for first, c, onset in rests.ends(low, high):
        done = at(cues.beta[k], first) or at(cues.beta[k], max(first - 1, 0))  # done as it came to rest
        if need_facts and not (done and at(cues.beta[k], c) and at(cues.pre[k + 1], c)):
            continue
        found.append((onset, -c))
    return -max(found)[1] if found else None


def _place(rests: _Rests, cues: StepCues, k: int, low: int, high: int, at: int) -> tuple[int, str]:
    """Where the boundary after step ``k`` goes within [low, high], and the cue that put it there
    (the first of the module's list that finds one; the VLM's ``at`` where none does)."""
    found = _rest_end(rests, cues, k, low, high, need_facts=True)
    if found is not None:
        return found, "rest"
    found = _first_hold(cues.beta[k], cues.frames, low, high, at)
    if found is not None:
        return found, "effects"
    found = _rest_end(rests, cues, k, low, high, need_facts=False)
    return (found, "motion") if found is not None else (at, "vlm")


def refine_by_states(
    cut: Segmentation,
    demo: Demo,
    scene: Scene,
    plan: Plan,
    *,
    window: int = WINDOW,
    replay: Replay | None = None,
    cues: StepCues | None = None,
    domain: Domain = LIBERO_DOMAIN,
) -> tuple[Segmentation, tuple[Moved, ...]]:
    """``cut`` (in the plan's order) with each boundary moved as the module says, and each move."""
    cues = cues or step_cues(demo, scene, plan, replay=replay, domain=domain)
    actions = np.asarray(demo.dataset("actions")) if demo.has("actions") else np.zeros((0, 3))
    size = command_sizes(actions) if actions.ndim == 2 and actions.shape[1] >= 3 else np.zeros(0)
    rests = _Rests(size)
    segs = list(cut.segments)
    starts = [s.start for s in segs]
    moved = []
    for k in range(len(segs) - 1):
        at = starts[k + 1]
        low = max(starts[k] + 1, at - window)
        high = min(demo.T - 1, at + window, segs[k + 1].end)
        new, cue = _place(rests, cues, k, low, high, at)
        starts[k + 1] = new
        moved.append(Moved(k, at, new, cue))
    ends = [*(s - 1 for s in starts[1:]), demo.T - 1]
    refined = [
        s.model_copy(update={"start": a, "end": b}) for s, a, b in zip(segs, starts, ends, strict=True)
    ]
    return cut.model_copy(update={"segments": tuple(refined)}), tuple(moved)


@dataclass
class VLMThenStates:
    """A segmenter (`aas_plan.segments.Segmenter`) for ``vlm+state``: the VLM's validated cut,
    its boundaries moved to the states' (`refine_by_states`); the VLM's rejection where it fails."""

    vlm: Any  # a VLMSegmenter
    window: int = WINDOW

    @property
    def durations(self) -> Any:
        """The bounds Stage III checks by: the VLM segmenter's."""
        return self.vlm.durations

    def segment(self, demo: Demo, scene: Scene, plan: Plan) -> Segmentation | Rejection:
        """The VLM's cut of ``demo``, moved to where its states put each boundary."""
        cut = self.vlm.segment(demo, scene, plan)
        if not isinstance(cut, Segmentation):
            rejected: Rejection = cut
            return rejected
        return self.refine(cut, demo, scene, plan)[0]

    def refine(
        self, cut: Segmentation, demo: Demo, scene: Scene, plan: Plan
    ) -> tuple[Segmentation, tuple[Moved, ...]]:
        """A VLM's cut of ``demo`` moved to the states' (`refine_by_states`), and each move."""
        return refine_by_states(cut, demo, scene, plan, window=self.window, domain=self.vlm.domain)
