"""What a placement reads off the scene, on a tiny model (no LIBERO): a drawer-like tray with
walls and a slab overhanging half of it, and a bowl-like body whose rim is wider than its foot.
Rays from above meet the slab, rays from inside the tray meet its floor, a wall the rays start
in counts by its top, and a rim that lands on a wall before the foot does is a tilted rest."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from aas_plan.options.geometry import floor_map, geom_points, height_map
from aas_plan.options.placing import base, support_under, tipped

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
