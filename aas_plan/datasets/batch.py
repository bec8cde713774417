"""Plan → segment → validate → verify → export over every demonstration file of a folder, in
worker processes or on a Ray cluster. A file that cannot be read is reported and skipped; the batch
goes on. Stage III's duration bounds are fitted to the folder first (a pass that only segments,
with no bounds: `DurationModel.fit` on what it cuts, per class and per task), unless bounds are
given; the bounds used are written beside the dataset (``durations.json``) and each manifest
row records its segment's."""

from __future__ import annotations

import hashlib
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from aas_plan._files import atomic_target
from aas_plan.datasets.episodes import Episode, demo_episodes, segment_episodes
from aas_plan.datasets.export import ExportSummary, export
from aas_plan.datasets.lerobot import LeRobotSummary, Version, write_lerobot
from aas_plan.datasets.slicing import AtomicSegment, SliceResult, demo_scene, slice_file
from aas_plan.errors import AASError
from aas_plan.planning import NoPlan, plan
from aas_plan.provenance import write_provenance
from aas_plan.segments.contract import Segmenter
from aas_plan.segments.durations import DurationModel
from aas_plan.segments.model import Segmentation
from aas_plan.sim.demos import FAILURES_SUFFIX, DemoFile
from aas_plan.sim.state_segmenter import StateSegmenter, StepCues, step_cues
from aas_plan.workers import Backend, runner
from aas_plan.workers import BackendError as BackendError  # where it was before aas_plan.workers

#: Where a batch writes the duration bounds its Stage III used, in the dataset folder.
DURATIONS_FILE = "durations.json"
#: Where a batch says what it was made from and with (`aas_plan.provenance`).
PROVENANCE_FILE = "provenance.json"

Format = Literal["hdf5", "lerobot", "lerobot-v2.1", "mimicgen"]
#: What a batch can write, and where in the dataset folder: the atomic HDF5 and its manifest
#: (`aas_plan.datasets.export`), LeRobot v3.0 and v2.1 datasets (`aas_plan.datasets.lerobot`),
#: and MimicGen source demos, one file per demo file (`aas_plan.datasets.mimicgen`).
FORMATS: dict[Format, str] = {
    "hdf5": ".",
    "lerobot": "lerobot",
    "lerobot-v2.1": "lerobot-v2.1",
    "mimicgen": "mimicgen",
}


@dataclass
class BatchReport:
    """Per file what was sliced, the files that failed (with why), and the export."""

    results: list[SliceResult] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    export: ExportSummary | None = None
    #: Per LeRobot format written, what was added.
    lerobot: dict[str, LeRobotSummary] = field(default_factory=dict)
    #: MimicGen source files written.
    mimicgen: list[Path] = field(default_factory=list)
    #: The duration bounds Stage III used (fitted to the folder, or given).
    durations: dict[str, Any] = field(default_factory=dict)
    slice_seconds: float = 0.0  # wall time of plan → segment → validate → verify over all files
    export_seconds: float = 0.0
    #: Wall time of writing each format.
    format_seconds: dict[str, float] = field(default_factory=dict)

    @property
    def frames(self) -> int:
        return sum(r.frames for r in self.results)

    @property
    def demos(self) -> int:
        return sum(r.demos for r in self.results)

    @property
    def segments(self) -> int:
        return sum(len(r.segments) for r in self.results)

    @property
    def segmented(self) -> int:
        """Demos whose segmentation Stage III accepted."""
        return sum(r.segmented for r in self.results)

    @property
    def tokens(self) -> dict[str, int]:
        """What a VLM segmenter spent over every file (replies, from the cache, prompt and
        completion tokens, as its provider reported them); empty for the state segmenter."""
        out: dict[str, int] = {}
        for said in (one for r in self.results for one in r.said.values()):
            for name, value in said.get("tokens", {}).items():
                out[name] = out.get(name, 0) + int(value)
        return out

    def table(self) -> str:
        """The paper's summary rows: demos, segments, success rate, mean segments per demo."""
        rate = self.segmented / self.demos if self.demos else 0.0
        mean = self.segments / self.segmented if self.segmented else 0.0
        rows = [
            ("files", f"{len(self.results)} ok, {len(self.failed)} failed"),
            ("demos", str(self.demos)),
            ("segments", str(self.segments)),
            ("segmentation success", f"{rate:.1%}"),
            ("mean segments per demo", f"{mean:.2f}"),
            (
                "sliced in",
                f"{self.slice_seconds:.1f} s ({self.frames / max(self.slice_seconds, 1e-9):.0f} frames/s)",
            ),
        ]
        if self.export is not None:
            rows.append(("exported", f"{self.export.written} new, {self.export.total} in the dataset"))
        for name, done in self.lerobot.items():
            video = f"; video {done.encode_rate:.0f} frames/s" if done.video_frames else ""
            rows.append((name, f"{done.written} new episodes, {done.episodes} in {done.root}{video}"))
        if self.mimicgen:
            rows.append(("mimicgen", f"{len(self.mimicgen)} source files"))
        spent = self.tokens
        if spent:
            rows.append(
                (
                    "vlm",
                    f"{spent['replies']} replies ({spent['from_cache']} from the cache),"
                    f" {spent['prompt_tokens']} + {spent['completion_tokens']} tokens",
                )
            )
        return "\n".join(f"{name:<24}{value}" for name, value in rows)


