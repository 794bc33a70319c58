<?xml version="1.0"?>
<!--
  coopid example: a 60 kg base carrying two planar 3-link arms of different lengths
  ("left": 0.8 + 0.7 + 0.3 m, "right": 0.9 + 0.6 + 0.25 m). Every revolute joint turns
  about +z; the effort is the torque limit [N m]. The base link's origin is its centre.
-->
<robot name="coopid_example_two_arm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="60.0"/>
      <inertia ixx="5.0" ixy="0" ixz="0" iyy="5.0" iyz="0" izz="10.0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="1.6 0.5 0.06"/></geometry>
      <material name="base"><color rgba="0.55 0.6 0.68 1"/></material>
    </visual>
  </link>
  <joint name="base_center_joint" type="fixed">
    <parent link="base"/>
    <child link="base_center"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base_center"/>

  <!-- arm left: mounted at (-0.6, 0) in the base frame, links 0.8, 0.7, 0.3 m -->
  <joint name="left_mount_joint" type="fixed">
    <parent link="base"/>
    <child link="left_mount"/>
    <origin xyz="-0.6 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left_mount"/>
  <joint name="left_j1" type="revolute">
    <parent link="left_mount"/>
    <child link="left_link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="left_link1">
    <inertial>
      <!-- uniform rod of 1.2 kg and 0.8 m -->
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.064" iyz="0" izz="0.064"/>
    </inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.8"/></geometry>
      <material name="left_link"><color rgba="0.1 0.45 0.8 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="left_j2" type="revolute">
    <parent link="left_link1"/>
    <child link="left_link2"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="left_link2">
    <inertial>
      <!-- uniform rod of 1 kg and 0.7 m -->
      <origin xyz="0.35 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0408333" iyz="0" izz="0.0408333"/>
    </inertial>
    <visual>
      <origin xyz="0.35 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.7"/></geometry>
      <material name="left_link"><color rgba="0.1 0.45 0.8 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="left_j3" type="revolute">
    <parent link="left_link2"/>
    <child link="left_link3"/>
    <origin xyz="0.7 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="left_link3">
    <inertial>
      <!-- uniform rod of 0.4 kg and 0.3 m -->
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.3"/></geometry>
      <material name="left_link"><color rgba="0.1 0.45 0.8 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="left_ee_joint" type="fixed">
    <parent link="left_link3"/>
    <child link="left_ee"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left_ee"/>

  <!-- arm right: mounted at (0.6, 0) in the base frame, links 0.9, 0.6, 0.25 m -->
  <joint name="right_mount_joint" type="fixed">
    <parent link="base"/>
    <child link="right_mount"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_mount"/>
  <joint name="right_j1" type="revolute">
    <parent link="right_mount"/>
    <child link="right_link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="right_link1">
    <inertial>
      <!-- uniform rod of 1.3 kg and 0.9 m -->
      <origin xyz="0.45 0 0" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.08775" iyz="0" izz="0.08775"/>
    </inertial>
    <visual>
      <origin xyz="0.45 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.9"/></geometry>
      <material name="right_link"><color rgba="0.85 0.37 0.01 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="right_j2" type="revolute">
    <parent link="right_link1"/>
    <child link="right_link2"/>
    <origin xyz="0.9 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="right_link2">
    <inertial>
      <!-- uniform rod of 0.9 kg and 0.6 m -->
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.027" iyz="0" izz="0.027"/>
    </inertial>
    <visual>
      <origin xyz="0.3 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.6"/></geometry>
      <material name="right_link"><color rgba="0.85 0.37 0.01 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="right_j3" type="revolute">
    <parent link="right_link2"/>
    <child link="right_link3"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="right_link3">
    <inertial>
      <!-- uniform rod of 0.35 kg and 0.25 m -->
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.00182292" iyz="0" izz="0.00182292"/>
    </inertial>
    <visual>
      <origin xyz="0.125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.25"/></geometry>
      <material name="right_link"><color rgba="0.85 0.37 0.01 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="right_ee_joint" type="fixed">
    <parent link="right_link3"/>
    <child link="right_ee"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_ee"/>
</robot>
