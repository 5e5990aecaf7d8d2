<!--
  The ROBOTIS OP3 (20 x XM430-W350) in primitive geometry, for checking and resolving the
  self-contacts of retargeted servo poses (topoik_robot.servo). The model IS the robot:
  joint names, axes, zero pose and ranges are the OP3's, so a joint angle here is the
  angle the servo is sent (ticks = 2048 + angle * 4096 / 2 pi, before the map's offset).

  Sources (ROBOTIS-GIT):
  * body offsets and joint axes: ROBOTIS-OP3-Common op3_description/urdf/
    robotis_op3.structure.{head,rarm,larm,rleg,lleg}.xacro (e.g. r_el at 0 -0.0904 -0.0001
    from r_sho_roll_link: at r_sho_roll = 0 the arm sticks straight out sideways);
  * joint ranges: ROBOTIS-OP3 op3_kinematics_dynamics/src/op3_kinematics_dynamics.cpp
    (joint_limit_min_/max_; the URDF's +-0.9 pi are placeholders): shoulder pitch, elbow,
    head +-0.5 pi; r_sho_roll [-0.5 pi, 0.3 pi] (l_ mirrored) with -0.5 pi the arm hanging;
    hip yaw +-0.45 pi, hip roll +-0.3 pi, hip pitch +-0.4 pi; r_knee [-0.7 pi, 0.1 pi]
    (l_ mirrored, flexion is r_knee < 0); ankle pitch and roll +-0.45 pi;
  * hand end 0.15 m along the forearm and sole 0.0305 m under the ankle roll axis:
    the same file's r_arm_end / r_leg_end links.

  Z up, facing +x, +y is the robot's left. At qpos0 (all joint angles 0) the arms stick
  out sideways, the legs are straight and the soles are at z = 0. Geometry is coarse
  (capsules and boxes around the links), sized so that only parts that really touch on
  the robot touch here. MuJoCo filters parent-child pairs; the one exclusion below is the
  hip: the hip-pitch servo sits inside the hip-roll bracket right under the hip-yaw servo.
-->
<mujoco model="servo_humanoid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <default>
    <joint type="hinge" damping="0.1" armature="0.005"/>
    <geom contype="1" conaffinity="1" condim="3" density="600" rgba="0.3 0.3 0.32 1"/>
    <default class="servo">
      <geom type="box" rgba="0.15 0.15 0.15 1"/>
    </default>
    <default class="limb">
      <geom type="capsule" rgba="0.85 0.85 0.88 1"/>
    </default>
  </default>
  <worldbody>
    <!-- hips at 0.0285 + 0.11015 + 0.110 + 0.0305 m: the soles touch z = 0 -->
    <body name="body_link" pos="0 0 0.27915">
      <freejoint name="root"/>
      <geom name="torso" type="box" pos="-0.005 0 0.0675" size="0.05 0.05 0.0625"/>
      <!-- head: head_pan at -0.001 0 0.1365, head_tilt at 0.01 0.019 0.0285 -->
      <body name="head_pan_link" pos="-0.001 0 0.1365">
        <joint name="head_pan" axis="0 0 1" range="-1.570796 1.570796"/>
        <geom name="neck" class="servo" pos="0 0 0.012" size="0.012 0.014 0.012"/>
        <body name="head_tilt_link" pos="0.01 0.019 0.0285">
          <joint name="head_tilt" axis="0 -1 0" range="-1.570796 1.570796"/>
          <geom name="head" type="sphere" pos="0 -0.019 0.045" size="0.045"
                rgba="0.85 0.85 0.88 1"/>
        </body>
      </body>
      <!-- right arm: r_sho_pitch at -0.001 -0.06 0.111, r_sho_roll at 0.019 -0.0285 -0.010 -->
      <body name="r_sho_pitch_link" pos="-0.001 -0.06 0.111">
        <joint name="r_sho_pitch" axis="0 -1 0" range="-1.570796 1.570796"/>
        <geom name="r_shoulder" class="servo" pos="0.01 -0.014 -0.005" size="0.017 0.012 0.017"/>
        <body name="r_sho_roll_link" pos="0.019 -0.0285 -0.010">
          <joint name="r_sho_roll" axis="-1 0 0" range="-1.570796 0.942478"/>
          <geom name="r_upper_arm" class="limb" fromto="0 -0.012 0 0 -0.078 0" size="0.018"/>
          <body name="r_el_link" pos="0 -0.0904 -0.0001">
            <joint name="r_el" axis="1 0 0" range="-1.570796 1.570796"/>
            <geom name="r_forearm" class="limb" fromto="0 -0.014 0 0 -0.134 0" size="0.016"/>
          </body>
        </body>
      </body>
      <!-- left arm: mirrored -->
      <body name="l_sho_pitch_link" pos="-0.001 0.06 0.111">
        <joint name="l_sho_pitch" axis="0 1 0" range="-1.570796 1.570796"/>
        <geom name="l_shoulder" class="servo" pos="0.01 0.014 -0.005" size="0.017 0.012 0.017"/>
        <body name="l_sho_roll_link" pos="0.019 0.0285 -0.010">
          <joint name="l_sho_roll" axis="-1 0 0" range="-0.942478 1.570796"/>
          <geom name="l_upper_arm" class="limb" fromto="0 0.012 0 0 0.078 0" size="0.018"/>
          <body name="l_el_link" pos="0 0.0904 -0.0001">
            <joint name="l_el" axis="1 0 0" range="-1.570796 1.570796"/>
            <geom name="l_forearm" class="limb" fromto="0 0.014 0 0 0.134 0" size="0.016"/>
          </body>
        </body>
      </body>
      <!-- right leg: hip_yaw 0 -0.035 0, hip_roll -0.024 0 -0.0285, hip_pitch 0.0241 -0.019 0,
           knee 0 0 -0.11015, ank_pitch 0 0 -0.110, ank_roll -0.0241 0.019 0, sole 0.024 0 -0.0305 -->
      <body name="r_hip_yaw_link" pos="0 -0.035 0">
        <joint name="r_hip_yaw" axis="0 0 -1" range="-1.413717 1.413717"/>
        <geom name="r_hip_servo" class="servo" pos="0 0 -0.012" size="0.015 0.015 0.009"/>
        <body name="r_hip_roll_link" pos="-0.024 0 -0.0285">
          <joint name="r_hip_roll" axis="-1 0 0" range="-0.942478 0.942478"/>
          <inertial pos="0 0 0" mass="0.08" diaginertia="2e-5 2e-5 2e-5"/>
          <body name="r_hip_pitch_link" pos="0.0241 -0.019 0">
            <joint name="r_hip_pitch" axis="0 -1 0" range="-1.256637 1.256637"/>
            <geom name="r_thigh" class="limb" fromto="0 0 -0.01 0 0 -0.1" size="0.022"/>
            <body name="r_knee_link" pos="0 0 -0.11015">
              <joint name="r_knee" axis="0 -1 0" range="-2.199115 0.314159"/>
              <geom name="r_shin" class="limb" fromto="0 0 -0.005 0 0 -0.088" size="0.02"/>
              <body name="r_ank_pitch_link" pos="0 0 -0.110">
                <joint name="r_ank_pitch" axis="0 1 0" range="-1.413717 1.413717"/>
                <inertial pos="0 0 0" mass="0.08" diaginertia="2e-5 2e-5 2e-5"/>
                <body name="r_ank_roll_link" pos="-0.0241 0.019 0">
                  <joint name="r_ank_roll" axis="1 0 0" range="-1.413717 1.413717"/>
                  <geom name="r_foot" class="servo" pos="0.03 0 -0.0245" size="0.06 0.03 0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <!-- left leg: mirrored -->
      <body name="l_hip_yaw_link" pos="0 0.035 0">
        <joint name="l_hip_yaw" axis="0 0 -1" range="-1.413717 1.413717"/>
        <geom name="l_hip_servo" class="servo" pos="0 0 -0.012" size="0.015 0.015 0.009"/>
        <body name="l_hip_roll_link" pos="-0.024 0 -0.0285">
          <joint name="l_hip_roll" axis="-1 0 0" range="-0.942478 0.942478"/>
          <inertial pos="0 0 0" mass="0.08" diaginertia="2e-5 2e-5 2e-5"/>
          <body name="l_hip_pitch_link" pos="0.0241 0.019 0">
            <joint name="l_hip_pitch" axis="0 1 0" range="-1.256637 1.256637"/>
            <geom name="l_thigh" class="limb" fromto="0 0 -0.01 0 0 -0.1" size="0.022"/>
            <body name="l_knee_link" pos="0 0 -0.11015">
              <joint name="l_knee" axis="0 1 0" range="-0.314159 2.199115"/>
              <geom name="l_shin" class="limb" fromto="0 0 -0.005 0 0 -0.088" size="0.02"/>
              <body name="l_ank_pitch_link" pos="0 0 -0.110">
                <joint name="l_ank_pitch" axis="0 -1 0" range="-1.413717 1.413717"/>
                <inertial pos="0 0 0" mass="0.08" diaginertia="2e-5 2e-5 2e-5"/>
                <body name="l_ank_roll_link" pos="-0.0241 -0.019 0">
                  <joint name="l_ank_roll" axis="1 0 0" range="-1.413717 1.413717"/>
                  <geom name="l_foot" class="servo" pos="0.03 0 -0.0245" size="0.06 0.03 0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="r_hip_yaw_link" body2="r_hip_pitch_link"/>
    <exclude body1="l_hip_yaw_link" body2="l_hip_pitch_link"/>
  </contact>
</mujoco>
