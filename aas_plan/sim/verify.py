"""Verify a segmentation on replayed states: each segment's preconditions at its start frame,
its effects at its end frame, and the task's goal at the last frame. How each schema fact is
read off the simulator, as a precondition and as an effect, is `aas_plan.sim.facts`'.

A demo may be recorded from before its scene has settled (robosuite 1.4 records the objects
still dropping the centimetre its placement leaves): where the first segment's preconditions
fail at frame 0, they are read at the first frame where they all hold, provided the hand has
touched nothing until then — nothing the demonstrator did made them hold; the report says which
frame (`SegmentCheck.pre_frame`). A step's effects are read at its segment's last frame, or,
where they fail there, at the frame the next segment begins on: the state segmenter cuts where a
step's effects first hold, and that frame opens the next segment (`SegmentCheck.post_frame`).

A segment marked as a failed attempt (`Segment.failed`: a retry follows it, as humans and the
recovering options do) passes where its preconditions held and its effects did not all come
about, as marked; it does not count toward the demo's verdict beyond that."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial

from aas_plan.bddl import load_bddl
from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import Problem, scene_problem
from aas_plan.domain.literals import Binding, bind, fact_text, ground
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN
from aas_plan.schema.model import Lit
from aas_plan.segments.model import Segmentation, SegmentationError
from aas_plan.sim.demos import Demo, DemoFile
from aas_plan.sim.facts import SchemaFacts
from aas_plan.sim.frames import hand_clear
from aas_plan.sim.mj import hand_geoms
from aas_plan.sim.replay import Replay


@dataclass(frozen=True)
class AtomCheck:
    """One literal checked on a frame: what the schema expects and what the state shows."""

    atom: str
    expected: bool
    actual: bool

    @property
    def passed(self) -> bool:
        """The state shows what the schema expects."""
        return self.expected == self.actual


@dataclass(frozen=True)
class SegmentCheck:
    """A segment's preconditions at ``start`` (at ``pre_frame`` where the scene settled later,
    the module's note) and effects at ``end`` (at ``post_frame``, the next segment's first, where
    they first hold on the cut between them)."""

    index: int
    step: str
    start: int
    end: int
    pre: tuple[AtomCheck, ...]
    post: tuple[AtomCheck, ...]
    pre_frame: int | None = None
    post_frame: int | None = None
    #: Why the segmentation marks this segment a failed attempt (`Segment.failed`), or None.
    attempt: str | None = None

    @property
    def passed(self) -> bool:
        """Every precondition and effect holds where it should; for a failed attempt, its
        preconditions held and some effect did not come about, as its mark says."""
        if self.attempt is not None:
            return all(c.passed for c in self.pre) and not all(c.passed for c in self.post)
        return all(c.passed for c in (*self.pre, *self.post))


@dataclass(frozen=True)
class VerificationReport:
    """Per-segment checks and the goal at the last frame."""

    demo: str
    segments: tuple[SegmentCheck, ...]
    goal: tuple[AtomCheck, ...]

    @property
    def passed(self) -> bool:
        """Every segment passed and the goal holds at the last frame."""
        return all(s.passed for s in self.segments) and all(g.passed for g in self.goal)

    def to_json(self) -> str:
        """The report as JSON (each check with its atom, expected and actual value)."""
        return json.dumps(
            {
                "demo": self.demo,
                "passed": self.passed,
                "segments": [{**_without_none_attempt(asdict(s)), "passed": s.passed} for s in self.segments],
                "goal": [asdict(g) for g in self.goal],
            },
            indent=2,
        )

    def table(self) -> str:
        """A readable table: one block per segment, failing atoms marked."""
        lines = [f"{self.demo}: {'PASS' if self.passed else 'FAIL'}"]
        for s in self.segments:
            verdict = "pass" if s.passed else "FAIL"
            if s.attempt is not None:
                verdict = (
                    f"failed attempt, as marked ({s.attempt})"
                    if s.passed
                    else f"FAIL: marked a failed attempt ({s.attempt}), but it is not one"
                )
            lines.append(f"  [{s.index}] {s.step} frames {s.start}-{s.end}: {verdict}")
            pre_at = s.start if s.pre_frame is None else s.pre_frame
            post_at = s.end if s.post_frame is None else s.post_frame
            for when, checks, frame in (("pre ", s.pre, pre_at), ("post", s.post, post_at)):
                for c in checks:
                    mark = "  " if c.passed else "✗ "
                    lines.append(
                        f"      {mark}{when} @{frame:<5} {c.atom:<60} expected {c.expected}, got {c.actual}"
                    )
        goal_ok = all(g.passed for g in self.goal)
        lines.append(f"  goal at the last frame: {'holds' if goal_ok else 'FAILS'}")
        lines += [f"      {'  ' if g.passed else '✗ '}{g.atom}" for g in self.goal]
        return "\n".join(lines)


def _without_none_attempt(data: dict[str, object]) -> dict[str, object]:
    """A segment check's JSON, ``attempt`` left out where it is no failed attempt."""
    return {k: v for k, v in data.items() if not (k == "attempt" and v is None)}