def _slice(path: str, shared: dict[str, Any]) -> SliceResult | str:
    """One file in a worker, Stage III checking lengths against ``shared["bounds"]``
    (`DurationModel.to_data`; the schema's when None), with the cues the first pass kept in
    ``shared["cues"]`` where it could; an error comes back as its message, never as a dead worker."""
    import warnings

    with warnings.catch_warnings():  # the BDDL's warnings are LIBERO's quirks, not this file's fault
        warnings.simplefilter("ignore")
        try:
            bounds = shared["bounds"]
            durations = DurationModel.from_data(bounds) if bounds is not None else None
            cues = _kept_cues(shared.get("cues"), path)
            make = shared.get("segmenter")  # another segmenter's maker (a VLM's), else the states'
            segmenter = make(durations) if make is not None else StateSegmenter(durations=durations)
            return slice_file(path, shared.get("bddl"), segmenter=segmenter, cues=cues)
        except (AASError, OSError) as err:  # this file cannot be sliced; a bug propagates
            return f"{type(err).__name__}: {err}"


def _cut(path: str, shared: dict[str, Any]) -> tuple[str, list[Segmentation]] | str:
    """The first pass over one file: its task and its demos segmented with no duration bounds
    (what the predicates cut), for the fit; their cues kept in ``shared["cues"]`` for the
    second pass; an error comes back as its message."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            segmenter = StateSegmenter(durations=DurationModel.unbounded(), jitter=0)
            with DemoFile(path) as demos:
                scene = demo_scene(demos, shared.get("bddl"))
                found = plan(scene)
                if isinstance(found, NoPlan):
                    return f"{scene.task_name}: no plan: {found.message}"
                cues = {demo.demo_id: step_cues(demo, scene, found) for demo in demos}
                cuts = [segmenter.segment(demo, scene, found, cues=cues[demo.demo_id]) for demo in demos]
            _keep_cues(shared.get("cues"), path, cues)
            return scene.task_name, [c for c in cuts if isinstance(c, Segmentation)]
        except (AASError, OSError) as err:  # this file cannot be read; a bug propagates
            return f"{type(err).__name__}: {err}"


def _cues_file(folder: str, path: str) -> Path:
    return Path(folder) / f"{hashlib.sha1(os.path.abspath(path).encode()).hexdigest()}.npz"


def _keep_cues(folder: str | None, path: str, cues: dict[str, StepCues]) -> None:
    """Keep one file's cues for the second pass (where ``folder`` is this node's: elsewhere,
    as on another node of a cluster, the second pass computes them again)."""
    if folder is None or not Path(folder).is_dir():
        return
    arrays = {f"{demo}/{name}": value for demo, c in cues.items() for name, value in vars(c).items()}
    try:
        with atomic_target(_cues_file(folder, path)) as tmp, open(tmp, "wb") as out:
            np.savez(out, **arrays)
    except OSError:
        pass


def _kept_cues(folder: str | None, path: str) -> dict[str, StepCues] | None:
    """The cues `_keep_cues` kept for ``path``, by demo; None where there are none here."""
    if folder is None:
        return None
    try:
        with np.load(_cues_file(folder, path), allow_pickle=False) as data:
            fields: dict[str, dict[str, np.ndarray]] = {}
            for key in data.files:
                demo, name = key.rsplit("/", 1)
                fields.setdefault(demo, {})[name] = data[key]
    except OSError:
        return None
    return {demo: StepCues(**values) for demo, values in fields.items()}


def demo_files(folder: str | os.PathLike[str], out: str | os.PathLike[str]) -> list[str]:
    """Every ``*.hdf5`` under ``folder``, in name order, but none of the dataset's own in ``out``
    and no file of failed rollouts (``*.failures.hdf5``, `generate`'s ``keep_failures``); or
    ``folder`` itself where it is one demo file."""
    if Path(folder).is_file():
        return [os.fspath(folder)]
    inside = Path(out).resolve()
    return sorted(
        str(p)
        for p in Path(folder).rglob("*.hdf5")
        if inside not in p.resolve().parents and not p.name.endswith(FAILURES_SUFFIX)
    )


def run_batch(
    folder: str | os.PathLike[str],
    out: str | os.PathLike[str],
    workers: int = 1,
    min_confidence: float = 0.0,
    frames: bool = False,
    progress: Callable[[str, SliceResult | str], None] | None = None,
    backend: Backend = "process",
    durations: DurationModel | None = None,
    formats: Sequence[Format] = ("hdf5",),
    whole_demos: bool = False,
    bddl: str | os.PathLike[str] | None = None,
    segmenter: Callable[[DurationModel], Segmenter] | None = None,
) -> BatchReport:
    """Slice every demo file under ``folder`` on ``workers`` processes (``backend="process"``) or Ray
    tasks (``backend="ray"``) and write what passes to ``out`` in each of ``formats`` (`FORMATS`).
    Stage III checks lengths against ``durations``, or, when None, bounds fitted to the folder in
    a first pass. LeRobot datasets hold one episode per atomic segment, or with ``whole_demos``
    one per demo whose every step was kept, its subtask language per frame; MimicGen source
    demos are always whole demos whose every step was kept. ``folder`` may be one demo file;
    ``bddl``: every file's task (default: the one each file records). ``segmenter``: a picklable
    maker of another segmenter from the bounds (a VLM's, `aas_plan.cli.vlm`), run in the workers
    instead of the state segmenter; the bounds are then not fitted, but the schema's or given."""
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise ValueError(f"unknown format {unknown or formats}: expected some of {', '.join(FORMATS)}")
    files = demo_files(folder, out)
    report = BatchReport()
    done: dict[str, SliceResult | str] = {}
    start = time.perf_counter()
    if durations is None and segmenter is not None:  # a fit would cut with the states
        durations = DurationModel.from_schema()
    fitted = durations is None
    task_file = os.fspath(bddl) if bddl is not None else None
    with runner(backend, workers) as run, tempfile.TemporaryDirectory(prefix="aas_cues_") as kept:
        shared: dict[str, Any] = {"bounds": None, "cues": None, "bddl": task_file, "segmenter": segmenter}
        if durations is None:
            shared["cues"] = kept  # the first pass's cues, for the second (on this node)
            per_file = [found for _, found in run(files, _cut, shared) if not isinstance(found, str)]
            cuts = [c for _, found in per_file for c in found]
            tasks = [task for task, found in per_file for _ in found]
            durations = DurationModel.from_schema().fit(cuts, tasks=tasks)
        report.durations = shared["bounds"] = durations.to_data()
        for path, result in run(files, _slice, shared):
            done[path] = result
            if progress:
                progress(path, result)
    for path in files:  # in file order, so the dataset's order does not depend on the workers
        result = done[path]
        if isinstance(result, str):
            report.failed[path] = result
        else:
            report.results.append(result)
    report.slice_seconds = time.perf_counter() - start
    segments = [s for r in report.results for s in r.segments]
    start = time.perf_counter()
    if "hdf5" in formats:
        report.export = export(segments, out, min_confidence=min_confidence, frames=frames)
        report.format_seconds["hdf5"] = time.perf_counter() - start
    Path(out).mkdir(parents=True, exist_ok=True)
    durations.save(Path(out) / DURATIONS_FILE)
    confident = [s for s in segments if s.confidence >= min_confidence]
    episodes: list[Episode] | None = None  # the same for both LeRobot versions
    for name in ("lerobot", "lerobot-v2.1"):
        if name in formats:
            began = time.perf_counter()
            if episodes is None:
                episodes = (
                    demo_episodes(report.results, confident) if whole_demos else segment_episodes(confident)
                )
            version: Version = "v3.0" if name == "lerobot" else "v2.1"
            report.lerobot[name] = write_lerobot(episodes, Path(out) / FORMATS[name], version=version)
            report.format_seconds[name] = time.perf_counter() - began
    if "mimicgen" in formats:
        began = time.perf_counter()
        for result in report.results:
            # the file's place under ``folder`` (robosuite names every file demo.hdf5)
            where = Path(out) / FORMATS["mimicgen"] / _under(result.source, folder)
            written = _mimicgen_file(result, confident, where, task_file)
            if written is not None:
                report.mimicgen.append(written)
        report.format_seconds["mimicgen"] = time.perf_counter() - began
    tokens = report.tokens
    record = dict(
        folder=os.fspath(folder),
        sources=[
            {
                "file": r.source,
                "demos": r.demos,
                "rejected": dict(r.rejected),
                "left_out": dict(r.left_out),
                "segments": [s.key for s in r.segments],
                **({"said": r.said} if r.said else {}),
            }
            for r in report.results
        ],
        **({"vlm_tokens": tokens} if tokens else {}),
        failed=report.failed,
        settings={
            "durations": report.durations,
            "durations_fitted": fitted,
            "min_confidence": min_confidence,
            "frames": frames,
            "formats": list(formats),
            "whole_demos": whole_demos,
            "bddl": task_file,
            "backend": backend,
            "workers": workers,
        },
    )
    write_provenance(Path(out) / PROVENANCE_FILE, "aas-plan batch", **record)
    for summary in report.lerobot.values():  # each LeRobot dataset says where it came from, wherever it goes
        write_provenance(summary.root / "meta" / PROVENANCE_FILE, "aas-plan batch", **record)
    report.export_seconds = time.perf_counter() - start
    return report


def _under(path: str, folder: str | os.PathLike[str]) -> Path:
    """``path`` relative to ``folder`` (its name where ``folder`` is the file itself)."""
    return Path(path).relative_to(folder) if Path(folder).is_dir() else Path(Path(path).name)


def _mimicgen_file(
    result: SliceResult, segments: Sequence[AtomicSegment], target: Path, bddl: str | None = None
) -> Path | None:
    """The MimicGen source file ``target`` of one sliced file (its task: ``bddl``, else the one it
    records): its demos whose every step was kept (is among ``segments``)."""
    from aas_plan.datasets.mimicgen import write_mimicgen

    whole = {demo: cut for demo, (cut, _) in result.whole(segments).items()}
    if not whole or result.plan is None:
        return None
    with DemoFile(result.source) as demos:
        scene = demo_scene(demos, bddl)
    return write_mimicgen(result.source, target, whole, scene, result.plan)
