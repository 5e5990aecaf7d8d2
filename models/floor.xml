<!-- Shared floor, light and visual settings of the scenes (scene_basic, scene_chair,
     scene_ladder include this file). The floor is the plane z = 0. -->
<mujoco model="floor">
  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.77" width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
  </asset>
  <worldbody>
    <light name="key" pos="1.5 -1.5 3.5" dir="-0.4 0.4 -1" diffuse="0.5 0.5 0.5"/>
    <geom name="floor" type="plane" size="6 6 0.1" material="floor"/>
  </worldbody>
</mujoco>
