<!-- A tiny tabletop for tests without LIBERO: a table plane, a box "bowl" and a flat "plate" on
     free joints, a cabinet whose top drawer slides (its region site on the drawer), a microwave
     whose door swings on a hinge, and robosuite's four Panda finger geoms on slides, named as
     LIBERO's models name them. -->
<mujoco model="tiny_tabletop">
  <compiler inertiafromgeom="true"/>
  <default><geom mass="0.05"/></default>
  <worldbody>
    <geom name="table_top" type="box" size="0.6 0.6 0.02" pos="0 0 0.88" group="0"/>
    <site name="main_table_bowl_region" pos="-0.1 -0.2 0.9" size="0.05 0.05 0.01"/>
    <site name="main_table_plate_region" pos="-0.1 0.2 0.9" size="0.05 0.05 0.01"/>
    <body name="akita_black_bowl_1_main" pos="-0.1 -0.2 0.93">
      <freejoint/>
      <geom name="bowl_g" type="box" size="0.03 0.03 0.025" mass="0.1" group="0"/>
      <geom name="bowl_visual" type="box" size="0.03 0.03 0.025" group="1" contype="0" conaffinity="0"/>
    </body>
    <body name="plate_1_main" pos="-0.1 0.2 0.905">
      <freejoint/>
      <geom name="plate_g" type="box" size="0.06 0.06 0.005" mass="0.1" group="0"/>
    </body>
    <body name="wooden_cabinet_1_main" pos="0.3 0 0.9">
      <geom name="cabinet_shell" type="box" size="0.1 0.1 0.005" pos="0 0 0.3" group="0"/>
      <body name="wooden_cabinet_1_top_drawer" pos="0 0 0.2">
        <joint name="wooden_cabinet_1_top_level" type="slide" axis="1 0 0" range="-0.2 0.01"/>
        <geom name="drawer_bottom" type="box" size="0.08 0.08 0.005" group="0"/>
        <site name="wooden_cabinet_1_top_region" pos="0 0 0.03" size="0.07 0.07 0.03"/>
      </body>
    </body>
    <body name="microwave_1_main" pos="0.3 0.4 0.95">
      <geom name="microwave_shell" type="box" size="0.1 0.1 0.005" group="0"/>
      <site name="microwave_1_heating_region" pos="0 0 0.05" size="0.05 0.05 0.04"/>
      <body name="microwave_1_door" pos="-0.1 0 0.05">
        <joint name="microwave_1_microjoint" type="hinge" axis="0 0 1" range="-2.0 0.0"/>
        <geom name="door_g" type="box" size="0.005 0.1 0.05" pos="0 0.1 0" group="0"/>
      </body>
    </body>
    <body name="gripper0_right_gripper" pos="0 -0.6 1.2">
      <joint name="hand_x" type="slide" axis="1 0 0" range="-2 2"/>
      <joint name="hand_y" type="slide" axis="0 1 0" range="-2 2"/>
      <joint name="hand_z" type="slide" axis="0 0 1" range="-2 2"/>
      <geom name="gripper0_palm" type="box" size="0.01 0.05 0.01" pos="0 0 0.04" group="0"/>
      <body name="gripper0_leftfinger" pos="0 0.04 0">
        <joint name="finger_left" type="slide" axis="0 -1 0" range="0 0.04"/>
        <geom name="gripper0_finger1_collision" type="box" size="0.01 0.004 0.02" group="0"/>
        <geom name="gripper0_finger1_pad_collision" type="box" size="0.008 0.002 0.008" pos="0 -0.004 -0.01" group="0"/>
      </body>
      <body name="gripper0_rightfinger" pos="0 -0.04 0">
        <joint name="finger_right" type="slide" axis="0 1 0" range="0 0.04"/>
        <geom name="gripper0_finger2_collision" type="box" size="0.01 0.004 0.02" group="0"/>
        <geom name="gripper0_finger2_pad_collision" type="box" size="0.008 0.002 0.008" pos="0 0.004 -0.01" group="0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
