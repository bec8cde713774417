"""Keyframe images for the VLM: read from the demo file's cameras (flipped upright), rendered from
the replayed states where the file has none, encoded, tiled into labelled contact sheets, and
put into the prompt's frame references."""

from __future__ import annotations

import io
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import need_libero
from PIL import Image

from aas_plan.sim import DemoFile
from aas_plan.sim.assets import default_roots
from aas_plan.vlm.frames import FrameOptions, FramesError, contact_sheet, demo_images, referenced, with_images

FIXTURES = Path(__file__).parent / "fixtures" / "robosuite"


def _file(tmp_path: Path, images: bool = True) -> Path:
    """A demo file of 6 frames whose agentview image k is k * 40 everywhere but a white bottom
    row (robosuite's OpenGL order: the bottom row is stored first)."""
    path = tmp_path / "demo.hdf5"
    with h5py.File(path, "w") as h5:
        group = h5.create_group("data/demo_0")
        group.create_dataset("states", data=np.zeros((6, 5)))
        if images:
            frames = np.stack([np.full((8, 8, 3), 40 * k, np.uint8) for k in range(6)])
            frames[:, 0] = 255  # stored first: the picture's bottom row
            group.create_dataset("obs/agentview_rgb", data=frames)
    return path


def _decode(data: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def test_file_images_are_read_at_the_frames_asked_and_flipped_upright(tmp_path: Path) -> None:
    with DemoFile(_file(tmp_path)) as demos:
        images = demo_images(demos["demo_0"], [4, 1, 4])
        raw = demo_images(demos["demo_0"], [4], FrameOptions(flip=False))
    assert images.shape == (3, 8, 8, 3)
    assert [int(i[3, 3, 0]) for i in images] == [160, 40, 160]
    assert (images[:, -1] == 255).all() and (images[:, 0] != 255).all()  # the white row at the bottom
    assert (raw[0, 0] == 255).all()


def test_a_demo_without_images_or_model_is_a_clear_error(tmp_path: Path) -> None:
    with DemoFile(_file(tmp_path, images=False)) as demos, pytest.raises(FramesError) as err:
        demo_images(demos["demo_0"], [0])
    assert "has no camera images and no model to render them from" in str(err.value)
    with (
        DemoFile(_file(tmp_path, images=False)) as demos,
        pytest.raises(FramesError, match="no camera images"),
    ):
        demo_images(demos["demo_0"], [0], FrameOptions(render=False))


def test_images_are_rendered_from_the_states_where_the_file_has_none() -> None:
    if "robosuite" not in default_roots():
        need_libero("robosuite's assets compile robosuite's demos")
    with DemoFile(FIXTURES / "1.0.1" / "lift" / "panda" / "demo.hdf5") as demos:
        images = demo_images(demos["demo_1"], [0, 400], FrameOptions(size=64))
    assert images.shape == (2, 64, 64, 3) and images.std() > 5
    assert np.abs(images[0].astype(int) - images[1]).mean() > 1  # the arm moved: another picture


def test_prompt_references_get_images_and_sheets_are_labelled(tmp_path: Path) -> None:
    messages = [
        {"role": "system", "content": [{"type": "text", "text": "segment"}]},
        {
            "role": "user",
            "content": [
                {"type": "text", "text": "keyframes:"},
                *({"type": "image", "frame": k} for k in (0, 2, 4, 5)),
                {"type": "text", "text": "the plan"},
            ],
        },
    ]
    assert referenced(messages) == [0, 2, 4, 5]
    with DemoFile(_file(tmp_path)) as demos:
        one = with_images(messages, demos["demo_0"], FrameOptions(size=16, format="png"))
        sheets = with_images(messages, demos["demo_0"], FrameOptions(size=16, format="png", sheet=3))
    parts = one[1]["content"]
    assert [p.get("frame") for p in parts if p["type"] == "image"] == [0, 2, 4, 5]
    first = _decode(next(p for p in parts if p.get("frame") == 2)["data"])
    assert first.shape == (16, 16, 3) and int(first[5, 5, 0]) == 80
    kinds = [(p["type"], p.get("frames")) for p in sheets[1]["content"]]
    assert kinds == [
        ("text", None),
        ("text", None),
        ("image", [0, 2, 4]),
        ("text", None),
        ("image", [5]),
        ("text", None),
    ]
    assert "Frames 0, 2, 4" in sheets[1]["content"][1]["text"]
    sheet = _decode(sheets[1]["content"][2]["data"])
    assert sheet.shape == (32, 32, 3)  # 2 x 2 tiles of 16 px
    assert messages[1]["content"][1] == {"type": "image", "frame": 0}  # the input is left as it was


def test_a_contact_sheet_labels_each_tile() -> None:
    tiles = [np.full((40, 60, 3), 100, np.uint8) for _ in range(3)]
    sheet = contact_sheet(tiles, ["frame 7", "frame 9", "frame 12"])
    assert sheet.shape == (80, 120, 3)
    corner = sheet[:14, :50]
    assert corner.max() > 200 and (corner == 0).any() and (sheet[20:40, :60] == 100).all()  # white on black
    assert (sheet[40:, 60:] == 0).all()  # the fourth tile is empty


def test_the_cost_estimate_counts_requests_images_and_tokens(tmp_path: Path) -> None:
    from aas_plan.vlm.cost import Estimate, estimate, image_tokens

    assert image_tokens(256, 256, "gemini") == 258 and image_tokens(1536, 768, "gemini") == 516
    assert image_tokens(512, 512, "openai") == 85 + 170 and image_tokens(1024, 1024, "openai") == 85 + 170 * 4
    messages = [
        {"role": "user", "content": [{"type": "text", "text": "x" * 400}, {"type": "image", "frame": 1}]}
    ]
    with DemoFile(_file(tmp_path)) as demos:
        filled = with_images(messages, demos["demo_0"], FrameOptions(size=256))
    one = estimate(filled, "gemini")
    assert one == Estimate(requests=1, images=1, text_tokens=100, image_tokens=258)
    assert (one + one).tokens == 2 * one.tokens


@pytest.mark.libero
def test_file_images_flipped_upright_match_the_rendered_view(imaged_demo: Path) -> None:
    """The OpenGL-order claim, checked: a generated demo's stored agentview image, flipped, looks
    like the same state rendered upright — closer than unflipped."""
    from aas_plan.report.render import RenderJob, render

    with DemoFile(imaged_demo) as demos:
        demo = next(iter(demos))
        frames = [0, demo.T // 2]
        flipped = demo_images(demo, frames).astype(float)
        stored = demo_images(demo, frames, FrameOptions(flip=False)).astype(float)
        (drawn,) = render([RenderJob(demo.model_xml, demo.states_at(frames))], flipped.shape[1], "agentview")
    upright, upside = np.abs(flipped - drawn).mean(), np.abs(stored - drawn).mean()
    assert upright < 0.5 * upside, (upright, upside)


@pytest.mark.libero
@pytest.mark.parametrize("shift", [-20, -12, 7, 20])
def test_vlm_boundaries_move_to_the_states(generated: dict, shift: int) -> None:
    """vlm+state: a cut whose boundaries are up to 20 frames off the truth comes back within 5 of
    it, each placed where the arm rests with the step done and moves off (the ``rest`` cue)."""
    from aas_plan.bddl import load_bddl
    from aas_plan.planning import plan
    from aas_plan.segments.model import Segmentation
    from aas_plan.vlm.refine import refine_by_states

    bddl, report = generated["bowl"]
    scene = load_bddl(bddl)
    found = plan(scene)
    with DemoFile(report.path) as demos:
        for demo in demos:
            truth = Segmentation.from_data(demo.attrs["segmentation"], str(report.path))
            segs = [s.model_dump() for s in truth.segments]
            for k in range(1, len(segs)):
                segs[k]["start"] += shift
                segs[k - 1]["end"] += shift
            cut = Segmentation.model_validate({**truth.model_dump(), "segments": segs})
            refined, moved = refine_by_states(cut, demo, scene, found)
            assert [m.vlm for m in moved] == [s.start + shift for s in truth.segments[1:]]
            starts = np.array([s.start for s in refined.segments[1:]])
            assert np.abs(starts - [s.start for s in truth.segments[1:]]).max() <= 5, moved
            assert {m.cue for m in moved} == {"rest"}, moved


def test_rests_are_runs_of_small_translation_commands_and_how_they_are_left() -> None:
    """The rest cue reads the commanded translation: a run below REST of the brisk command, the
    frame the arm moves off, and how decisively (a jump to full speed beats a creep)."""
    from aas_plan.vlm.refine import REST, _Rests, command_sizes

    moving = [1.0, 0, 0]
    actions = np.array([moving] * 5 + [[0, 0, 0]] * 3 + [moving] * 4 + [[0.01, 0, 0]] + [[0.3, 0, 0]] * 4)
    size = command_sizes(np.hstack([actions, np.zeros((len(actions), 4))]))
    assert size.max() == pytest.approx(1.0) and size[5] == 0.0
    rests = _Rests(size)
    assert list(rests.rest) == list(size <= REST)
    ends = rests.ends(0, len(actions) - 1)
    assert [(first, c) for first, c, _ in ends] == [(5, 8), (12, 13)]
    assert ends[0][2] > ends[1][2] > 0
    assert _Rests(np.zeros(0)).ends(0, 10) == []
