"""Load a LeRobot dataset written by aas_plan with the real ``lerobot`` package and check every
frame against its source demo: state, joints and action exactly (float32), the camera images
within the codec's loss (and turned 180°), the task and the subtask of each frame.

    python benchmarks/lerobot_load.py DATASET [--every N] > result.json

Run it in an environment that has ``lerobot`` (it needs torch; not one of aas_plan's extras)
and h5py: it imports nothing of aas_plan, so it checks the files as LeRobot's users will read
them. lerobot ≥ 0.4 reads v3.0, lerobot 0.3.x reads v2.1. Prints JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import h5py
import numpy as np

CAMERAS = {"observation.images.image": "agentview_rgb", "observation.images.image2": "eye_in_hand_rgb"}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--every", type=int, default=1, help="check every N-th frame (default: all)")
    args = parser.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    try:
        from lerobot.datasets import LeRobotDataset  # lerobot ≥ 0.4
    except ImportError:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset  # lerobot 0.3.x
    import lerobot

    began = time.perf_counter()
    ds = LeRobotDataset("local/aas_plan", root=args.dataset, video_backend="pyav")
    opened = time.perf_counter() - began
    ledger = [
        json.loads(line) for line in (args.dataset / "meta/aas_episodes.jsonl").read_text().splitlines()
    ]
    subtasks = {}
    meta = args.dataset / "meta"
    if (meta / "subtasks.jsonl").exists():
        subtasks = {
            r["subtask_index"]: r["subtask"]
            for r in map(json.loads, (meta / "subtasks.jsonl").read_text().splitlines())
        }
    else:
        import pyarrow.parquet as pq

        table = pq.read_table(meta / "subtasks.parquet")
        subtasks = dict(
            zip(table.column("subtask_index").to_pylist(), table.column("subtask").to_pylist(), strict=True)
        )
    worst = {"state": 0.0, "joints": 0.0, "action": 0.0}
    image_error: dict[str, list[float]] = {key: [] for key in CAMERAS}
    turned_better = 0
    checked = mismatched_text = 0
    index = 0
    began = time.perf_counter()
    for entry in ledger:
        start = int(entry["start"])
        length = int(entry["length"])
        per_frame = []
        for (first, text), nxt in zip(
            entry["subtasks"], [*entry["subtasks"][1:], [length, None]], strict=True
        ):
            per_frame += [text] * (int(nxt[0]) - int(first))
        with h5py.File(entry["source"], "r") as h5:
            demo = h5["data"][entry["demo"]]
            span = slice(start, start + length)
            state = np.hstack([demo["obs/ee_states"][span], demo["obs/gripper_states"][span]]).astype(
                np.float32
            )
            joints = demo["obs/joint_states"][span].astype(np.float32)
            action = demo["actions"][span].astype(np.float32)
            images = {
                key: demo[f"obs/{name}"][span] for key, name in CAMERAS.items() if f"obs/{name}" in demo
            }
        for t in range(0, length, args.every):
            item = ds[index + t]
            assert int(item["frame_index"]) == t and int(item["episode_index"]) == entry["episode_index"]
            worst["state"] = max(
                worst["state"], float(np.abs(item["observation.state"].numpy() - state[t]).max())
            )
            worst["joints"] = max(
                worst["joints"],
                float(np.abs(item["observation.states.joint_state"].numpy() - joints[t]).max()),
            )
            worst["action"] = max(worst["action"], float(np.abs(item["action"].numpy() - action[t]).max()))
            mismatched_text += item["task"] != entry["task"]
            mismatched_text += subtasks[int(item["subtask_index"])] != per_frame[t]
            for key, source in images.items():
                got = (item[key].numpy().transpose(1, 2, 0) * 255).round()
                err = float(np.abs(got - source[t][::-1, ::-1]).mean())
                image_error[key].append(err)
                turned_better += err < float(np.abs(got - source[t]).mean())
            checked += 1
        index += length
    seconds = time.perf_counter() - began
    json.dump(
        {
            "dataset": str(args.dataset),
            "lerobot": lerobot.__version__,
            "codebase_version": ds.meta.info["codebase_version"],
            "episodes": ds.num_episodes,
            "frames": len(ds),
            "frames_checked": checked,
            "open_seconds": round(opened, 2),
            "items_per_second": round(checked / seconds, 1),
            "max_abs_error": worst,
            "text_mismatches": int(mismatched_text),
            "image_mean_abs_error_0_255": {
                k: {"mean": round(float(np.mean(v)), 2), "max": round(float(np.max(v)), 2)}
                for k, v in image_error.items()
                if v
            },
            "images_closer_turned_180": f"{turned_better}/{sum(len(v) for v in image_error.values())}",
        },
        sys.stdout,
        indent=2,
    )
    print()


if __name__ == "__main__":
    main()
