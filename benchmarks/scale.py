"""The batch at the paper's scale: segment + validate + verify (and export) 825 demos of ~270
frames, with 1 and 2 worker processes (and optionally Ray) in the same run.

    python benchmarks/scale.py [--source DIR] [--demos 825] [--workers 1 2] [--ray] [--work DIR]
                               [--formats hdf5,lerobot,lerobot-v2.1,mimicgen] [--video N]

The demos are built by replicating generated ones: ``--source`` holds demo files written by
``aas-plan generate`` (default: one rollout of each of four long libero_10 tasks is generated
into WORK/source first), and their demos are copied round-robin into files of 25 demos until
there are ``--demos``. Prints JSON: demos, frames, mean demo length, and per run the wall
seconds of slicing (plan → segment → validate → verify) and of writing each format (and its
ratio to slicing), frames per second, segments and segmentation success; with ``--video N``, N
demos with camera images written as LeRobot v3.0: the video encoding rate and size. Targets:
slicing under 60 s with 2 workers on 2 cores; writing a format adds at most half of that.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import warnings
from itertools import cycle, islice
from pathlib import Path

import h5py

#: Long libero_10 tasks (mean generated demo ≈ 270 frames, like the paper's LIBERO-Long demos).
LONG_TASKS = (
    "KITCHEN_SCENE8_put_both_moka_pots_on_the_stove",
    "LIVING_ROOM_SCENE1_put_both_the_alphabet_soup_and_the_cream_cheese_box_in_the_basket",
    "LIVING_ROOM_SCENE2_put_both_the_alphabet_soup_and_the_tomato_sauce_in_the_basket",
    "LIVING_ROOM_SCENE6_put_the_white_mug_on_the_plate_and_put_the_chocolate_pudding_to_the_right_of_the_plate",
)
PER_FILE = 25


def _generate_sources(folder: Path, images: bool = False) -> list[Path]:
    """One rollout of each long task (with camera images: in a subprocess, through OSMesa)."""
    import os
    import subprocess

    from aas_plan.libero_paths import bddl_dir
    from aas_plan.options.generate import generate

    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for task in LONG_TASKS:
        path, bddl = folder / f"{task}.hdf5", bddl_dir() / "libero_10" / f"{task}.bddl"
        if not path.exists() and images:
            env = {**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}
            command = [sys.executable, "-m", "aas_plan", "generate", str(bddl), "-n", "1", "-o", str(path)]
            subprocess.run([*command, "--images", "-q"], env=env, check=True, stdout=subprocess.DEVNULL)
        elif not path.exists():
            generate(bddl, 1, path, seed=0)
        out.append(path)
    return out


def _replicate(sources: list[Path], folder: Path, demos: int) -> tuple[int, int]:
    """Copy the sources' demos round-robin into files of PER_FILE demos; (demos, frames) written.
    Each file keeps its source's file attributes (the task), so a file holds one task."""
    folder.mkdir(parents=True)
    groups = []
    for src in sources:
        with h5py.File(src, "r") as f:
            groups += [(src, name, int(f["data"][name].attrs["num_samples"])) for name in f["data"]]
    by_source: dict[Path, list[tuple[str, int]]] = {}
    written = frames = 0
    for src, name, length in islice(cycle(groups), demos):
        by_source.setdefault(src, []).append((name, length))
    for src, chosen in by_source.items():
        with h5py.File(src, "r") as f:
            for first in range(0, len(chosen), PER_FILE):
                target = folder / f"{src.stem}_{first // PER_FILE:03d}.hdf5"
                with h5py.File(target, "w") as g:
                    data = g.create_group("data")
                    for key, value in f["data"].attrs.items():
                        data.attrs[key] = value
                    for i, (name, length) in enumerate(chosen[first : first + PER_FILE]):
                        f.copy(f["data"][name], data, name=f"demo_{i}")
                        written += 1
                        frames += length
    return written, frames


