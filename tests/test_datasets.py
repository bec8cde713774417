"""The atomic dataset: generated LIBERO demos sliced into verified segments and exported as
one-demo-per-segment HDF5, a JSONL manifest and per-segment frame folders; re-runs resume."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from aas_plan.datasets import export, slice_file
from aas_plan.datasets.export import read_manifest
from aas_plan.planning import plan
from aas_plan.segments.model import Segmentation
from aas_plan.sim import DemoFile
from aas_plan.sim.demos import DemoFileError
from aas_plan.sim.state_segmenter import step_cues


@pytest.mark.libero
@pytest.mark.slow
def test_the_first_pass_cues_kept_for_the_second_slice_as_cues_computed_again(
    generated: dict[str, Any], tmp_path: Path
) -> None:
    from aas_plan.datasets.batch import _cut, _kept_cues, _slice

    _, report = generated["bowl"]
    path = str(report.path)
    assert _kept_cues(str(tmp_path), path) is None  # nothing kept yet
    shared: dict[str, Any] = {"bounds": None, "cues": str(tmp_path)}
    assert not isinstance(_cut(path, shared), str)
    kept = _kept_cues(str(tmp_path), path)
    assert kept is not None and sorted(kept) == ["demo_0", "demo_1"]
    with DemoFile(path) as demos:
        scene = demos.scene()
        found = plan(scene)
        for demo in demos:
            fresh = step_cues(demo, scene, found)
            for name, value in vars(fresh).items():
                got = getattr(kept[demo.demo_id], name)
                assert got.dtype == value.dtype and np.array_equal(got, value), name
    with_kept, again = _slice(path, shared), _slice(path, {"bounds": None, "cues": None})
    assert not isinstance(with_kept, str) and not isinstance(again, str)
    assert with_kept.segments == again.segments and with_kept.left_out == again.left_out


@pytest.mark.libero
@pytest.mark.slow
def test_slices_export_as_one_demo_per_segment(generated: dict[str, Any], tmp_path: Path) -> None:
    _, report = generated["bowl"]
    sliced = slice_file(report.path)
    assert sliced.demos == 2
    with DemoFile(report.path) as demos:
        truths = {d.demo_id: Segmentation.from_data(d.attrs["segmentation"]) for d in demos}
    # every kept segment is verified and lies near its ground-truth span
    assert sliced.segments and all(s.verified for s in sliced.segments)
    for seg in sliced.segments:
        truth = truths[seg.demo].segments[seg.index]
        assert (seg.op, seg.args) == (truth.op, truth.args)
        assert abs(seg.start - truth.start) <= 10 and abs(seg.end - truth.end) <= 10
    kept = {(s.demo, s.index) for s in sliced.segments}
    assert not sliced.rejected and sliced.segmented == 2
    assert len(kept) + len(sliced.left_out) == 2 * 2  # two demos of pick + place_on

    summary = export(sliced.segments, tmp_path / "atomic")
    assert summary.written == len(sliced.segments) and summary.total == summary.written
    entries = read_manifest(summary.manifest)
    assert [e["key"] for e in entries] == [s.key for s in sliced.segments]
    with DemoFile(summary.hdf5) as out, DemoFile(report.path) as source:
        assert len(out) == len(sliced.segments)
        for entry in entries:
            demo = out[str(entry["hdf5_demo"])]
            attrs = demo.attrs
            assert attrs["language_instruction"] == entry["instruction"]
            assert (attrs["source_demo"], attrs["start"], attrs["end"]) == (
                entry["demo"],
                entry["start"],
                entry["end"],
            )
            assert json.loads(attrs["args"]) == entry["args"]
            original = source[str(entry["demo"])]
            span = slice(int(entry["start"]), int(entry["end"]) + 1)
            np.testing.assert_array_equal(np.asarray(demo.states), np.asarray(original.states[span]))
            np.testing.assert_array_equal(
                np.asarray(demo.dataset("actions")), np.asarray(original.dataset("actions")[span])
            )
            assert demo.model_xml == original.model_xml
            # the low-dim observations LIBERO's and robomimic's loaders read, sliced with the rest
            for name in (
                "obs/joint_states",
                "obs/gripper_states",
                "obs/ee_pos",
                "obs/ee_ori",
                "robot_states",
            ):
                np.testing.assert_array_equal(
                    np.asarray(demo.dataset(name)), np.asarray(original.dataset(name)[span])
                )
    import h5py

    with h5py.File(summary.hdf5, "r") as h5:  # robomimic's layout: env metadata and filter keys
        assert json.loads(h5["data"].attrs["env_args"])["env_name"] == "libero_tabletop_manipulation"
        by_op = {op: sorted(x.decode() for x in h5[f"mask/{op}"][:]) for op in h5["mask"]}
        expected: dict[str, list[str]] = {}
        for entry in entries:
            expected.setdefault(str(entry["op"]), []).append(str(entry["hdf5_demo"]))
        assert by_op == {op: sorted(names) for op, names in expected.items()}

    # a re-run adds nothing and changes nothing; a higher confidence bar filters new ones only
    again = export(sliced.segments, tmp_path / "atomic")
    assert (again.written, again.already_there, again.total) == (0, len(sliced.segments), summary.total)
    assert read_manifest(again.manifest) == entries
    fresh = export(sliced.segments, tmp_path / "strict", min_confidence=1.01)
    assert (fresh.written, fresh.below_confidence) == (0, len(sliced.segments))


@pytest.mark.libero
@pytest.mark.slow
def test_frame_folders_per_instruction(imaged_demo: Path, tmp_path: Path) -> None:
    sliced = slice_file(imaged_demo, verified_only=False)
    assert sliced.segments
    summary = export(sliced.segments, tmp_path / "atomic", frames=True)
    from PIL import Image

    for entry in read_manifest(summary.manifest):
        folder = tmp_path / "atomic" / str(entry["frames"])
        assert folder.parent.name == str(entry["instruction"]).replace(" ", "_")
        assert folder.name == "demo_0"
        pictures = sorted(folder.glob("frame_*.png"))
        assert len(pictures) == int(entry["end"]) - int(entry["start"]) + 1
        assert np.asarray(Image.open(pictures[0])).shape == (128, 128, 3)
        record = json.loads((folder / "frame_0000.json").read_text())
        assert record["frame"] == entry["start"] and len(record["action"]) == 7


def test_bad_manifest_line_is_located(tmp_path: Path) -> None:
    (tmp_path / "manifest.jsonl").write_text('{"key": "a"}\n{not json\n')
    with pytest.raises(DemoFileError, match=r"manifest.jsonl:2:2: not a JSON manifest line"):
        read_manifest(tmp_path / "manifest.jsonl")


def test_cli_batch_refuses_bad_arguments_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from aas_plan.cli import main

    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["batch", str(empty), "-o", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip() == f"{empty}: error: no demo files (*.hdf5) in it or below"
    (empty / "a.hdf5").write_bytes(b"not hdf5")
    assert main(["batch", str(empty), "-o", str(empty)]) == 2
    assert "must not be the folder of demos" in capsys.readouterr().err
    for bad in (["--workers", "0"], ["--min-confidence", "7"]):
        with pytest.raises(SystemExit) as stopped:
            main(["batch", str(empty), "-o", str(tmp_path / "out"), *bad])
        assert stopped.value.code == 2
    with pytest.raises(SystemExit):
        main(["plan", "x.bddl", "--time-limit", "0"])
    assert not (tmp_path / "out").exists()  # nothing written


@pytest.mark.libero
@pytest.mark.slow
def test_cli_batch_skips_a_bad_file(generated: dict[str, Any], tmp_path: Path) -> None:
    import shutil

    from aas_plan.cli import main

    folder = tmp_path / "demos"
    folder.mkdir()
    _, report = generated["drawer"]
    shutil.copy(report.path, folder / "drawer.hdf5")
    (folder / "broken.hdf5").write_bytes(b"not hdf5")
    code = main(["batch", str(folder), "-o", str(tmp_path / "out"), "--workers", "2"])
    assert code == 1  # a file failed, and the batch still finished
    entries = read_manifest(tmp_path / "out" / "manifest.jsonl")
    assert [e["op"] for e in entries] == ["open"]
    assert main(["batch", str(folder), "-o", str(tmp_path / "out")]) == 1
    assert len(read_manifest(tmp_path / "out" / "manifest.jsonl")) == 1  # resumed, not duplicated
    made = json.loads((tmp_path / "out" / "provenance.json").read_text())  # what it came from, and how
    assert made["what"] == "aas-plan batch" and made["versions"]["aas_plan"]
    assert [Path(s["file"]).name for s in made["sources"]] == ["drawer.hdf5"]
    assert made["sources"][0]["segments"] == [e["key"] for e in entries]
    assert list(made["failed"]) == [str(folder / "broken.hdf5")]
    assert made["settings"]["durations_fitted"] is True and "open" in made["settings"]["durations"]["classes"]
    # the duration bounds Stage III used (fitted to the folder: one demo is too few to move them)
    from aas_plan.segments.durations import DurationModel

    used = DurationModel.load(tmp_path / "out" / "durations.json")
    assert used.bounds("open").contains(entries[0]["end"] - entries[0]["start"] + 1)
    bound = used.bounds("open", str(entries[0]["task"]))
    assert entries[0]["bounds"] == [bound.min_frames, bound.max_frames]  # each row: what it was checked by
    bounds = tmp_path / "bounds.json"
    bounds.write_text('{"classes": {"open": [1, 5]}}')  # too short for any real opening
    assert main(["batch", str(folder), "-o", str(tmp_path / "short"), "--durations", str(bounds)]) == 1
    assert read_manifest(tmp_path / "short" / "manifest.jsonl") == []  # rejected by Stage III
    bounds.write_text('{"classes": {"open": "soon"}}')
    assert main(["batch", str(folder), "-o", str(tmp_path / "bad"), "--durations", str(bounds)]) == 2
    # frame folders need images, which these demos lack: refused before slicing anything
    assert main(["batch", str(folder), "-o", str(tmp_path / "frames"), "--frames"]) == 2
    assert not (tmp_path / "frames").exists()


@pytest.mark.libero
@pytest.mark.slow
def test_ray_backend_gives_the_process_backends_dataset(
    generated: dict[str, Any], ray: Any, tmp_path: Path
) -> None:
    """On a real local Ray cluster (``ray.init()``): same segments as the worker processes, the bad file
    reported by the Ray task and skipped."""
    import shutil

    from aas_plan.datasets.batch import run_batch

    folder = tmp_path / "demos"
    folder.mkdir()
    for name in ("bowl", "drawer"):
        shutil.copy(generated[name][1].path, folder / f"{name}.hdf5")
    (folder / "broken.hdf5").write_bytes(b"not hdf5")
    seen: list[str] = []
    on_ray = run_batch(
        folder, tmp_path / "ray", workers=2, backend="ray", progress=lambda p, r: seen.append(p)
    )
    local = run_batch(folder, tmp_path / "local", workers=1)
    assert sorted(seen) == sorted(str(p) for p in folder.glob("*.hdf5"))
    assert list(on_ray.failed) == [str(folder / "broken.hdf5")] == list(local.failed)
    assert not ray.is_initialized()  # the local cluster it started is shut down again
    rows = read_manifest(tmp_path / "ray" / "manifest.jsonl")
    assert rows == read_manifest(tmp_path / "local" / "manifest.jsonl")
    assert len(rows) == on_ray.segments > 0


@contextmanager
def _two_node_cluster(logs: Path) -> Iterator[str]:
    """A Ray cluster of two nodes on this machine, each started by Ray's own CLI as its own
    process group (as on two machines): a head with no CPUs, and a node with two. Yields the
    head's address; at the end it stops the two process groups it started, by their ids."""
    cli = str(Path(sys.executable).with_name("ray"))
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    address = f"127.0.0.1:{port}"
    started: list[subprocess.Popen[bytes]] = []
    opened: list[Any] = []

    def start(name: str, *args: str) -> None:
        log = (logs / f"{name}.log").open("wb")
        opened.append(log)
        command = [cli, "start", "--node-ip-address=127.0.0.1", "--disable-usage-stats", "--block", *args]
        started.append(
            subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        )
        deadline = time.monotonic() + 120
        while b"Ray runtime started" not in (logs / f"{name}.log").read_bytes():
            assert started[-1].poll() is None, (logs / f"{name}.log").read_text(errors="replace")
            assert time.monotonic() < deadline, f"the {name} did not start"
            time.sleep(0.2)

    try:
        start("head", "--head", f"--port={port}", "--num-cpus=0", "--include-dashboard=false")
        start("node", f"--address={address}", "--num-cpus=2")
        yield address
    finally:
        for process in started:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=60)
        for log in opened:
            log.close()
        # `ray start --head` noted its cluster for later `ray.init()` calls: forget it again
        current = Path(tempfile.gettempdir(), "ray", "ray_current_cluster")
        if current.exists() and current.read_text().strip().endswith(f":{port}"):
            current.unlink()


