<!--
  A static chair of real size (included by scene_chair.xml). Units: metres.
  Seat 0.45 x 0.45 m, 3 cm thick, top at z = 0.45, centred at x = y = 0; four 3.6 cm square
  legs under the seat corners; backrest on the -x side (the sitter faces +x): two posts
  rising to z = 0.90 (0.45 m above the seat) and a panel between them (z 0.58 - 0.88).
  Geoms collide with the humanoid (contype/conaffinity 1); the body has no joint.

  Object curves (paper 4.3, Fig. 4: 10 polygon curves), sites chair_curve<K>_<I> = vertex I
  of curve K, all on the chair's geometry (leg and post axes, seat top edges):
    0 front-left leg (+x +y), 1 front-right leg (+x -y), 2 back-right leg (-x -y),
    3 back-left leg (-x +y): floor -> under the seat, along the leg axis;
    4 seat front edge, 5 seat right edge (-y), 6 seat back edge, 7 seat left edge (+y):
    along the top edges of the seat;
    8 left backrest post (+y), 9 right backrest post (-y): seat top -> post top, post axis.
-->
<mujoco model="chair">
  <worldbody>
    <body name="chair" pos="0 0 0">
      <geom name="chair_seat" type="box" pos="0 0 0.435" size="0.225 0.225 0.015"
            contype="1" conaffinity="1" rgba="0.62 0.45 0.3 1"/>
      <geom name="chair_leg_fl" type="box" pos="0.2 0.2 0.21" size="0.018 0.018 0.21"
            contype="1" conaffinity="1" rgba="0.5 0.36 0.24 1"/>
      <geom name="chair_leg_fr" type="box" pos="0.2 -0.2 0.21" size="0.018 0.018 0.21"
            contype="1" conaffinity="1" rgba="0.5 0.36 0.24 1"/>
      <geom name="chair_leg_br" type="box" pos="-0.2 -0.2 0.21" size="0.018 0.018 0.21"
            contype="1" conaffinity="1" rgba="0.5 0.36 0.24 1"/>
      <geom name="chair_leg_bl" type="box" pos="-0.2 0.2 0.21" size="0.018 0.018 0.21"
            contype="1" conaffinity="1" rgba="0.5 0.36 0.24 1"/>
      <geom name="chair_post_l" type="box" pos="-0.205 0.2 0.675" size="0.018 0.018 0.225"
            contype="1" conaffinity="1" rgba="0.5 0.36 0.24 1"/>
      <geom name="chair_post_r" type="box" pos="-0.205 -0.2 0.675" size="0.018 0.018 0.225"
            contype="1" conaffinity="1" rgba="0.5 0.36 0.24 1"/>
      <geom name="chair_back" type="box" pos="-0.205 0 0.73" size="0.012 0.182 0.15"
            contype="1" conaffinity="1" rgba="0.62 0.45 0.3 1"/>
      <!-- curves 0-3: legs -->
      <site name="chair_curve0_0" pos="0.2 0.2 0"/>
      <site name="chair_curve0_1" pos="0.2 0.2 0.42"/>
      <site name="chair_curve1_0" pos="0.2 -0.2 0"/>
      <site name="chair_curve1_1" pos="0.2 -0.2 0.42"/>
      <site name="chair_curve2_0" pos="-0.2 -0.2 0"/>
      <site name="chair_curve2_1" pos="-0.2 -0.2 0.42"/>
      <site name="chair_curve3_0" pos="-0.2 0.2 0"/>
      <site name="chair_curve3_1" pos="-0.2 0.2 0.42"/>
      <!-- curves 4-7: seat top edges (front, right, back, left) -->
      <site name="chair_curve4_0" pos="0.225 0.225 0.45"/>
      <site name="chair_curve4_1" pos="0.225 -0.225 0.45"/>
      <site name="chair_curve5_0" pos="0.225 -0.225 0.45"/>
      <site name="chair_curve5_1" pos="-0.225 -0.225 0.45"/>
      <site name="chair_curve6_0" pos="-0.225 -0.225 0.45"/>
      <site name="chair_curve6_1" pos="-0.225 0.225 0.45"/>
      <site name="chair_curve7_0" pos="-0.225 0.225 0.45"/>
      <site name="chair_curve7_1" pos="0.225 0.225 0.45"/>
      <!-- curves 8-9: backrest posts -->
      <site name="chair_curve8_0" pos="-0.205 0.2 0.45"/>
      <site name="chair_curve8_1" pos="-0.205 0.2 0.9"/>
      <site name="chair_curve9_0" pos="-0.205 -0.2 0.45"/>
      <site name="chair_curve9_1" pos="-0.205 -0.2 0.9"/>
    </body>
  </worldbody>
</mujoco>
