<!--
  A 20-DoF servo humanoid of the ROBOTIS OP3 class, in primitive geometry, for checking
  retargeted servo poses for self-penetration (topoik_robot.servo).
  Z up, facing +x, +y is the robot's left. Joint names, order and axes follow the OP3 URDF
  (e.g. r_sho_pitch 0 -1 0, l_sho_pitch 0 1 0, *_sho_roll -1 0 0, *_el 1 0 0,
  *_hip_yaw 0 0 -1, *_hip_roll -1 0 0, r_hip_pitch/r_knee 0 -1 0, l_ 0 1 0,
  r_ank_pitch 0 1 0, l_ 0 -1 0, *_ank_roll 1 0 0, head_pan 0 0 1, head_tilt 0 -1 0).
  At qpos0 (all joint angles 0) the arms hang straight down, the legs are straight and the
  feet are flat with the soles at z = 0. Dimensions are OP3-like (about 0.51 m tall);
  ranges are the OP3's +-0.9 pi. Every link with volume collides with every other except
  anatomically adjacent ones: parent-child pairs (MuJoCo's filterparent) and the pairs in
  <contact><exclude>.
-->
<mujoco model="servo_humanoid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <default>
    <joint type="hinge" range="-2.827433 2.827433" damping="0.1" armature="0.005"/>
    <geom contype="1" conaffinity="1" condim="3" density="600" rgba="0.3 0.3 0.32 1"/>
    <default class="servo">
      <geom type="box" rgba="0.15 0.15 0.15 1"/>
    </default>
    <default class="limb">
      <geom type="capsule" rgba="0.85 0.85 0.88 1"/>
    </default>
  </default>
  <worldbody>
    <body name="body_link" pos="0 0 0.283">
      <freejoint name="root"/>
      <geom name="torso" type="box" pos="0 0 0.085" size="0.05 0.06 0.078"/>
      <!-- head -->
      <body name="head_pan_link" pos="0 0 0.175">
        <joint name="head_pan" axis="0 0 1"/>
        <geom name="neck" class="servo" pos="0 0 0.012" size="0.012 0.014 0.012"/>
        <body name="head_tilt_link" pos="0 0 0.03">
          <joint name="head_tilt" axis="0 -1 0"/>
          <geom name="head" type="sphere" pos="0.01 0 0.052" size="0.05" rgba="0.85 0.85 0.88 1"/>
        </body>
      </body>
      <!-- right arm -->
      <body name="r_sho_pitch_link" pos="0 -0.082 0.14">
        <joint name="r_sho_pitch" axis="0 -1 0"/>
        <geom name="r_shoulder" class="servo" pos="0 -0.01 0" size="0.017 0.012 0.017"/>
        <body name="r_sho_roll_link" pos="0 -0.025 0">
          <joint name="r_sho_roll" axis="-1 0 0"/>
          <geom name="r_upper_arm" class="limb" fromto="0 0 -0.01 0 0 -0.08" size="0.018"/>
          <body name="r_el_link" pos="0 0 -0.09">
            <joint name="r_el" axis="1 0 0"/>
            <geom name="r_forearm" class="limb" fromto="0 0 -0.012 0 0 -0.13" size="0.016"/>
          </body>
        </body>
      </body>
      <!-- left arm -->
      <body name="l_sho_pitch_link" pos="0 0.082 0.14">
        <joint name="l_sho_pitch" axis="0 1 0"/>
        <geom name="l_shoulder" class="servo" pos="0 0.01 0" size="0.017 0.012 0.017"/>
        <body name="l_sho_roll_link" pos="0 0.025 0">
          <joint name="l_sho_roll" axis="-1 0 0"/>
          <geom name="l_upper_arm" class="limb" fromto="0 0 -0.01 0 0 -0.08" size="0.018"/>
          <body name="l_el_link" pos="0 0 -0.09">
            <joint name="l_el" axis="1 0 0"/>
            <geom name="l_forearm" class="limb" fromto="0 0 -0.012 0 0 -0.13" size="0.016"/>
          </body>
        </body>
      </body>
      <!-- right leg -->
      <body name="r_hip_yaw_link" pos="0 -0.035 0">
        <joint name="r_hip_yaw" axis="0 0 -1"/>
        <geom name="r_hip_servo" class="servo" pos="0 0 -0.012" size="0.015 0.015 0.009"/>
        <body name="r_hip_roll_link" pos="0 0 -0.03">
          <joint name="r_hip_roll" axis="-1 0 0"/>
          <inertial pos="0 0 0" mass="0.08" diaginertia="2e-5 2e-5 2e-5"/>
          <body name="r_hip_pitch_link" pos="0 0 0">
            <joint name="r_hip_pitch" axis="0 -1 0"/>
            <geom name="r_thigh" class="limb" fromto="0 0 0 0 0 -0.11" size="0.022"/>
            <body name="r_knee_link" pos="0 0 -0.11">
              <joint name="r_knee" axis="0 -1 0"/>
              <geom name="r_shin" class="limb" fromto="0 0 0 0 0 -0.11" size="0.02"/>
              <body name="r_ank_pitch_link" pos="0 0 -0.11">
                <joint name="r_ank_pitch" axis="0 1 0"/>
                <inertial pos="0 0 0" mass="0.08" diaginertia="2e-5 2e-5 2e-5"/>
                <body name="r_ank_roll_link" pos="0 0 0">
                  <joint name="r_ank_roll" axis="1 0 0"/>
                  <geom name="r_foot" class="servo" pos="0.01 0 -0.027" size="0.055 0.03 0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <!-- left leg -->
      <body name="l_hip_yaw_link" pos="0 0.035 0">
        <joint name="l_hip_yaw" axis="0 0 -1"/>
        <geom name="l_hip_servo" class="servo" pos="0 0 -0.012" size="0.015 0.015 0.009"/>
        <body name="l_hip_roll_link" pos="0 0 -0.03">
          <joint name="l_hip_roll" axis="-1 0 0"/>
          <inertial pos="0 0 0" mass="0.08" diaginertia="2e-5 2e-5 2e-5"/>
          <body name="l_hip_pitch_link" pos="0 0 0">
            <joint name="l_hip_pitch" axis="0 1 0"/>
            <geom name="l_thigh" class="limb" fromto="0 0 0 0 0 -0.11" size="0.022"/>
            <body name="l_knee_link" pos="0 0 -0.11">
              <joint name="l_knee" axis="0 1 0"/>
              <geom name="l_shin" class="limb" fromto="0 0 0 0 0 -0.11" size="0.02"/>
              <body name="l_ank_pitch_link" pos="0 0 -0.11">
                <joint name="l_ank_pitch" axis="0 -1 0"/>
                <inertial pos="0 0 0" mass="0.08" diaginertia="2e-5 2e-5 2e-5"/>
                <body name="l_ank_roll_link" pos="0 0 0">
                  <joint name="l_ank_roll" axis="1 0 0"/>
                  <geom name="l_foot" class="servo" pos="0.01 0 -0.027" size="0.055 0.03 0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="body_link" body2="head_tilt_link"/>
    <exclude body1="r_hip_yaw_link" body2="r_hip_pitch_link"/>
    <exclude body1="l_hip_yaw_link" body2="l_hip_pitch_link"/>
    <exclude body1="r_knee_link" body2="r_ank_roll_link"/>
    <exclude body1="l_knee_link" body2="l_ank_roll_link"/>
  </contact>
</mujoco>