@pytest.mark.libero
@pytest.mark.slow
def test_a_ray_batch_runs_on_a_cluster_of_two_nodes(
    generated: dict[str, Any], ray: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`aas-plan batch --backend ray` on a node of a running cluster (``RAY_ADDRESS`` set, as on
    a KubeRay pod): it joins the cluster, its tasks run on the other node (the head has no
    CPUs), it leaves the cluster running, and the dataset is the worker processes' one."""
    import shutil

    from aas_plan.cli import main
    from aas_plan.datasets.batch import run_batch

    folder = tmp_path / "demos"
    folder.mkdir()
    for name in ("bowl", "drawer"):
        shutil.copy(generated[name][1].path, folder / f"{name}.hdf5")
    with _two_node_cluster(tmp_path) as address:
        monkeypatch.setenv("RAY_ADDRESS", address)
        assert main(["batch", str(folder), "-o", str(tmp_path / "cluster"), "--backend", "ray", "-q"]) == 0
        assert not ray.is_initialized()  # it left the cluster, and the cluster stays up:
        ray.init(log_to_driver=False)
        try:
            nodes = [n for n in ray.nodes() if n["Alive"]]
            assert sorted(n["Resources"].get("CPU", 0.0) for n in nodes) == [0.0, 2.0]
        finally:
            ray.shutdown()
    monkeypatch.delenv("RAY_ADDRESS")
    run_batch(folder, tmp_path / "local", workers=1)
    rows = read_manifest(tmp_path / "cluster" / "manifest.jsonl")
    assert rows == read_manifest(tmp_path / "local" / "manifest.jsonl") and len(rows) > 0


def test_an_unknown_backend_is_a_clear_error(tmp_path: Path) -> None:
    from aas_plan.datasets.batch import run_batch
    from aas_plan.workers import BackendError

    with pytest.raises(BackendError, match="expected one of process, ray"):
        run_batch(tmp_path, tmp_path / "out", backend="dask")  # type: ignore[arg-type]


def test_task_of_a_demo_file_falls_back_to_the_stored_bddl(tmp_path: Path) -> None:
    from aas_plan.sim import DemoRecord, write_demo_file

    text = sorted((Path(__file__).parents[1] / "bddl").glob("*.bddl"))[0].read_text()
    record = DemoRecord(states=np.zeros((2, 3)), actions=np.zeros((2, 7)), model_file="<mujoco/>")
    moved = write_demo_file(
        tmp_path / "moved.hdf5",
        [record],
        {"bddl_file_name": "/elsewhere/task.bddl", "bddl_file_content": text},
    )
    bare = write_demo_file(tmp_path / "bare.hdf5", [record])
    with DemoFile(moved) as demos:
        assert demos.task() == ("/elsewhere/task.bddl", text)  # the recorded path is not here
        assert demos.task("mine.bddl") == ("mine.bddl", None)
    with DemoFile(bare) as demos, pytest.raises(DemoFileError, match="names no BDDL task"):
        demos.task()


@pytest.mark.libero
@pytest.mark.slow
def test_batch_writes_mimicgen_source_demos_split_at_the_verified_boundaries(
    generated: dict[str, Any], tmp_path: Path
) -> None:
    import shutil

    import h5py

    from aas_plan.cli import main

    _, report = generated["bowl"]
    folder = tmp_path / "demos"
    folder.mkdir()
    shutil.copy(report.path, folder / "bowl.hdf5")
    assert main(["batch", str(folder), "-o", str(tmp_path / "out"), "--format", "hdf5,mimicgen"]) == 0
    entries = read_manifest(tmp_path / "out" / "manifest.jsonl")
    starts = {(e["demo"], e["index"]): int(e["start"]) for e in entries}  # type: ignore[call-overload]
    with h5py.File(tmp_path / "out" / "mimicgen" / "bowl.hdf5", "r") as h5:
        data = h5["data"]
        assert json.loads(data.attrs["env_args"])["env_name"] == "libero_tabletop_manipulation"
        assert list(json.loads(data.attrs["subtasks"])) == ["pick_1", "place_on_1"]
        assert len(data) == len({d for d, _ in starts}) >= 1
        for name in data:
            demo, info = data[name], data[name]["datagen_info"]
            T = demo["states"].shape[0]
            signal = info["subtask_term_signals/pick_1"][:]
            rise = int(np.flatnonzero(np.diff(signal) == 1)[0]) + 1  # the first 0 -> 1
            # MimicGen's parse_source_dataset ends the subtask at rise + 1 (exclusive): the pick's
            # frames, and the next subtask begins where the verified place begins
            assert rise + 1 == starts[(demo.attrs["source_demo"], 1)]
            assert set(np.unique(signal)) == {0, 1} and "place_on_1" not in info["subtask_term_signals"]
            assert info.attrs["env_interface_type"] == "robosuite"
            assert info.attrs["env_interface_name"] == "MG_libero_tabletop_manipulation"
            eef, target = info["eef_pose"][:], info["target_pose"][:]
            assert eef.shape == target.shape == (T, 4, 4)
            np.testing.assert_allclose(eef[:, :3, 3], demo["obs/ee_pos"][:], atol=1e-9)  # the grip site
            actions = demo["actions"][:]
            np.testing.assert_allclose(target[:, :3, 3] - eef[:, :3, 3], actions[:, :3] * 0.05, atol=1e-9)
            np.testing.assert_array_equal(info["gripper_action"][:], actions[:, 6:7])
            bowl = info["object_poses/akita_black_bowl_1"][:]
            assert bowl.shape == (T, 4, 4)
            rotations = bowl[:, :3, :3]
            np.testing.assert_allclose(
                rotations @ rotations.transpose(0, 2, 1), np.tile(np.eye(3), (T, 1, 1)), atol=1e-6
            )
            assert np.linalg.norm(bowl[-1, :3, 3] - bowl[0, :3, 3]) > 0.05  # the bowl was carried
