<?xml version="1.0"?>
<!--
  coopid: the paper's two-arm system (base and two planar 3-link arms).
  Swain, Bhanja, Morris, section 5.1; the numbers are tabled in models/urdf/README.md and read in docs/paper.md.
  All motion is in the x-y plane; every revolute joint turns about +z.
  The base link's origin is the base centre of mass B. How the base is attached to the world
  (welded, or free in the plane) is chosen when the model is loaded, not here.
-->
<robot name="coopid_paper_two_arm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="200.0"/>
      <inertia ixx="40.0" ixy="0" ixz="0" iyy="40.0" iyz="0" izz="40.0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><box size="3.2 0.8 0.08"/></geometry>
      <material name="base"><color rgba="0.55 0.6 0.68 1"/></material>
    </visual>
  </link>
  <!-- named frame at the base centre B -->
  <joint name="base_center_joint" type="fixed">
    <parent link="base"/>
    <child link="base_center"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base_center"/>

  <!-- arm 1: mounted 1.5 m from the base centre B, at (+1.5, 0) in the base frame -->
  <joint name="arm1_mount_joint" type="fixed">
    <parent link="base"/>
    <child link="arm1_mount"/>
    <origin xyz="1.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm1_mount"/>
  <joint name="arm1_joint1" type="revolute">
    <parent link="arm1_mount"/>
    <child link="arm1_link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- effort is the actuator limit |T| <= 50 N m (paper eq. 15); position limits are not enforced -->
    <limit effort="50.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="arm1_link1">
    <inertial>
      <!-- 1 kg uniform 1 m rod: 0.33 kg m^2 about the joint axis = 0.08 + 1.0 * 0.5^2 -->
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.08"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="1.0"/></geometry>
      <material name="arm1_link"><color rgba="0.85 0.37 0.01 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="arm1_joint2" type="revolute">
    <parent link="arm1_link1"/>
    <child link="arm1_link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- effort is the actuator limit |T| <= 50 N m (paper eq. 15); position limits are not enforced -->
    <limit effort="50.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="arm1_link2">
    <inertial>
      <!-- 1 kg uniform 1 m rod: 0.33 kg m^2 about the joint axis = 0.08 + 1.0 * 0.5^2 -->
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.08"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="1.0"/></geometry>
      <material name="arm1_link"><color rgba="0.85 0.37 0.01 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="arm1_joint3" type="revolute">
    <parent link="arm1_link2"/>
    <child link="arm1_link3"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- effort is the actuator limit |T| <= 50 N m (paper eq. 15); position limits are not enforced -->
    <limit effort="50.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="arm1_link3">
    <inertial>
      <!-- 1 kg uniform 1 m rod: 0.33 kg m^2 about the joint axis = 0.08 + 1.0 * 0.5^2 -->
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.08"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="1.0"/></geometry>
      <material name="arm1_link"><color rgba="0.85 0.37 0.01 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <!-- end-effector frame of arm 1: the tip of link 3, x axis along the link -->
  <joint name="arm1_ee_joint" type="fixed">
    <parent link="arm1_link3"/>
    <child link="arm1_ee"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm1_ee">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="ee"><color rgba="0.15 0.15 0.15 1"/></material>
    </visual>
  </link>

  <!-- arm 2: mounted 1.5 m from the base centre B, at (-1.5, 0) in the base frame -->
  <joint name="arm2_mount_joint" type="fixed">
    <parent link="base"/>
    <child link="arm2_mount"/>
    <origin xyz="-1.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm2_mount"/>
  <joint name="arm2_joint1" type="revolute">
    <parent link="arm2_mount"/>
    <child link="arm2_link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- effort is the actuator limit |T| <= 50 N m (paper eq. 15); position limits are not enforced -->
    <limit effort="50.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="arm2_link1">
    <inertial>
      <!-- 1 kg uniform 1 m rod: 0.33 kg m^2 about the joint axis = 0.08 + 1.0 * 0.5^2 -->
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.08"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="1.0"/></geometry>
      <material name="arm2_link"><color rgba="0.0 0.45 0.7 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="arm2_joint2" type="revolute">
    <parent link="arm2_link1"/>
    <child link="arm2_link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- effort is the actuator limit |T| <= 50 N m (paper eq. 15); position limits are not enforced -->
    <limit effort="50.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="arm2_link2">
    <inertial>
      <!-- 1 kg uniform 1 m rod: 0.33 kg m^2 about the joint axis = 0.08 + 1.0 * 0.5^2 -->
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.08"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="1.0"/></geometry>
      <material name="arm2_link"><color rgba="0.0 0.45 0.7 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="arm2_joint3" type="revolute">
    <parent link="arm2_link2"/>
    <child link="arm2_link3"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- effort is the actuator limit |T| <= 50 N m (paper eq. 15); position limits are not enforced -->
    <limit effort="50.0" velocity="100.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <link name="arm2_link3">
    <inertial>
      <!-- 1 kg uniform 1 m rod: 0.33 kg m^2 about the joint axis = 0.08 + 1.0 * 0.5^2 -->
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.08"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="1.0"/></geometry>
      <material name="arm2_link"><color rgba="0.0 0.45 0.7 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1"/></geometry>
      <material name="joint"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <!-- end-effector frame of arm 2: the tip of link 3, x axis along the link -->
  <joint name="arm2_ee_joint" type="fixed">
    <parent link="arm2_link3"/>
    <child link="arm2_ee"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm2_ee">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="ee"><color rgba="0.15 0.15 0.15 1"/></material>
    </visual>
  </link>
</robot>
