<?xml version="1.0"?>
<!--
  coopid: a held object for spatial systems, a uniform box of 0.3 x 0.2 x 0.2 m (a x b x c along
  x, y, z) and 1 kg. Inertia of a uniform box about its centre of mass, in the box axes:
    Ixx = m (b^2 + c^2) / 12 = 1.0 (0.04 + 0.04) / 12 = 0.0066666667 kg m^2
    Iyy = m (a^2 + c^2) / 12 = 1.0 (0.09 + 0.04) / 12 = 0.0108333333 kg m^2
    Izz = m (a^2 + b^2) / 12 = 1.0 (0.09 + 0.04) / 12 = 0.0108333333 kg m^2
  The root link's origin is the centre of mass; it is free in space (chosen at load time).
  Grasp frames sit at the centres of the two x faces. Their z axis points INTO the box (an
  end-effector's approach axis: the Panda hand's and Baxter gripper's z) and their x axis is the
  box's -z (down when the box is upright), so a hand whose frame coincides with a grasp frame
  presses on that face with its fingers spread along the box's y (the Panda hand's and Baxter
  gripper's x axis is the one that points down in their usual pose).
    object_grasp1: (+0.15, 0, 0), z = -x_box, x = -z_box, y = -y_box  (rpy pi pi/2 0)
    object_grasp2: (-0.15, 0, 0), z = +x_box, x = -z_box, y = +y_box  (rpy 0 pi/2 0)
-->
<robot name="coopid_box">
  <link name="object">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0066666667" ixy="0" ixz="0" iyy="0.0108333333" iyz="0" izz="0.0108333333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.2 0.2"/></geometry>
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
    <origin xyz="0.15 0 0" rpy="3.141592653589793 1.5707963267948966 0"/>
  </joint>
  <link name="object_grasp1"/>
  <joint name="object_grasp2_joint" type="fixed">
    <parent link="object"/>
    <child link="object_grasp2"/>
    <origin xyz="-0.15 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="object_grasp2"/>
</robot>
