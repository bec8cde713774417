"""Demos segmented as another task: how many the state segmenter rejects, and how many
``aas-plan segment --bddl`` refuses up front (the file records its own task).

    python benchmarks/wrong_task.py DIR_OR_FILES... [--same-scene]

Each file's demos (written by ``aas-plan generate`` / benchmarks/generate.py, or their retimed
variants) are segmented under the task of every other file (``--same-scene``: only those whose
objects and fixtures the demo's scene has too). Prints JSON: pairs tried; refused by
the CLI without ``--force`` (exit 2); with ``--force`` semantics, rejected by the segmenter (a
step's effects never hold, naming the literal), refused as bad input (the task names things the
demo's scene lacks), and accepted — each accepted pair listed, with whether the other task's goal
holds at the demo's end too (then the demo does show that task done, and accepting it is right).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("paths", nargs="+")
    parser.add_argument("--same-scene", action="store_true")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    from aas_plan import parse_bddl, plan
    from aas_plan.cli import EXIT_BAD_INPUT
    from aas_plan.cli import main as cli
    from aas_plan.planning.result import Plan
    from aas_plan.segments.durations import DurationModel
    from aas_plan.segments.model import Segmentation
    from aas_plan.sim import DemoFile, Replay
    from aas_plan.sim.state_segmenter import StateSegmenter

    files = [
        p for x in args.paths for p in (sorted(Path(x).glob("*.hdf5")) if Path(x).is_dir() else [Path(x)])
    ]
    texts: dict[Path, tuple[str, str]] = {}
    for path in files:
        with DemoFile(path) as demos:
            if len(demos):
                texts[path] = (str(demos.attrs["bddl_file_name"]), str(demos.attrs["bddl_file_content"]))
    scenes = {p: parse_bddl(text, name) for p, (name, text) in texts.items()}
    segmenter = StateSegmenter(jitter=0, durations=DurationModel.unbounded())
    out: dict[str, Any] = {"pairs": 0, "cli_refused": 0, "rejected": 0, "bad_input": 0, "accepted": []}
    with tempfile.TemporaryDirectory() as folder:
        for path, scene in scenes.items():
            for other, wrong in scenes.items():
                if other == path or wrong.task_name == scene.task_name:
                    continue
                names = {*wrong.objects, *wrong.fixtures}
                if args.same_scene and not names <= {*scene.objects, *scene.fixtures}:
                    continue
                bddl = Path(folder) / f"{wrong.task_name}.bddl"
                bddl.write_text(texts[other][1], encoding="utf-8")
                with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                    code = cli(["segment", str(path), "--bddl", str(bddl)])
                found = plan(wrong)
                with DemoFile(path) as demos:
                    for demo in demos:
                        out["pairs"] += 1
                        out["cli_refused"] += code == EXIT_BAD_INPUT
                        try:
                            assert isinstance(found, Plan)
                            replay = Replay.from_demo(demo, wrong)
                            result = segmenter.segment(demo, wrong, found, replay=replay)
                        except Exception:  # the task names what the demo's scene lacks
                            out["bad_input"] += 1
                            continue
                        if not isinstance(result, Segmentation):
                            out["rejected"] += 1
                            continue
                        replay.set_state(demo.states_at([demo.T - 1])[0])
                        out["accepted"].append(
                            {
                                "demo": f"{path.stem}/{demo.demo_id}",
                                "as": wrong.task_name,
                                "its_goal_holds_at_the_end": all(
                                    replay.holds(a.predicate, *a.args) for a in wrong.goal_atoms()
                                ),
                            }
                        )
    wrongly = [a for a in out["accepted"] if not a["its_goal_holds_at_the_end"]]
    out["wrongly_accepted"] = len(wrongly)
    out["refused_or_rejected"] = round(1 - len(wrongly) / out["pairs"], 4) if out["pairs"] else None
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
