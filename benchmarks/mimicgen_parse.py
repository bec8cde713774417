"""Read a batch's MimicGen source demos (``aas-plan batch … --format hdf5,mimicgen``) with
MimicGen's own ``parse_source_dataset`` and check that the subtask indices it derives from the
term signals are exactly the verified segments in the batch's manifest.

    python benchmarks/mimicgen_parse.py OUT [--mimicgen-src DIR] > result.json

MimicGen is not on PyPI: give a checkout of its source (``DIR/mimicgen/…``) or have it
importable. Its ``mimicgen.utils.file_utils`` imports robomimic, gdown and huggingface_hub for
other helpers; where those are missing they are replaced by empty modules, so only
``parse_source_dataset`` and ``get_env_interface_info_from_dataset`` run — unmodified. Prints JSON.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import json
import sys
import types
from pathlib import Path

import h5py


def _mimicgen(src: Path | None) -> types.ModuleType:
    if src is not None:
        sys.path.insert(0, str(src))
    if importlib.util.find_spec("robomimic") is None:
        for name in (
            "robomimic",
            "robomimic.utils",
            "robomimic.utils.tensor_utils",
            "robomimic.utils.file_utils",
        ):
            sys.modules[name] = types.ModuleType(name)
    for name in ("gdown", "huggingface_hub"):
        if importlib.util.find_spec(name) is None:
            sys.modules[name] = types.ModuleType(name)
    stub = sys.modules.get("robomimic.utils.file_utils")
    if stub is not None and not hasattr(stub, "url_is_alive"):
        stub.url_is_alive = lambda *args, **kwargs: True  # type: ignore[attr-defined]
    hub = sys.modules.get("huggingface_hub")
    if hub is not None and not hasattr(hub, "hf_hub_download"):
        hub.hf_hub_download = None  # type: ignore[attr-defined]
    with contextlib.redirect_stdout(io.StringIO()):  # its warnings about robosuite task zoos
        import mimicgen.utils.file_utils as file_utils
    return file_utils


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("out", type=Path, help="the batch's dataset folder")
    parser.add_argument("--mimicgen-src", type=Path, help="a checkout of MimicGen's source")
    args = parser.parse_args()
    file_utils = _mimicgen(args.mimicgen_src)
    manifest = [json.loads(line) for line in (args.out / "manifest.jsonl").read_text().splitlines() if line]
    demos, agree, files = [], 0, sorted((args.out / "mimicgen").glob("*.hdf5"))
    for path in files:
        keys = file_utils.get_all_demos_from_dataset(str(path))
        interface = file_utils.get_env_interface_info_from_dataset(str(path), keys)
        with h5py.File(path, "r") as f:
            names = list(json.loads(f["data"].attrs["subtasks"]))
            source = {k: f["data"][k].attrs["source_demo"] for k in keys}
        with contextlib.redirect_stderr(io.StringIO()):  # its progress bar
            _, indices, _, _ = file_utils.parse_source_dataset(
                str(path),
                keys,
                subtask_term_signals=[*names[:-1], None],
                subtask_term_offset_ranges=[(0, 0)] * len(names),
            )
        for k, key in enumerate(keys):
            prefix = f"{path.stem}/{source[key]}/"
            steps = sorted((e for e in manifest if e["key"].startswith(prefix)), key=lambda e: e["index"])
            want = [[e["start"], e["end"] + 1] for e in steps]
            same = indices[k].tolist() == want
            agree += same
            demos.append({"file": path.name, "demo": key, "interface": list(interface), "same": same})
    json.dump(
        {
            "files": len(files),
            "demos": len(demos),
            "subtask_indices_equal_verified_segments": agree,
            "per_demo": demos,
        },
        sys.stdout,
        indent=2,
    )
    print()


if __name__ == "__main__":
    main()
