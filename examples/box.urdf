<?xml version="1.0"?>
<!--
  coopid example: the held object, a 0.6 m box of 3 kg (0.1 kg m^2 about its centre of mass).
  Grasp frames: "box_right" at (+0.3, 0) pointing -x (held by the right arm), "box_left" at
  (-0.3, 0) pointing +x (the left arm). The root link's origin is the centre of mass.
-->
<robot name="coopid_example_box">
  <link name="box">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.6 0.15 0.1"/></geometry>
      <material name="object"><color rgba="0.2 0.7 0.25 1"/></material>
    </visual>
  </link>
  <joint name="box_center_joint" type="fixed">
    <parent link="box"/>
    <child link="box_center"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="box_center"/>
  <joint name="box_right_joint" type="fixed">
    <parent link="box"/>
    <child link="box_right"/>
    <origin xyz="0.3 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="box_right"/>
  <joint name="box_left_joint" type="fixed">
    <parent link="box"/>
    <child link="box_left"/>
    <origin xyz="-0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="box_left"/>
</robot>
