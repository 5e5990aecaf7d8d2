<!--
  A static vertical ladder of real size (included by scene_ladder.xml). Units: metres.
  Two rails (box stiles 5 cm deep x 4 cm wide) at y = +-0.225 (0.45 m apart, centre to
  centre), x = 0.40 m, from the floor to z = 2.70; 8 round rungs (capsules, radius 16 mm)
  along y at x = 0.40, z = 0.30, 0.60, ..., 2.40 (0.30 m apart). Climbed facing +x: the
  character stands on the -x side. Geoms collide with the humanoid; the body has no joint.

  Object curves (paper 4.3, Fig. 4: 8 polygon curves), sites ladder_curve<K>_<I> = vertex I
  of curve K, all on the ladder's geometry (rail and rung axes):
    0 left rail (+y), 1 right rail (-y): floor -> top, through every rung height;
    2, 3, 4, 5: rungs 1, 2, 3, 4 (the rungs the feet stand on), left -> right;
    6: rungs 5 and 6, 7: rungs 7 and 8 (the hand holds), each an open U-shaped polygon
       left end of the lower rung -> its right end -> up the right rail -> right end of the
       upper rung -> its left end, so a limb passing between the two rungs winds around it.
-->
<mujoco model="ladder">
  <worldbody>
    <body name="ladder" pos="0 0 0">
      <geom name="ladder_rail_l" type="box" pos="0.4 0.225 1.350" size="0.025 0.02 1.350"
            contype="1" conaffinity="1" rgba="0.55 0.57 0.6 1"/>
      <geom name="ladder_rail_r" type="box" pos="0.4 -0.225 1.350" size="0.025 0.02 1.350"
            contype="1" conaffinity="1" rgba="0.55 0.57 0.6 1"/>
      <geom name="ladder_rung1" type="capsule" size="0.016" fromto="0.4 0.205 0.30 0.4 -0.205 0.30"
            contype="1" conaffinity="1" rgba="0.7 0.72 0.75 1"/>
      <geom name="ladder_rung2" type="capsule" size="0.016" fromto="0.4 0.205 0.60 0.4 -0.205 0.60"
            contype="1" conaffinity="1" rgba="0.7 0.72 0.75 1"/>
      <geom name="ladder_rung3" type="capsule" size="0.016" fromto="0.4 0.205 0.90 0.4 -0.205 0.90"
            contype="1" conaffinity="1" rgba="0.7 0.72 0.75 1"/>
      <geom name="ladder_rung4" type="capsule" size="0.016" fromto="0.4 0.205 1.20 0.4 -0.205 1.20"
            contype="1" conaffinity="1" rgba="0.7 0.72 0.75 1"/>
      <geom name="ladder_rung5" type="capsule" size="0.016" fromto="0.4 0.205 1.50 0.4 -0.205 1.50"
            contype="1" conaffinity="1" rgba="0.7 0.72 0.75 1"/>
      <geom name="ladder_rung6" type="capsule" size="0.016" fromto="0.4 0.205 1.80 0.4 -0.205 1.80"
            contype="1" conaffinity="1" rgba="0.7 0.72 0.75 1"/>
      <geom name="ladder_rung7" type="capsule" size="0.016" fromto="0.4 0.205 2.10 0.4 -0.205 2.10"
            contype="1" conaffinity="1" rgba="0.7 0.72 0.75 1"/>
      <geom name="ladder_rung8" type="capsule" size="0.016" fromto="0.4 0.205 2.40 0.4 -0.205 2.40"
            contype="1" conaffinity="1" rgba="0.7 0.72 0.75 1"/>
      <!-- curves 0-1: rails, floor to top through every rung height -->
      <site name="ladder_curve0_0" pos="0.400 0.225 0.000"/>
      <site name="ladder_curve0_1" pos="0.400 0.225 0.300"/>
      <site name="ladder_curve0_2" pos="0.400 0.225 0.600"/>
      <site name="ladder_curve0_3" pos="0.400 0.225 0.900"/>
      <site name="ladder_curve0_4" pos="0.400 0.225 1.200"/>
      <site name="ladder_curve0_5" pos="0.400 0.225 1.500"/>
      <site name="ladder_curve0_6" pos="0.400 0.225 1.800"/>
      <site name="ladder_curve0_7" pos="0.400 0.225 2.100"/>
      <site name="ladder_curve0_8" pos="0.400 0.225 2.400"/>
      <site name="ladder_curve0_9" pos="0.400 0.225 2.700"/>
      <site name="ladder_curve1_0" pos="0.400 -0.225 0.000"/>
      <site name="ladder_curve1_1" pos="0.400 -0.225 0.300"/>
      <site name="ladder_curve1_2" pos="0.400 -0.225 0.600"/>
      <site name="ladder_curve1_3" pos="0.400 -0.225 0.900"/>
      <site name="ladder_curve1_4" pos="0.400 -0.225 1.200"/>
      <site name="ladder_curve1_5" pos="0.400 -0.225 1.500"/>
      <site name="ladder_curve1_6" pos="0.400 -0.225 1.800"/>
      <site name="ladder_curve1_7" pos="0.400 -0.225 2.100"/>
      <site name="ladder_curve1_8" pos="0.400 -0.225 2.400"/>
      <site name="ladder_curve1_9" pos="0.400 -0.225 2.700"/>
      <!-- curves 2-5: rungs 1-4 -->
      <site name="ladder_curve2_0" pos="0.400 0.225 0.300"/>
      <site name="ladder_curve2_1" pos="0.400 -0.225 0.300"/>
      <site name="ladder_curve3_0" pos="0.400 0.225 0.600"/>
      <site name="ladder_curve3_1" pos="0.400 -0.225 0.600"/>
      <site name="ladder_curve4_0" pos="0.400 0.225 0.900"/>
      <site name="ladder_curve4_1" pos="0.400 -0.225 0.900"/>
      <site name="ladder_curve5_0" pos="0.400 0.225 1.200"/>
      <site name="ladder_curve5_1" pos="0.400 -0.225 1.200"/>
      <!-- curves 6-7: rungs 5+6 and 7+8 as open U polygons -->
      <site name="ladder_curve6_0" pos="0.400 0.225 1.500"/>
      <site name="ladder_curve6_1" pos="0.400 -0.225 1.500"/>
      <site name="ladder_curve6_2" pos="0.400 -0.225 1.800"/>
      <site name="ladder_curve6_3" pos="0.400 0.225 1.800"/>
      <site name="ladder_curve7_0" pos="0.400 0.225 2.100"/>
      <site name="ladder_curve7_1" pos="0.400 -0.225 2.100"/>
      <site name="ladder_curve7_2" pos="0.400 -0.225 2.400"/>
      <site name="ladder_curve7_3" pos="0.400 0.225 2.400"/>
    </body>
  </worldbody>
</mujoco>
