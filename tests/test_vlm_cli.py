"""``aas-plan segment --segmenter vlm|vlm+state`` end to end on a generated LIBERO demo with
images, against a local OpenAI-compatible server on the loopback (through the real SDK): the
frames go as images, a 429 with Retry-After is waited out, the reply is validated and returned,
a second run is served from the cache, ``--dry-run`` sends nothing, the key is never written."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_vlm_clients import KEY, OPENAI_MODEL, Answer, FakeProvider, _openai_body

from aas_plan.cli import main
from aas_plan.segments import Segmentation
from aas_plan.sim import DemoFile


@pytest.fixture
def server() -> Iterator[FakeProvider]:
    fake = FakeProvider("/v1/chat/completions", _openai_body, OPENAI_MODEL)
    yield fake
    fake.close()


def _truth(path: Path) -> Segmentation:
    with DemoFile(path) as demos:
        demo = next(iter(demos))
        return Segmentation.from_data(demo.attrs["segmentation"], str(path))


def _reply(truth: Segmentation, shift: int = 0) -> str:
    segs = [s.model_dump() for s in truth.segments]
    for k in range(1, len(segs)):
        segs[k]["start"] += shift
        segs[k - 1]["end"] += shift
    return json.dumps({"segments": [{**s, "args": list(s["args"])} for s in segs]})


def _copies(demo: Path, tmp_path: Path, n: int = 3) -> Path:
    """A demo file holding ``n`` copies of ``demo``'s first demo."""
    import h5py

    copies = tmp_path / "copies.hdf5"
    with h5py.File(demo) as src, h5py.File(copies, "w") as dst:
        src.copy(src["data"], dst, name="data")
        (first,) = list(dst["data"])
        for i in range(1, n):
            dst.copy(dst["data"][first], dst["data"], name=f"demo_{100 + i}")
    return copies


def _argv(demo: Path, server: FakeProvider, tmp_path: Path, *more: str) -> list[str]:
    return [
        "segment",
        str(demo),
        "--vlm",
        f"openai:{OPENAI_MODEL}",
        "--vlm-base-url",
        f"{server.url}/v1",
        "--vlm-cache",
        str(tmp_path / "cache"),
        "-q",
        *more,
    ]


