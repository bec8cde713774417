"""LeRobot datasets (v3.0 and v2.1) written from generated LIBERO demos with images, read back
with pyarrow and PyAV only and checked against the layouts LeRobot reads: schema, the global
index and episode offsets, frame counts, the videos' frames and times, tasks and subtask
language per frame, statistics; re-runs resume; a dataset of another kind is refused."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from aas_plan.datasets import slice_file
from aas_plan.datasets.episodes import Episode, demo_episodes, segment_episodes
from aas_plan.datasets.lerobot import LeRobotError, write_lerobot
from aas_plan.sim import DemoFile

pa = pytest.importorskip("pyarrow", reason="the lerobot extra (pyarrow, av) is not installed")
pq = pytest.importorskip("pyarrow.parquet")
pytest.importorskip("av", reason="the lerobot extra (pyarrow, av) is not installed")

from aas_plan.datasets.video import VideoWriter, read_video  # noqa: E402

pytestmark = [pytest.mark.libero, pytest.mark.slow]
FPS = 20
CAMERAS = {"observation.images.image": "agentview_rgb", "observation.images.image2": "eye_in_hand_rgb"}


@pytest.fixture(scope="module")
def sliced(imaged_demo: Path) -> Any:
    result = slice_file(imaged_demo)
    assert result.segmentations and len(result.segments) == 2  # pick, place_on: both verified
    return result


def _source(ep: Episode) -> dict[str, np.ndarray]:
    with DemoFile(ep.source) as demos:
        demo = demos[ep.demo]
        span = slice(ep.start, ep.end + 1)
        return {
            "state": np.hstack(
                [demo.dataset("obs/ee_states")[span], demo.dataset("obs/gripper_states")[span]]
            ),
            "joints": np.asarray(demo.dataset("obs/joint_states")[span]),
            "action": np.asarray(demo.dataset("actions")[span]),
            **{key: np.asarray(demo.dataset(f"obs/{name}")[span]) for key, name in CAMERAS.items()},
        }


def _vectors(table: Any, name: str) -> np.ndarray:
    column = table.column(name).combine_chunks()
    assert pa.types.is_fixed_size_list(column.type), (name, column.type)
    return np.asarray(column.flatten()).reshape(len(column), -1)


def _check_v30(root: Path, episodes: list[Episode]) -> dict[str, Any]:
    """Everything LeRobot's v3.0 reader relies on, read with pyarrow and PyAV."""
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == FPS
    lengths = [ep.length for ep in episodes]
    assert info["total_episodes"] == len(episodes) and info["total_frames"] == sum(lengths)
    feats = info["features"]
    for key in CAMERAS:
        assert feats[key]["dtype"] == "video" and feats[key]["shape"] == [128, 128, 3]
        assert feats[key]["info"]["video.codec"] == "av1" and feats[key]["info"]["video.fps"] == FPS
    assert feats["observation.state"]["shape"] == [8] and feats["action"]["shape"] == [7]
    assert feats["language_persistent"]["dtype"] == "language"
    files = sorted((root / "data").glob("*/*.parquet"))
    tables = [pq.read_table(f) for f in files]
    for table in tables:  # every column is a declared feature; videos have none
        assert set(table.column_names) == {k for k, f in feats.items() if f["dtype"] != "video"}
    data = pa.concat_tables(tables)
    np.testing.assert_array_equal(data.column("index").to_numpy(), np.arange(sum(lengths)))
    rows = sorted(
        pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pylist(),
        key=lambda r: r["episode_index"],
    )
    assert [r["episode_index"] for r in rows] == list(range(len(episodes)))
    tasks = pq.read_table(root / "meta/tasks.parquet")
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]
    task_of = dict(zip(tasks.column("task_index").to_pylist(), tasks.column("task").to_pylist(), strict=True))
    subtasks = pq.read_table(root / "meta/subtasks.parquet")
    subtask_of = dict(
        zip(subtasks.column("subtask_index").to_pylist(), subtasks.column("subtask").to_pylist(), strict=True)
    )
    decoded: dict[Path, tuple[np.ndarray, np.ndarray]] = {}
    for ep, row in zip(episodes, rows, strict=True):
        assert row["length"] == ep.length and row["tasks"] == [ep.task]
        span = slice(row["dataset_from_index"], row["dataset_to_index"])
        assert span.stop - span.start == ep.length
        frames = data.slice(span.start, ep.length)
        np.testing.assert_array_equal(frames.column("episode_index").to_numpy(), row["episode_index"])
        np.testing.assert_array_equal(frames.column("frame_index").to_numpy(), np.arange(ep.length))
        np.testing.assert_allclose(
            frames.column("timestamp").to_numpy(), np.arange(ep.length) / FPS, atol=1e-6
        )
        # the row's data file holds exactly these rows, as one row group
        own = pq.ParquetFile(
            root / f"data/chunk-{row['data/chunk_index']:03d}/file-{row['data/file_index']:03d}.parquet"
        )
        groups = [own.read_row_group(g).column("episode_index")[0].as_py() for g in range(own.num_row_groups)]
        assert row["episode_index"] in groups
        source = _source(ep)
        np.testing.assert_allclose(
            _vectors(frames, "observation.state"), source["state"], rtol=1e-6, atol=1e-6
        )
        np.testing.assert_allclose(
            _vectors(frames, "observation.states.joint_state"), source["joints"], atol=1e-6
        )
        np.testing.assert_allclose(_vectors(frames, "action"), source["action"], atol=1e-6)
        assert {task_of[i] for i in frames.column("task_index").to_pylist()} == {ep.task}
        per_frame = [subtask_of[i] for i in frames.column("subtask_index").to_pylist()]
        assert per_frame == ep.subtask_per_frame()
        language = frames.column("language_persistent").to_pylist()
        assert all(rows_ == language[0] for rows_ in language)  # the same rows on every frame
        assert [(r["content"], r["style"], r["role"]) for r in language[0]] == [
            (t, "subtask", "assistant") for _, t in ep.subtasks
        ]
        np.testing.assert_allclose(
            [r["timestamp"] for r in language[0]], [s / FPS for s, _ in ep.subtasks], atol=1e-6
        )
        assert frames.column("language_events").to_pylist() == [[]] * ep.length
        for key in CAMERAS:  # the episode's frames, at from_timestamp + frame_index / fps
            chunk, file = row[f"videos/{key}/chunk_index"], row[f"videos/{key}/file_index"]
            video = root / f"videos/{key}/chunk-{chunk:03d}/file-{file:03d}.mp4"
            if video not in decoded:
                decoded[video] = read_video(video)
            pictures, times = decoded[video]
            first = round(row[f"videos/{key}/from_timestamp"] * FPS)
            assert row[f"videos/{key}/to_timestamp"] == pytest.approx(
                row[f"videos/{key}/from_timestamp"] + ep.length / FPS
            )
            np.testing.assert_allclose(
                times[first : first + ep.length],
                row[f"videos/{key}/from_timestamp"] + np.arange(ep.length) / FPS,
                atol=1e-4,
            )
            got = pictures[first : first + ep.length].astype(int)
            want = source[key][:, ::-1, ::-1].astype(int)  # turned 180°, as LeRobot's LIBERO data
            assert got.shape == want.shape
            assert np.abs(got - want).mean() < 6, key  # lossy, but these frames
            assert np.abs(got - source[key].astype(int)).mean() > np.abs(got - want).mean()
    for video, (pictures, _) in decoded.items():  # every frame of a file belongs to one episode
        key = video.parts[-3]
        held = [r for r in rows if video.name == f"file-{r[f'videos/{key}/file_index']:03d}.mp4"]
        assert len(pictures) == sum(r["length"] for r in held)
    stats = json.loads((root / "meta/stats.json").read_text())
    state = _vectors(data, "observation.state")
    np.testing.assert_allclose(stats["observation.state"]["mean"], state.mean(axis=0), atol=1e-5)
    np.testing.assert_allclose(stats["observation.state"]["std"], state.std(axis=0), atol=1e-5)
    np.testing.assert_allclose(stats["action"]["min"], _vectors(data, "action").min(axis=0), atol=1e-6)
    assert stats["observation.state"]["count"] == [sum(lengths)]
    assert np.asarray(stats["observation.images.image"]["mean"]).shape == (3, 1, 1)
    assert set(stats["observation.state"]) >= {"min", "max", "mean", "std", "count", "q01", "q50", "q99"}
    return info