def check_fits(
    segmentation: Segmentation, demo: Demo, problem: Problem, domain: Domain = LIBERO_DOMAIN
) -> None:
    """SegmentationError, naming the segment, where a segmentation cannot be about this demo and
    task: another length, an operator the schema lacks, the wrong number of arguments, or an
    argument the task does not name."""
    if segmentation.T != demo.T:
        raise SegmentationError(
            f"segmentation of {segmentation.demo!r} covers T={segmentation.T} frames,"
            f" but demo {demo.demo_id!r} has {demo.T}"
        )
    schema, known = domain.schema, set(problem.objects)
    for i, seg in enumerate(segmentation.segments):
        label = f"segment {i} {seg.op}({', '.join(seg.args)})"
        try:
            op = schema.operator(seg.op)
        except KeyError:
            names = ", ".join(o.name for o in schema.operators)
            raise SegmentationError(f"{label}: unknown operator {seg.op!r}; the schema has {names}") from None
        visible = [p.name for p in op.visible_params]
        if len(seg.args) != len(visible):
            raise SegmentationError(
                f"{label}: {seg.op} takes {len(visible)} argument(s) ({' '.join(visible)}),"
                f" got {len(seg.args)}"
            )
        unknown = [a for a in seg.args if a not in known]
        if unknown:
            raise SegmentationError(f"{label}: the task has no {', '.join(map(repr, unknown))}")


def verify(
    demo: Demo | str | os.PathLike[str],
    segmentation: Segmentation | str | os.PathLike[str],
    scene: Scene | str | os.PathLike[str] | None = None,
    replay: Replay | None = None,
    domain: Domain = LIBERO_DOMAIN,
) -> VerificationReport:
    """Check every segment's preconditions at its start frame and its effects at its end frame,
    and the goal at the last frame, on the demo's replayed states. SegmentationError (`check_fits`)
    where the segmentation cannot be about this demo and task.

    Each of ``demo`` (a demo file: its demo the segmentation names), ``segmentation`` (a JSON
    file) and ``scene`` (a BDDL file; by default the task the demo file records) may be a path."""
    if not isinstance(segmentation, Segmentation):
        segmentation = Segmentation.load(segmentation)
    if isinstance(scene, (str, os.PathLike)):
        scene = load_bddl(scene)
    if isinstance(demo, (str, os.PathLike)):
        with DemoFile(demo) as demos:
            return verify(demos[segmentation.demo], segmentation, scene or demos.scene(), replay, domain)
    if scene is None:
        raise TypeError("verify needs the scene (or a demo file's path, whose recorded task it reads)")
    schema = domain.schema
    replay = replay or Replay.from_demo(demo, scene)
    problem = scene_problem(scene, replay.catalog, domain)  # what the model shows of new categories
    check_fits(segmentation, demo, problem, domain)
    facts = SchemaFacts(replay, problem, domain)
    static = schema.static
    checks = []
    for i, seg in enumerate(segmentation.segments):
        op = schema.operator(seg.op)
        binding = bind(op, seg.args, problem.init, static)
        pre_lits = [(x, x.positive) for x in op.pre if facts.decides(ground(x, binding))]  # not static
        post = [(x, True) for x in op.add] + [(x, False) for x in op.delete]
        post = [(x, value) for x, value in post if facts.decides(ground(x, binding))]

        read = partial(_checks, replay, demo, facts, pre_lits, binding, precondition=True)
        pre, pre_frame = read(seg.start), None
        if seg.start == 0 and not all(c.passed for c in pre):
            pre_frame, pre = _settled(replay, demo, seg.end, read) or (None, pre)
        effects, post_frame = _checks(replay, demo, facts, post, binding, seg.end), None
        if seg.failed is None and seg.end + 1 < demo.T and not all(c.passed for c in effects):
            at_cut = _checks(replay, demo, facts, post, binding, seg.end + 1)
            if all(c.passed for c in at_cut):
                effects, post_frame = at_cut, seg.end + 1
        step = f"{seg.op}({', '.join(seg.args)})"
        checks.append(
            SegmentCheck(i, step, seg.start, seg.end, pre, effects, pre_frame, post_frame, attempt=seg.failed)
        )
    replay.set_state(demo.states_at([demo.T - 1])[0])
    goal = tuple(AtomCheck(str(a), True, replay.holds(a.predicate, *a.args)) for a in scene.goal_atoms())
    return VerificationReport(demo.demo_id, tuple(checks), goal)


def _settled(
    replay: Replay, demo: Demo, end: int, read: Callable[[int], tuple[AtomCheck, ...]]
) -> tuple[int, tuple[AtomCheck, ...]] | None:
    """The first frame after 0 (up to ``end``) where the checks ``read`` gives all pass, and
    them, if the hand touched nothing on every frame up to it; None otherwise."""
    hand = hand_geoms(replay.model)
    for frame in range(1, end + 1):
        pre = read(frame)  # sets the replay on the frame
        if not hand_clear(replay.data, hand):
            return None
        if all(c.passed for c in pre):
            return frame, pre
    return None


def _checks(
    replay: Replay,
    demo: Demo,
    facts: SchemaFacts,
    wanted: list[tuple[Lit, bool]],
    binding: Binding,
    frame: int,
    precondition: bool = False,
) -> tuple[AtomCheck, ...]:
    """Each literal of ``wanted`` (bound by ``binding``) against the value it should have, read
    on ``frame`` — as a precondition, or as an effect (`SchemaFacts.holds`)."""
    replay.set_state(demo.states_at([frame])[0])
    return tuple(
        AtomCheck(
            fact_text(ground(x, binding)), value, facts.holds(ground(x, binding), precondition=precondition)
        )
        for x, value in wanted
    )
