<?xml version="1.0"?>
<!--
  coopid: the paper's held object, a 1 m bar of 2 kg and 0.5 kg m^2 about its centre of mass
  (Swain, Bhanja, Morris, section 5.1). Its two grasp frames are where the end-effectors hold it:
  grasp 1 at (+0.5, 0) pointing -x (held by arm 1), grasp 2 at (-0.5, 0) pointing +x (arm 2).
  The root link's origin is the object centre of mass; it is free in the plane (chosen at load time).
-->
<robot name="coopid_paper_bar">
  <link name="object">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 0.12 0.12"/></geometry>
      <material name="object"><color rgba="0.2 0.7 0.25 1"/></material>
    </visual>
  </link>
  <joint name="object_center_joint" type="fixed">
    <parent link="object"/>
    <child link="object_center"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="object_center"/>
  <joint name="object_grasp1_joint" type="fixed">
    <parent link="object"/>
    <child link="object_grasp1"/>
    <origin xyz="0.5 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="object_grasp1"/>
  <joint name="object_grasp2_joint" type="fixed">
    <parent link="object"/>
    <child link="object_grasp2"/>
    <origin xyz="-0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="object_grasp2"/>
</robot>
