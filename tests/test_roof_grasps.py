"""Under a roof, on tiny models (no LIBERO): how much room a roof leaves over the floor (rays
up), and a pinch that is to keep the hand out of where the object goes takes it where it stands
out furthest from its centre (a mug by its handle) rather than nearest to it."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from aas_plan.options.geometry import free_run, geom_points, grasp_candidates, headroom, height_map

SHELF = """
<mujoco>
  <worldbody>
    <geom name="floor" type="box" size="0.2 0.2 0.005" pos="0 0 0"/>
    <geom name="roof" type="box" size="0.1 0.2 0.005" pos="0.1 0 0.12"/>
  </worldbody>
</mujoco>
"""


def _on_table(half: float, body: str) -> str:
    """A tiny model: a table ``half`` wide each way, and one body on it."""
    table = f'<geom name="table" type="box" size="{half} {half} 0.005" pos="0 0 -0.005"/>'
    return f"<mujoco><worldbody>{table}{body}</worldbody></mujoco>"


MUG = _on_table(
    0.3,
    """<body name="mug" pos="0 0 0">
      <geom name="cup" type="box" size="0.03 0.03 0.04" pos="0 0 0.04"/>
      <geom name="handle" type="box" size="0.02 0.004 0.015" pos="0.05 0 0.045"/>
    </body>""",
)

PAN = _on_table(
    0.4,
    """<body name="pan" pos="0 0 0">
      <geom name="bowl" type="cylinder" size="0.08 0.02" pos="0 0 0.02"/>
      <geom name="handle" type="box" size="0.07 0.012 0.0065" pos="0.15 0 0.045"/>
    </body>""",
)


def _load(xml: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _mapped(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> tuple[int, np.ndarray, float, Any]:
    """A body's id, its geoms, their lowest point's height and a fine height map round them."""
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    geoms = np.flatnonzero(model.geom_bodyid == body)
    pts = geom_points(model, data, geoms)
    lo, hi = pts.min(0), pts.max(0)
    hmap = height_map(model, data, lo[:2] - 0.11, hi[:2] + 0.11, geoms, ignore=(), step=0.004)
    return body, geoms, float(lo[2]), hmap


def test_headroom_is_the_way_up_to_the_roof() -> None:
    model, data = _load(SHELF)
    room = headroom(model, data, np.array([[0.1, 0.0, 0.006], [-0.1, 0.0, 0.006]]), ignore=())
    assert abs(room[0] - (0.115 - 0.006)) < 1e-6  # up to the roof's underside
    assert np.isinf(room[1])  # nothing over the open half


def test_a_run_sideways_ends_at_a_wall() -> None:
    """`free_run` (what `placing.open_sides` reads a layer's open sides by): along +x from under
    the roof the way is open, along -x it meets nothing either, up it meets the roof."""
    model, data = _load(
        SHELF.replace(
            "</worldbody>",
            '<geom name="wall" type="box" size="0.005 0.2 0.06" pos="0.2 0 0.06"/></worldbody>',
        )
    )
    start = np.array([[0.1, 0.0, 0.05]])
    assert abs(free_run(model, data, start, np.array([1.0, 0.0, 0.0]), ignore=())[0] - 0.095) < 1e-6
    assert np.isinf(free_run(model, data, start, np.array([-1.0, 0.0, 0.0]), ignore=())[0])
    assert abs(free_run(model, data, start, np.array([0.0, 0.0, 1.0]), ignore=())[0] - 0.065) < 1e-6


def test_a_slab_is_taken_level_square_to_its_faces_first() -> None:
    """A level pinch of a slab (a book's section, turned 30°) tries its own axes first, nearest
    the way ahead; a round section only the evenly spread directions."""
    from aas_plan.options.side import DIRECTIONS, _turns

    turn = np.radians(30)
    rect = np.array([[x, y, 0.0] for x in np.linspace(-0.05, 0.05, 11) for y in (-0.012, 0.012)])
    rot = np.array([[np.cos(turn), -np.sin(turn), 0], [np.sin(turn), np.cos(turn), 0], [0, 0, 1]])
    turns = _turns(rect @ rot.T, away=0.0)
    assert np.allclose(sorted(np.degrees(turns[:4]) % 360), [30, 120, 210, 300], atol=1e-6)
    assert abs(np.degrees(turns[0]) - 30) < 1e-6  # nearest ahead first
    ring = np.array(
        [[np.cos(a) * 0.03, np.sin(a) * 0.03, 0.0] for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)]
    )
    assert len(_turns(ring, away=0.0)) == DIRECTIONS
    assert len(_turns(rect @ rot.T, away=0.0, own=False)) == DIRECTIONS  # a lay-down pinch: as before


def test_an_outward_pinch_takes_the_handle() -> None:
    model, data = _load(MUG)
    body, _, bottom, hmap = _mapped(model, data, "mug")
    centre = np.array(data.xipos[body])
    near = grasp_candidates(hmap, centre, bottom - 0.005, openings=(0.04,))
    out = grasp_candidates(hmap, centre, bottom - 0.005, openings=(0.04,), outward=True)
    assert near and out
    assert abs(near[0].pos[0]) < 0.02  # across the cup, near its centre
    assert out[0].pos[0] > 0.035  # across the handle, 3.5 cm and more out


def test_spots_out_to_a_roofed_edge_are_checked_after_the_others() -> None:
    from aas_plan.options.placing import CHECKED, Placement, _firsts

    def place(i: int, edge: bool) -> Placement:
        return Placement(np.array([float(i), 0.0]), 0.0, np.zeros(3), 0.0, 0.0, float(i), edge=edge)

    found = [place(i, False) for i in range(CHECKED + 5)] + [place(100 + i, True) for i in range(CHECKED + 5)]
    kept = _firsts(found)
    assert len(kept) == 2 * CHECKED  # the first of the plain spots and as many of the edge ones
    assert (np.array([float(CHECKED), 0.0]).tobytes(), 0.0) not in kept
    assert (np.array([100.0, 0.0]).tobytes(), 0.0) in kept


def test_a_thing_hanging_tilted_is_set_upright_by_leaning_the_hand() -> None:
    from aas_plan.options.control import axis_rotation, top_down
    from aas_plan.options.placing import LEAN_MAX, Placement, rotation, upright_lean

    hand = top_down(0.7)
    up = np.array([0.0, 0.0, 1.0])
    assert not upright_lean(hand, up).any()  # upright already
    # the thing turned in the fingers about the closing axis (a mug from its handle, the hand's
    # x), about the axis across it (a bowl from its rim, the hand's y), or about both
    turns = ((hand[:, 0], 0.2), (hand[:, 0], -0.3), (hand[:, 1], 0.26), (hand[:, 0] + hand[:, 1], 0.3))
    for pivot, tilt in turns:
        axis = axis_rotation(pivot / np.linalg.norm(pivot), tilt) @ up
        lean = upright_lean(hand, axis)
        assert np.isclose(np.linalg.norm(lean), abs(tilt))  # the least turn that rights it
        leaned = hand @ rotation(lean)
        # the thing turns with the hand: its axis in the hand's frame stays, and comes upright
        assert np.allclose(leaned @ (hand.T @ axis), up, atol=1e-9)
        place = Placement(np.zeros(2), 0.0, np.zeros(3), 0.7, 0.0, 0.0, lean=lean)
        assert np.allclose(place.orientation, leaned)
    assert not upright_lean(hand, axis_rotation(hand[:, 1], LEAN_MAX + 0.1) @ up).any()  # too far over


def test_a_pinch_over_a_raised_handle_is_seated_where_its_pads_close_on_it() -> None:
    """A pan's handle, 1.3 cm thick, stands 3.9 cm over the table: from above the height map sees
    its top only, so the outward pinches planned on it come down below the handle, into air.
    Seated, one rises along its approach until the fingers close on the handle, its depth and
    score less; one at the handle's very end, its pads half past it, is none; a pinch already at
    the handle's height stays as it is, and one with nothing between its fingers is none."""
    from aas_plan.options.control import top_down
    from aas_plan.options.geometry import FINGER_WIDTH, MIN_DEPTH, Grasp, bite
    from aas_plan.options.grasping import MIN_BITE, seated

    model, data = _load(PAN)
    body, geoms, bottom, hmap = _mapped(model, data, "pan")
    out = grasp_candidates(hmap, np.array(data.xipos[body]), bottom - 0.005, openings=(0.04,), outward=True)
    assert out[0].pos[0] > 0.22 - FINGER_WIDTH / 2  # the farthest: at the handle's end
    assert all(bite(model, data, geoms, g.pos, top_down(g.yaw), g.half_open, ()) < MIN_BITE for g in out[:5])
    assert seated(model, data, geoms, out[0], top_down(out[0].yaw)) is None  # its pads half past the end
    seats = [(g, seated(model, data, geoms, g, top_down(g.yaw))) for g in out]
    handle, held = max(((g, s) for g, s in seats if s is not None), key=lambda t: t[1].score)
    frame = top_down(handle.yaw)
    assert 0.08 + 0.01 < held.pos[0] < 0.22  # on the handle
    assert 0.0385 < held.pos[2] < 0.0515 and np.allclose(held.pos[:2], handle.pos[:2])
    assert MIN_DEPTH < held.depth < handle.depth and held.score < handle.score
    assert bite(model, data, geoms, held.pos, frame, held.half_open, ()) >= MIN_BITE
    across = Grasp(np.array([0.15, 0.0, 0.044]), np.pi / 2, 0.0075, 0.024, 0.02)
    assert seated(model, data, geoms, across, top_down(np.pi / 2)) is across  # on it as it is
    air = Grasp(np.array([0.3, 0.0, 0.03]), 0.0, 0.02, 0.01, 0.04)
    assert seated(model, data, geoms, air, top_down(0.0)) is None