def test_v30_one_episode_per_atomic_segment(sliced: Any, tmp_path: Path) -> None:
    episodes = segment_episodes(sliced.segments)
    # tiny files: each episode opens a new data file and new videos, as a large dataset would
    done = write_lerobot(episodes, tmp_path / "lr", data_file_mb=1e-6, video_file_mb=1e-6)
    assert (done.written, done.episodes, done.frames) == (2, 2, sum(ep.length for ep in episodes))
    assert done.video_frames == 2 * done.frames and done.encode_rate > 0
    assert len(list((tmp_path / "lr/data").glob("*/*.parquet"))) == 2
    assert len(list((tmp_path / "lr/videos/observation.images.image").glob("*/*.mp4"))) == 2
    _check_v30(tmp_path / "lr", episodes)
    # and all in one file of each kind, as the defaults give
    done = write_lerobot(episodes, tmp_path / "one")
    assert len(list((tmp_path / "one/data").glob("*/*.parquet"))) == 1
    _check_v30(tmp_path / "one", episodes)


def test_v30_whole_demos_carry_each_frames_subtask(sliced: Any, tmp_path: Path) -> None:
    episodes = demo_episodes([sliced])
    (ep,) = episodes
    assert (ep.start, ep.end) == (0, sliced.segmentations[ep.demo].T - 1)
    with DemoFile(ep.source) as demos:
        assert ep.task == demos.scene().language
    place = next(s for s in sliced.segments if s.index == 1)
    assert [first for first, _ in ep.subtasks] == [0, place.start]  # the verified boundary
    write_lerobot(episodes, tmp_path / "lr")
    _check_v30(tmp_path / "lr", episodes)


