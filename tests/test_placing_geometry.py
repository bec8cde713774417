"""What a placement reads off the scene, on a tiny model (no LIBERO): a drawer-like tray with
walls and a slab overhanging half of it, and a bowl-like body whose rim is wider than its foot.
Rays from above meet the slab, rays from inside the tray meet its floor, a wall the rays start
in counts by its top, and a rim that lands on a wall before the foot does is a tilted rest; the
slab is a roof over the spots under it and a way in from the side starts just out from under it;
a held bowl whose rim would land on a wall is shifted the least that clears it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from aas_plan.options.geometry import HeightMap, floor_map, geom_points, height_map
from aas_plan.options.placing import (
    COVERED,
    SIDE_ROOM,
    Placement,
    base,
    nudge,
    roofed_share,
    support_under,
    tipped,
    way_out,
)

SCENE = """
<mujoco>
  <worldbody>
    <geom name="floor" type="box" size="0.2 0.2 0.005" pos="0 0 0"/>
    <geom name="front" type="box" size="0.005 0.2 0.03" pos="-0.2 0 0.03"/>
    <geom name="back" type="box" size="0.005 0.2 0.03" pos="0.2 0 0.03"/>
    <geom name="slab" type="box" size="0.1 0.2 0.005" pos="0.1 0 0.12"/>
    <body name="bowl" pos="0 0 0.5">
      <freejoint/>
      <geom name="foot" type="cylinder" size="0.02 0.005" pos="0 0 0.005"/>
      <geom name="rim" type="cylinder" size="0.05 0.005" pos="0 0 0.04"/>
    </body>
  </worldbody>
</mujoco>
"""


Scene = tuple[mujoco.MjModel, mujoco.MjData]


@pytest.fixture(scope="module")
def scene() -> Scene:
    model = mujoco.MjModel.from_xml_string(SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _bowl(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "bowl")
    geoms = np.flatnonzero(model.geom_bodyid == body)
    return geom_points(model, data, geoms), np.array(data.xpos[body])


def test_rays_from_inside_meet_the_floor_under_an_overhang(
    scene: Scene,
) -> None:
    model, data = scene
    bowl = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "bowl")}
    lo, hi = np.array([-0.25, -0.05]), np.array([0.25, 0.05])
    above = height_map(model, data, lo, hi, [], bowl, step=0.01)
    inside = floor_map(model, data, lo, hi, bowl, level=0.02, step=0.01)

    def at(hmap: object, x: float) -> float:
        return float(hmap.at(np.array([[x, 0.0]]))[0])  # type: ignore[attr-defined]

    assert at(above, 0.1) == pytest.approx(0.125, abs=1e-6)  # the slab, seen from above
    assert at(inside, 0.1) == pytest.approx(0.005, abs=1e-6)  # the floor under it
    assert at(inside, -0.1) == pytest.approx(0.005, abs=1e-6)  # open above: the same floor
    assert at(inside, -0.2) == pytest.approx(0.06, abs=1e-6)  # level inside the wall: its top
    assert at(above, -0.2) == pytest.approx(0.06, abs=1e-6)


def test_a_rim_over_a_wall_is_a_tilted_rest(scene: Scene) -> None:
    model, data = scene
    body = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "bowl")}
    pts, origin = _bowl(model, data)
    foot = base(pts, origin)
    assert foot[1].max() > 0.03  # the rim's band, well above the foot
    hmap = height_map(model, data, np.array([-0.3, -0.1]), np.array([0.3, 0.1]), [], body, step=0.005)
    spots = np.array([[-0.1, 0.0], [-0.17, 0.0]])  # the open half's middle; the rim over the front wall
    rest = support_under(hmap, foot, spots)
    assert rest[0] == pytest.approx(0.005, abs=1e-3)  # on the floor
    # the rim (3.5 cm above the foot's bottom) comes down on the 6 cm wall first
    assert rest[1] == pytest.approx(0.06 - 0.035, abs=2e-3)
    assert list(tipped(hmap, foot, spots)) == [False, True]
    # the foot alone (as the outline under the lowest centimetre would have it) sees only the floor
    level = (foot[0][foot[1] == 0.0], foot[1][foot[1] == 0.0])
    assert support_under(hmap, level, spots)[1] == pytest.approx(0.005, abs=1e-3)


def _maps(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[HeightMap, HeightMap]:
    body = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "bowl")}
    lo, hi = np.array([-0.3, -0.1]), np.array([0.3, 0.1])
    return height_map(model, data, lo, hi, [], body, step=0.005), floor_map(
        model, data, lo, hi, body, 0.02, 0.005
    )


def test_the_slab_is_a_roof_only_over_the_spots_under_it(scene: Scene) -> None:
    model, data = scene
    above, inside = _maps(model, data)
    hidden = HeightMap(above.x, above.y, (above.height > inside.height + COVERED).astype(float), above.mine)
    pts, origin = _bowl(model, data)
    outline = base(pts, origin)[0]
    share = roofed_share(hidden, outline, np.array([[-0.1, 0.0], [0.0, 0.0], [0.1, 0.0]]))
    assert share[0] == 0.0  # the open half: straight down
    assert 0.3 < share[1] < 0.7  # half the rim under the slab's edge
    assert share[2] == 1.0  # all under it
    # the walls are no roof: seen from above and from inside they stand as high
    assert roofed_share(hidden, outline, np.array([[-0.17, 0.0]]))[0] == 0.0
    # in along +x to the middle of the slab: back out until the rim (5 cm) clears its edge at x = 0
    place = Placement(np.array([0.1, 0.0]), 0.0, np.zeros(3), 0.0, 0.005, 0.0, np.array([1.0, 0.0, 0.0]))
    out = way_out(hidden, outline, place, most=0.4)
    assert out == pytest.approx(0.15 + SIDE_ROOM, abs=0.011)
    assert way_out(hidden, outline, place, most=0.1) == 0.1  # no way out within reach: all of it


def test_a_held_bowl_over_a_wall_is_shifted_off_it(scene: Scene) -> None:
    model, data = scene
    above, _ = _maps(model, data)
    pts, origin = _bowl(model, data)
    foot = base(pts, origin)
    floor = 0.005
    assert np.all(nudge(above, foot, np.array([-0.1, 0.0]), floor) == 0.0)  # already clear
    # the rim (5 cm) 1.5 cm over the front wall's inner face at x = -0.195: shifted in by that
    shift = nudge(above, foot, np.array([-0.16, 0.0]), floor)
    assert shift is not None
    assert 0.01 <= shift[0] <= 0.02 and abs(shift[1]) <= 0.004
    assert support_under(above, foot, (np.array([-0.16, 0.0]) + shift)[None])[0] <= floor + 0.002
    assert nudge(above, foot, np.array([-0.19, 0.0]), floor) is None  # further than it may go