def _video_run(work: Path, demos: int, workers: int) -> dict[str, object]:
    """Demos with camera images (one generated per long task, replicated) sliced and written as
    LeRobot v3.0: how fast the two cameras' frames are encoded, and how big they come out."""
    from aas_plan.datasets.batch import run_batch

    sources = _generate_sources(work / "source_images", images=True)
    folder = work / "demos_images"
    shutil.rmtree(folder, ignore_errors=True)
    written, frames = _replicate(sources, folder, demos)
    out = work / "out_video"
    shutil.rmtree(out, ignore_errors=True)
    report = run_batch(folder, out, workers=workers, formats=("lerobot",))
    done = report.lerobot["lerobot"]
    size = sum(p.stat().st_size for p in (out / "lerobot" / "videos").rglob("*.mp4"))
    return {
        "demos": written,
        "frames": frames,
        "episodes": done.episodes,
        "slice_seconds": round(report.slice_seconds, 2),
        "lerobot_seconds": round(report.format_seconds["lerobot"], 2),
        "video_frames": done.video_frames,
        "video_seconds": round(done.video_seconds, 2),
        "video_frames_per_second": round(done.encode_rate, 1),
        "video_bytes_per_frame": round(size / max(done.video_frames, 1), 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--source", type=Path, help="folder of generated demo files to replicate")
    parser.add_argument("--demos", type=int, default=825)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--ray", action="store_true", help="also run the Ray backend with the most workers")
    parser.add_argument("--work", type=Path, help="scratch folder (default: a temp folder, removed)")
    parser.add_argument(
        "--formats", default="hdf5", help="what the batch writes (comma-separated, as batch --format)"
    )
    parser.add_argument(
        "--video",
        type=int,
        default=0,
        metavar="N",
        help="also: N demos with camera images written as LeRobot v3.0, for the video encoding rate",
    )
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    from aas_plan.datasets.batch import run_batch

    work = args.work or Path(tempfile.mkdtemp(prefix="aas-scale-"))
    try:
        sources = sorted(args.source.glob("*.hdf5")) if args.source else _generate_sources(work / "source")
        folder = work / "demos"
        shutil.rmtree(folder, ignore_errors=True)
        demos, frames = _replicate(sources, folder, args.demos)
        runs = [("process", w) for w in args.workers] + ([("ray", max(args.workers))] if args.ray else [])
        results = []
        for backend, workers in runs:
            out = work / f"out_{backend}_{workers}"
            shutil.rmtree(out, ignore_errors=True)
            formats = tuple(args.formats.split(","))
            report = run_batch(folder, out, workers=workers, backend=backend, formats=formats)  # type: ignore[arg-type]
            results.append(
                {
                    "backend": backend,
                    "workers": workers,
                    "slice_seconds": round(report.slice_seconds, 2),
                    "export_seconds": round(report.export_seconds, 2),
                    "format_seconds": {k: round(v, 2) for k, v in report.format_seconds.items()},
                    "format_over_slice": {
                        k: round(v / report.slice_seconds, 3) for k, v in report.format_seconds.items()
                    },
                    "frames_per_second": round(report.frames / report.slice_seconds, 1),
                    "segments": report.segments,
                    "segmentation_success": round(report.segmented / report.demos, 4),
                    "failed_files": len(report.failed),
                }
            )
        first = results[0]["slice_seconds"]
        for r in results:
            r["speedup_vs_first"] = round(first / r["slice_seconds"], 2)
        video = _video_run(work, args.video, max(args.workers)) if args.video else None
        json.dump(
            {
                "demos": demos,
                "files": len(list(folder.glob("*.hdf5"))),
                "frames": frames,
                "mean_frames_per_demo": round(frames / demos, 1),
                "runs": results,
                "video": video,
                "target": "slice_seconds < 60 with 2 workers on 2 cores; each format's export"
                " at most 0.5 of slicing without video",
            },
            sys.stdout,
            indent=2,
        )
        print()
    finally:
        if args.work is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