def test_v21_one_file_per_episode(sliced: Any, tmp_path: Path) -> None:
    episodes = segment_episodes(sliced.segments)
    root = tmp_path / "lr21"
    write_lerobot(episodes, root, version="v2.1")
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v2.1" and (info["total_chunks"], info["total_videos"]) == (1, 4)
    assert "language_persistent" not in info["features"]
    meta = [json.loads(line) for line in (root / "meta/episodes.jsonl").read_text().splitlines()]
    assert meta == [
        {"episode_index": i, "tasks": [ep.task], "length": ep.length} for i, ep in enumerate(episodes)
    ]
    tasks = [json.loads(line) for line in (root / "meta/tasks.jsonl").read_text().splitlines()]
    assert [t["task"] for t in tasks] == [ep.task for ep in episodes]
    stats = [json.loads(line) for line in (root / "meta/episodes_stats.jsonl").read_text().splitlines()]
    assert [s["episode_index"] for s in stats] == [0, 1] and "q01" not in stats[0]["stats"]["action"]
    index = 0
    for i, ep in enumerate(episodes):
        table = pq.read_table(root / f"data/chunk-000/episode_{i:06d}.parquet")
        assert table.num_rows == ep.length
        np.testing.assert_array_equal(table.column("index").to_numpy(), index + np.arange(ep.length))
        index += ep.length
        np.testing.assert_allclose(_vectors(table, "action"), _source(ep)["action"], atol=1e-6)
        for key in CAMERAS:
            pictures, times = read_video(root / f"videos/chunk-000/{key}/episode_{i:06d}.mp4")
            assert pictures.shape == (ep.length, 128, 128, 3)
            np.testing.assert_allclose(times, np.arange(ep.length) / FPS, atol=1e-4)