@pytest.mark.libero
def test_segment_with_a_vlm_server_end_to_end(
    imaged_demo: Path, server: FakeProvider, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    truth = _truth(imaged_demo)
    server.script = [Answer(status=429, headers={"Retry-After": "1"}), Answer(text=_reply(truth))]
    seg = tmp_path / "seg.json"
    argv = _argv(imaged_demo, server, tmp_path, "--segmenter", "vlm", "--json", "-o", str(seg))
    assert main(argv) == 0
    (got,) = json.loads(seg.read_text())
    assert [(s["op"], s["start"], s["end"]) for s in got["segments"]] == [
        (s.op, s.start, s.end) for s in truth.segments
    ]
    assert len(server.seen) == 2  # the 429, then the answer
    parts = [
        p
        for m in server.seen[-1].body["messages"]
        for p in (m["content"] if isinstance(m["content"], list) else [])
    ]
    images = [p for p in parts if p.get("type") == "image_url"]
    assert len(images) == 16 and images[0]["image_url"]["url"].startswith("data:image/jpeg;base64,")
    assert server.seen[-1].body["response_format"]["type"] == "json_schema"
    spent = json.loads((tmp_path / "seg.vlm.json").read_text())
    assert spent["totals"]["requests"] == 2 and spent["totals"]["prompt_tokens"] == 120

    assert main(argv) == 0  # again: from the cache, nothing sent
    assert len(server.seen) == 2
    assert json.loads(seg.read_text()) == [got]

    assert (
        main(_argv(imaged_demo, server, tmp_path, "--segmenter", "vlm", "--dry-run", "--no-vlm-cache")) == 0
    )
    assert len(server.seen) == 2  # a dry run sends nothing

    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert written and not [p for p in written if KEY.encode() in p.read_bytes()]


@pytest.mark.libero
def test_vlm_plus_state_moves_the_vlms_boundaries_to_the_states(
    imaged_demo: Path, server: FakeProvider, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", "any")
    truth = _truth(imaged_demo)
    server.script = [Answer(text=_reply(truth, shift=12))]
    seg = tmp_path / "seg.json"
    assert (
        main(_argv(imaged_demo, server, tmp_path, "--segmenter", "vlm+state", "--json", "-o", str(seg))) == 0
    )
    (got,) = json.loads(seg.read_text())
    for ours, gold in zip(got["segments"][1:], truth.segments[1:], strict=True):
        assert abs(ours["start"] - gold.start) <= 5
    said = json.loads((tmp_path / "seg.vlm.json").read_text())
    (demo,) = said["demos"].values()
    assert demo["vlm_starts"][1:] == [s.start + 12 for s in truth.segments[1:]] and demo["moved"]


def test_the_vlm_flags_are_checked_before_anything_runs(capsys: pytest.CaptureFixture[str]) -> None:
    demo = str(Path(__file__).parent / "fixtures" / "robosuite" / "1.0.1" / "stack" / "panda" / "demo.hdf5")
    bddl = str(Path(__file__).parents[1] / "bddl" / "robosuite" / "stack.bddl")
    assert main(["segment", demo, "--bddl", bddl, "--segmenter", "vlm"]) == 2
    assert "--segmenter vlm needs --vlm" in capsys.readouterr().err
    assert main(["segment", demo, "--bddl", bddl, "--dry-run"]) == 2
    assert main(["segment", demo, "--bddl", bddl, "--segmenter", "vlm", "--vlm", "nobody:x"]) == 2
    assert "unknown VLM 'nobody:x'" in capsys.readouterr().err


@pytest.mark.libero
def test_batch_with_a_vlm_writes_the_replied_segments(
    imaged_demo: Path, server: FakeProvider, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`aas-plan batch DEMO -o OUT --segmenter vlm --vlm …`: the VLM cuts in the worker, the
    segments are verified and exported, the schema's bounds used (no fit with the states)."""
    monkeypatch.setenv("OPENAI_API_KEY", "any")
    truth = _truth(imaged_demo)
    server.script = [Answer(text=_reply(truth))]
    out = tmp_path / "out"
    argv = [
        "batch",
        str(imaged_demo),
        "-o",
        str(out),
        "--segmenter",
        "vlm",
        "--vlm",
        f"openai:{OPENAI_MODEL}",
    ]
    assert main([*argv, "--vlm-base-url", f"{server.url}/v1", "--no-vlm-cache"]) == 0
    assert len(server.seen) == 1
    manifest = [json.loads(line) for line in (out / "manifest.jsonl").read_text().splitlines()]
    assert [(m["op"], m["start"], m["end"]) for m in manifest] == [
        (s.op, s.start, s.end) for s in truth.segments
    ]
    provenance = json.loads((out / "provenance.json").read_text())
    assert provenance["settings"]["durations_fitted"] is False
    (source,) = provenance["sources"]
    (said,) = source["said"].values()
    assert said["vlm_starts"] == [s.start for s in truth.segments]
    assert said["tokens"]["replies"] == 1 and provenance["vlm_tokens"] == said["tokens"]


@pytest.mark.libero
def test_batch_workers_ask_about_a_files_demos_at_once_and_count_their_tokens(
    imaged_demo: Path, server: FakeProvider, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`batch --segmenter vlm+state --vlm-concurrency 3` on a file of three demos: three requests
    in flight at once in the worker, each demo's tokens and moves in the provenance, and the
    batch's totals their sum; the key is in none of the files written."""
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    truth = _truth(imaged_demo)
    server.script = [Answer(text=_reply(truth, shift=9), delay=0.5)]
    out = tmp_path / "out"
    argv = ["batch", str(_copies(imaged_demo, tmp_path)), "-o", str(out), "--segmenter", "vlm+state"]
    argv += ["--vlm", f"openai:{OPENAI_MODEL}", "--vlm-base-url", f"{server.url}/v1", "--no-vlm-cache"]
    assert main([*argv, "--vlm-concurrency", "3", "-q"]) == 0
    assert len(server.seen) == 3 and server.most_in_flight == 3
    provenance = json.loads((out / "provenance.json").read_text())
    (source,) = provenance["sources"]
    said = source["said"]
    assert len(said) == 3 and all(d["tokens"]["replies"] == 1 for d in said.values())
    prompt_tokens = sum(d["tokens"]["prompt_tokens"] for d in said.values())
    assert provenance["vlm_tokens"]["prompt_tokens"] == prompt_tokens
    for one in said.values():
        assert one["vlm_starts"][1:] == [s.start + 9 for s in truth.segments[1:]]
        gold = [s.start for s in truth.segments[1:]]
        assert all(abs(a - b) <= 5 for a, b in zip(one["state_starts"][1:], gold, strict=True))
        assert {m["cue"] for m in one["moved"]} == {"rest"}
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert written and not [p for p in written if KEY.encode() in p.read_bytes()]


@pytest.mark.libero
def test_demos_are_asked_concurrently_and_counted_each(
    imaged_demo: Path, server: FakeProvider, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Three copies of a demo in one file, `--vlm-concurrency 3`: asked at once, each segmented,
    each with its own reply's tokens in SEG.vlm.json."""
    monkeypatch.setenv("OPENAI_API_KEY", "any")
    copies = _copies(imaged_demo, tmp_path)
    server.script = [Answer(text=_reply(_truth(imaged_demo)), delay=0.5)]
    seg = tmp_path / "seg.json"
    argv = _argv(copies, server, tmp_path, "--segmenter", "vlm", "--no-vlm-cache", "--vlm-concurrency", "3")
    assert main([*argv, "--json", "-o", str(seg)]) == 0
    assert len(json.loads(seg.read_text())) == 3 and len(server.seen) == 3
    assert server.most_in_flight == 3
    said = json.loads((tmp_path / "seg.vlm.json").read_text())
    assert [d["tokens"]["replies"] for d in said["demos"].values()] == [1, 1, 1]
    assert (
        sum(d["tokens"]["prompt_tokens"] for d in said["demos"].values()) == said["totals"]["prompt_tokens"]
    )
