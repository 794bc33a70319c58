<?xml version="1.0"?>
<!--
  coopid: the base of the "panda-pair" system, a uniform plate of 1.2 x 0.4 x 0.1 m (a x b x c
  along x, y, z) and 40 kg, on which two Franka Panda arms (example-robot-data) are mounted
  facing each other; the mounts are data of the preset (coopid.robots.presets), not of this file.
  Inertia of a uniform box about its centre of mass:
    Ixx = m (b^2 + c^2) / 12 = 40 (0.16 + 0.01) / 12 = 0.5666666667 kg m^2
    Iyy = m (a^2 + c^2) / 12 = 40 (1.44 + 0.01) / 12 = 4.8333333333 kg m^2
    Izz = m (a^2 + b^2) / 12 = 40 (1.44 + 0.16) / 12 = 5.3333333333 kg m^2
  The root link's origin is the base centre of mass; the top face is at z = +0.05 m.
  How the base is attached to the world (welded, or free in space) is chosen at load time.
-->
<robot name="coopid_panda_pair_base">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="40.0"/>
      <inertia ixx="0.5666666667" ixy="0" ixz="0" iyy="4.8333333333" iyz="0" izz="5.3333333333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.2 0.4 0.1"/></geometry>
      <material name="base"><color rgba="0.55 0.6 0.68 1"/></material>
    </visual>
  </link>
  <!-- named frame at the base centre (the base pose is this frame's pose) -->
  <joint name="base_center_joint" type="fixed">
    <parent link="base"/>
    <child link="base_center"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base_center"/>
</robot>