def test_a_rerun_adds_only_what_is_missing_and_a_stopped_one_leaves_the_dataset_whole(
    sliced: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    episodes = segment_episodes(sliced.segments)
    root = tmp_path / "lr"
    first = write_lerobot(episodes[:1], root)
    assert (first.written, first.episodes) == (1, 1)
    before = {p: p.read_bytes() for p in root.rglob("*") if p.is_file()}
    # a run that dies while encoding the new episode: nothing it began is visible after it
    calls = {"n": 0}
    real = VideoWriter.add

    def dies(self: Any, frames: np.ndarray) -> None:
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        real(self, frames)

    monkeypatch.setattr(VideoWriter, "add", dies)
    with pytest.raises(KeyboardInterrupt):
        write_lerobot(episodes, root)
    monkeypatch.undo()
    assert {p: p.read_bytes() for p in root.rglob("*") if p.is_file()} == before
    (root / "data/chunk-000/file-007.parquet").write_bytes(b"left by a stopped run")  # a stray file
    again = write_lerobot(episodes, root)
    assert (again.written, again.already_there, again.episodes) == (1, 1, 2)
    assert not (root / "data/chunk-000/file-007.parquet").exists()
    _check_v30(root, episodes)
    assert write_lerobot(episodes, root).written == 0
    ledger = [json.loads(line) for line in (root / "meta/aas_episodes.jsonl").read_text().splitlines()]
    assert [r["key"] for r in ledger] == [ep.key for ep in episodes]
    assert [r["episode_index"] for r in ledger] == [0, 1] and ledger[1]["from"]["op"] == "place_on"


def test_another_version_or_missing_cameras_are_refused(
    sliced: Any, generated: dict[str, Any], tmp_path: Path
) -> None:
    episodes = segment_episodes(sliced.segments)
    write_lerobot(episodes[:1], tmp_path / "lr")
    with pytest.raises(LeRobotError, match=r"holds a LeRobot v3\.0 dataset"):
        write_lerobot(episodes, tmp_path / "lr", version="v2.1")
    _, report = generated["bowl"]  # generated without images
    plain = segment_episodes(slice_file(report.path).segments)
    with pytest.raises(LeRobotError, match="videos must exist for every episode"):
        write_lerobot([*episodes, *plain], tmp_path / "mixed")
    with pytest.raises(LeRobotError, match="the new episodes' demos only"):
        write_lerobot(plain, tmp_path / "lr")
    done = write_lerobot(plain, tmp_path / "state_only")  # no images anywhere: no videos
    info = json.loads((tmp_path / "state_only/meta/info.json").read_text())
    assert done.video_frames == 0 and info["video_path"] is None
    assert not any(f["dtype"] == "video" for f in info["features"].values())


def test_batch_writes_lerobot_both_versions_and_refuses_unknown_formats(
    imaged_demo: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from aas_plan.cli import main

    folder = tmp_path / "demos"
    folder.mkdir()
    shutil.copy(imaged_demo, folder / "bowl.hdf5")
    out = tmp_path / "out"
    args = ["batch", str(folder), "-o", str(out), "-q", "--format", "lerobot,lerobot-v2.1", "--whole-demos"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "lerobot" in printed and "lerobot-v2.1" in printed and "frames/s" in printed
    assert not (out / "atomic.hdf5").exists()  # only what was asked for
    for name in ("lerobot", "lerobot-v2.1"):
        info = json.loads((out / name / "meta/info.json").read_text())
        assert info["total_episodes"] == 1  # one whole demo
    provenance = json.loads((out / "provenance.json").read_text())
    assert (
        provenance["settings"]["formats"] == ["lerobot", "lerobot-v2.1"]
        and provenance["settings"]["whole_demos"]
    )
    assert provenance["versions"]["pyarrow"] == pa.__version__
    inside = json.loads((out / "lerobot" / "meta" / "provenance.json").read_text())  # travels with it
    assert inside["sources"] == provenance["sources"] and inside["sources"][0]["file"].endswith("bowl.hdf5")
    with pytest.raises(SystemExit) as exited:
        main(["batch", str(folder), "-o", str(out), "--format", "parquet"])
    assert exited.value.code == 2 and "unknown format parquet" in capsys.readouterr().err


def test_lerobot_itself_loads_the_dataset_where_it_is_installed(sliced: Any, tmp_path: Path) -> None:
    """Optional: ``lerobot`` needs torch, so it is not among the test extras."""
    import os

    pytest.importorskip("lerobot", reason="lerobot (and torch) not installed: an optional check")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from lerobot.datasets import LeRobotDataset

    episodes = demo_episodes([sliced])
    write_lerobot(episodes, tmp_path / "lr")
    ds = LeRobotDataset("local/aas", root=tmp_path / "lr", video_backend="pyav")
    assert len(ds) == episodes[0].length and ds.num_episodes == 1
    item = ds[len(ds) - 1]
    assert item["task"] == episodes[0].task
    assert tuple(item["observation.images.image"].shape) == (3, 128, 128)
