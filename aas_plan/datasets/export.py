"""Write atomic segments as a dataset: LIBERO/robomimic HDF5 with one demo per segment, a JSONL
manifest, and (where the demos hold images) one frame folder per segment, grouped by instruction
as in the public GATE-VLAP release. Every write is atomic; the manifest is written last and
records what is done, so a re-run skips what it lists and never duplicates."""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from collections import Counter, defaultdict
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from aas_plan._files import atomic_target, default_mode, read_jsonl, write_text_atomic
from aas_plan.datasets.slicing import AtomicSegment
from aas_plan.sim.demos import DemoFile, DemoFileError, DemoRecord, write_demo_group
from aas_plan.sim.proprio import with_proprio

HDF5_NAME, MANIFEST_NAME, FRAMES_DIR = "atomic.hdf5", "manifest.jsonl", "frames"


@dataclass(frozen=True)
class ExportSummary:
    """What one export call did."""

    written: int
    already_there: int
    below_confidence: int
    total: int  # segments in the dataset now
    hdf5: Path
    manifest: Path


def read_manifest(path: str | os.PathLike[str]) -> list[dict[str, object]]:
    """The manifest's entries (one JSON object a line); a bad line names the file and line."""
    return read_jsonl(path, DemoFileError, "JSON manifest line")


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_") or "step"


def export(
    segments: Iterable[AtomicSegment],
    out: str | os.PathLike[str],
    min_confidence: float = 0.0,
    frames: bool = False,
    image: str = "agentview_rgb",
) -> ExportSummary:
    """Add ``segments`` with confidence ≥ ``min_confidence`` to the dataset in folder ``out``
    (created if missing); ``frames`` also writes ``frames/<instruction>/demo_<i>/`` with a PNG
    of ``obs/<image>`` and a JSON of state and action per frame (needs Pillow)."""
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    manifest = read_manifest(root / MANIFEST_NAME)
    done = {str(e["key"]) for e in manifest}
    todo, low, seen = [], 0, 0
    for seg in segments:
        if seg.key in done:
            seen += 1
        elif seg.confidence < min_confidence:
            low += 1
        else:
            todo.append(seg)
            done.add(seg.key)
    per_instruction = Counter(str(e["instruction"]) for e in manifest)
    first = len(manifest)
    entries = []
    for k, seg in enumerate(todo):
        entry = {"key": seg.key, **json.loads(seg.model_dump_json()), "hdf5_demo": f"demo_{first + k}"}
        if frames:
            folder = Path(FRAMES_DIR) / _slug(seg.instruction) / f"demo_{per_instruction[seg.instruction]}"
            per_instruction[seg.instruction] += 1
            _write_frames(seg, root / folder, image)
            entry["frames"] = folder.as_posix()
        entries.append(entry)
    if todo:
        _append_hdf5(root / HDF5_NAME, todo, first)
        lines = [json.dumps(e) for e in (*manifest, *entries)]
        write_text_atomic(root / MANIFEST_NAME, "\n".join(lines) + "\n")
    return ExportSummary(len(todo), seen, low, first + len(todo), root / HDF5_NAME, root / MANIFEST_NAME)


def _append_hdf5(path: Path, segments: list[AtomicSegment], first: int) -> None:
    """Copy the demos already there and add one per segment, into a temp file renamed over ``path``."""
    by_source: dict[str, list[tuple[int, AtomicSegment]]] = defaultdict(list)
    for k, seg in enumerate(segments):
        by_source[seg.source].append((first + k, seg))
    with atomic_target(path) as tmp, h5py.File(tmp, "w") as h5:
        data = h5.create_group("data")
        total = 0
        if path.exists():
            with h5py.File(path, "r") as old:
                for name in old["data"]:
                    old.copy(old["data"][name], data, name=name)
                    total += int(old["data"][name]["states"].shape[0])
        for source, items in by_source.items():
            with DemoFile(source) as demos:
                for index, seg in items:
                    total += _write_segment(data.create_group(f"demo_{index}"), demos, seg)
        data.attrs["num_demos"] = len(data)
        data.attrs["total"] = total
        data.attrs["dataset"] = "aas_plan atomic segments"
        envs = {str(data[name].attrs.get("env_args", "")) for name in data}
        if len(envs) == 1 and "" not in envs:  # robomimic's env metadata, where all share one env
            data.attrs["env_args"] = envs.pop()
        # robomimic's filter keys: the demos of each operator (``mask/pick`` …)
        by_op: dict[str, list[str]] = defaultdict(list)
        for name in data:
            by_op[str(data[name].attrs["op"])].append(name)
        for op, names in sorted(by_op.items()):
            ordered = sorted(names, key=lambda n: int(n.rsplit("_", 1)[-1]))
            h5.create_dataset(f"mask/{op}", data=np.array(ordered, dtype="S"))


def _json_text(value: object) -> str:
    """An attribute as the JSON text LIBERO stores (`DemoFile.attrs` gives stored JSON parsed)."""
    return value if isinstance(value, str) else json.dumps(value)


def _write_segment(group: h5py.Group, demos: DemoFile, seg: AtomicSegment) -> int:
    """One segment as a LIBERO demo: its frames of states, actions and every other per-frame dataset."""
    demo = demos[seg.demo]
    span = slice(seg.start, seg.end + 1)
    frames = {name: np.asarray(demo.dataset(name)[span]) for name in demo.names()}
    record = DemoRecord(
        states=frames.pop("states"),
        actions=frames.pop("actions"),
        model_file=demo.model_xml,
        rewards=frames.pop("rewards", None),
        dones=frames.pop("dones", None),
        obs={name[4:]: values for name, values in frames.items() if name.startswith("obs/")},
        extra={name: values for name, values in frames.items() if not name.startswith("obs/")},
        attrs={
            "language_instruction": seg.instruction,
            "source_file": seg.source,
            "source_demo": seg.demo,
            **{
                key: getattr(seg, key)
                for key in ("index", "op", "task", "start", "end", "confidence", "verified")
            },
            "args": list(seg.args),
            "key": seg.key,
            **({"env_args": _json_text(demos.attrs["env_args"])} if "env_args" in demos.attrs else {}),
        },
    )
    return write_demo_group(group, with_proprio(record), compression="gzip")


def _write_frames(seg: AtomicSegment, folder: Path, image: str) -> None:
    """``frame_<t>.png`` and ``frame_<t>.json`` (state, action) for each frame of the segment,
    written into a temp folder renamed into place."""
    try:
        from PIL import Image
    except ImportError:
        raise RuntimeError("frame folders need Pillow: pip install 'aas_plan[frames]'") from None
    with DemoFile(seg.source) as demos:
        demo = demos[seg.demo]
        span = slice(seg.start, seg.end + 1)
        pictures = np.asarray(demo.dataset(f"obs/{image}")[span])
        states = np.asarray(demo.states[span])
        actions = np.asarray(demo.dataset("actions")[span])
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    try:
        for t, (picture, state, action) in enumerate(zip(pictures, states, actions, strict=True)):
            Image.fromarray(picture.astype(np.uint8)).save(tmp / f"frame_{t:04d}.png")
            record = {"frame": seg.start + t, "state": state.tolist(), "action": action.tolist()}
            (tmp / f"frame_{t:04d}.json").write_text(json.dumps(record), encoding="utf-8")
        (tmp / "segment.json").write_text(seg.model_dump_json(indent=2), encoding="utf-8")
        if folder.exists():  # left by a run that stopped before its manifest was written
            shutil.rmtree(folder)
        os.chmod(tmp, default_mode(folder=True))
        os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
