"""Under a roof, on tiny models (no LIBERO): how much room a roof leaves over the floor (rays
up), and a pinch that is to keep the hand out of where the object goes takes it where it stands
out furthest from its centre (a mug by its handle) rather than nearest to it."""

from __future__ import annotations

import mujoco
import numpy as np

from aas_plan.options.geometry import geom_points, grasp_candidates, headroom, height_map

SHELF = """
<mujoco>
  <worldbody>
    <geom name="floor" type="box" size="0.2 0.2 0.005" pos="0 0 0"/>
    <geom name="roof" type="box" size="0.1 0.2 0.005" pos="0.1 0 0.12"/>
  </worldbody>
</mujoco>
"""

MUG = """
<mujoco>
  <worldbody>
    <geom name="table" type="box" size="0.3 0.3 0.005" pos="0 0 -0.005"/>
    <body name="mug" pos="0 0 0">
      <geom name="cup" type="box" size="0.03 0.03 0.04" pos="0 0 0.04"/>
      <geom name="handle" type="box" size="0.02 0.004 0.015" pos="0.05 0 0.045"/>
    </body>
  </worldbody>
</mujoco>
"""


def _load(xml: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_headroom_is_the_way_up_to_the_roof() -> None:
    model, data = _load(SHELF)
    room = headroom(model, data, np.array([[0.1, 0.0, 0.006], [-0.1, 0.0, 0.006]]), ignore=())
    assert abs(room[0] - (0.115 - 0.006)) < 1e-6  # up to the roof's underside
    assert np.isinf(room[1])  # nothing over the open half


def test_an_outward_pinch_takes_the_handle() -> None:
    model, data = _load(MUG)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "mug")
    geoms = np.flatnonzero(model.geom_bodyid == body)
    pts = geom_points(model, data, geoms)
    lo, hi = pts.min(0), pts.max(0)
    hmap = height_map(model, data, lo[:2] - 0.11, hi[:2] + 0.11, geoms, ignore=(), step=0.004)
    centre = np.array(data.xipos[body])
    near = grasp_candidates(hmap, centre, lo[2] - 0.005, openings=(0.04,))
    out = grasp_candidates(hmap, centre, lo[2] - 0.005, openings=(0.04,), outward=True)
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
