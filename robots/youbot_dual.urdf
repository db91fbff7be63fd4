<?xml version="1.0"?>
<!--
  KUKA youBot with two 4-DOF arms on its omnidirectional (mecanum) platform: 11 DOF.
  The system of "Numerical Methods for Cooperative Control of Double Mobile Manipulators",
  eq. (1), with the conventions of DESIGN.md section 1:
    * root joint "base_planar" (type planar): the platform pose x, y, psi on the floor;
      Pinocchio maps it to SE(2), velocity [u_l, u_m, omega] in the platform frame (eq. (5)).
    * arm i yaw axis at (+a, 0, h_alt) for arm 1 (front) and (-a, 0, h_alt) for arm 2 (rear),
      no yaw offset; q1 yaw about z, q2..q4 pitches (axis -y: positive raises the arm);
      q = 0 is the arm stretched horizontally along the platform's x axis.
    * a = 0.147 m (dual-arm mount 0.123 + joint-1 offset 0.024), h_alt = 0.1275 m,
      l1..l4 = 0.115, 0.155, 0.135, 0.2175 m (l4 to the tool tip, frame armi_tool).
    * the real youBot's 0.033 m offset between the joint-1 and joint-2 axes is dropped, as in
      the paper's model: it would move the tool 3.3 cm along the arm's heading.
  Figures from the public youbot_description URDF and the youBot DH tables.
  Inertias and efforts from youbot_description (a2s-institute/youbot_description on GitHub;
  urdf/youbot_arm/limits.urdf.xacro, arm.urdf.xacro, urdf/youbot_base/base.urdf.xacro,
  urdf/youbot_gripper/gripper.urdf.xacro): link 1..3 = 1.390, 1.318, 0.821 kg; link 4 carries the
  real links 4 and 5 and the gripper, 0.769 + 0.687 + 0.1 + 2 x 0.01 = 1.576 kg; platform box
  22.0 kg, wheels 4 x 1.4 kg, each arm's fixed link 0 (0.961 kg) on the mounting plates. Each
  link's inertia is that of its collision primitives filled with uniform density (the base: each
  primitive with the mass above) about the composite centre of mass (tests/test_inertias.py
  recomputes it). Effort limits 9.5, 9.5, 6, 2 N m (joints 1..4).
  This file is the single source of truth: dualmm.AnalyticModel reads a, h_alt, l1..l4 from it.
-->
<robot name="youbot_dual">
  <material name="youbot_orange"><color rgba="1.0 0.45 0.0 1.0"/></material>
  <material name="platform_grey"><color rgba="0.25 0.25 0.27 1.0"/></material>
  <material name="wheel_black"><color rgba="0.06 0.06 0.06 1.0"/></material>
  <material name="joint_grey"><color rgba="0.65 0.65 0.68 1.0"/></material>
  <material name="gripper_black"><color rgba="0.12 0.12 0.12 1.0"/></material>

  <link name="world"/>

  <joint name="base_planar" type="planar">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <!-- Platform: box 0.570 x 0.360 x 0.100 m, centre 0.0815 m above the floor; mecanum wheels of
       radius 0.0475 m at (+-0.228, +-0.158) m; the two arm mounting plates. -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.0786312919" rpy="0 0 0"/>
      <mass value="29.522"/>
      <inertia ixx="0.414424266" ixy="0" ixz="0" iyy="0.967310847" iyz="0" izz="1.31462951"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0815" rpy="0 0 0"/>
      <geometry><box size="0.57 0.36 0.1"/></geometry>
      <material name="platform_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0815" rpy="0 0 0"/>
      <geometry><box size="0.57 0.36 0.1"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.228 0.158 0.0475" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0.228 0.158 0.0475" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.228 -0.158 0.0475" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0.228 -0.158 0.0475" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.147 0 0.1365" rpy="0 0 0"/>
      <geometry><box size="0.12 0.12 0.01"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0.147 0 0.1365" rpy="0 0 0"/>
      <geometry><box size="0.12 0.12 0.01"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.228 0.158 0.0475" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="-0.228 0.158 0.0475" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.228 -0.158 0.0475" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="-0.228 -0.158 0.0475" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.0475" length="0.05"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.147 0 0.1365" rpy="0 0 0"/>
      <geometry><box size="0.12 0.12 0.01"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.147 0 0.1365" rpy="0 0 0"/>
      <geometry><box size="0.12 0.12 0.01"/></geometry>
    </collision>
  </link>

  <!-- Arm 1 (front, +a) -->
  <joint name="arm1_joint1" type="revolute">
    <parent link="base_link"/>
    <child link="arm1_link1"/>
    <origin xyz="0.147 0 0.1275" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.949606436" upper="2.949606436" velocity="1.570796327" effort="9.5"/>
  </joint>
  <link name="arm1_link1">
    <inertial>
      <origin xyz="0 0 0.0575" rpy="0 0 0"/>
      <mass value="1.39"/>
      <inertia ixx="0.00223558333" ixy="0" ixz="0" iyy="0.00223558333" iyz="0" izz="0.001407375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0575" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.115"/></geometry>
      <material name="youbot_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0575" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.115"/></geometry>
    </collision>
  </link>

  <joint name="arm1_joint2" type="revolute">
    <parent link="arm1_link1"/>
    <child link="arm1_link2"/>
    <origin xyz="0 0 0.115" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.705260341" velocity="1.570796327" effort="9.5"/>
  </joint>
  <link name="arm1_link2">
    <inertial>
      <origin xyz="0.0472591329 0 0" rpy="0 0 0"/>
      <mass value="1.318"/>
      <inertia ixx="0.000908847244" ixy="0" ixz="0" iyy="0.00415543485" iyz="0" izz="0.00415543485"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.0775 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.155"/></geometry>
      <material name="youbot_orange"/>
    </visual>
    <collision>
      <origin xyz="0.0775 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.155"/></geometry>
    </collision>
  </link>

  <joint name="arm1_joint3" type="revolute">
    <parent link="arm1_link2"/>
    <child link="arm1_link3"/>
    <origin xyz="0.155 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.548180708" upper="2.635447171" velocity="1.570796327" effort="6"/>
  </joint>
  <link name="arm1_link3">
    <inertial>
      <origin xyz="0.0421305746 0 0" rpy="0 0 0"/>
      <mass value="0.821"/>
      <inertia ixx="0.000408823198" ixy="0" ixz="0" iyy="0.00194929107" iyz="0" izz="0.00194929107"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.038"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.038"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.0675 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.135"/></geometry>
      <material name="youbot_orange"/>
    </visual>
    <collision>
      <origin xyz="0.0675 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.135"/></geometry>
    </collision>
  </link>

  <joint name="arm1_joint4" type="revolute">
    <parent link="arm1_link3"/>
    <child link="arm1_link4"/>
    <origin xyz="0.135 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.788962483" upper="1.788962483" velocity="1.570796327" effort="2"/>
  </joint>
  <link name="arm1_link4">
    <inertial>
      <origin xyz="0.0618340911 0 0" rpy="0 0 0"/>
      <mass value="1.576"/>
      <inertia ixx="0.000689288058" ixy="0" ixz="0" iyy="0.00553329042" iyz="0" izz="0.00563352226"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.033"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.033"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.065 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.028" length="0.13"/></geometry>
      <material name="youbot_orange"/>
    </visual>
    <collision>
      <origin xyz="0.065 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.028" length="0.13"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.14 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.08 0.04"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.14 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.08 0.04"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.18375 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0675 0.01 0.02"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.18375 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0675 0.01 0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.18375 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0675 0.01 0.02"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.18375 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0675 0.01 0.02"/></geometry>
    </collision>
  </link>

  <joint name="arm1_tool_joint" type="fixed">
    <parent link="arm1_link4"/>
    <child link="arm1_tool"/>
    <origin xyz="0.2175 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm1_tool"/>

  <!-- Arm 2 (rear, -a) -->
  <joint name="arm2_joint1" type="revolute">
    <parent link="base_link"/>
    <child link="arm2_link1"/>
    <origin xyz="-0.147 0 0.1275" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.949606436" upper="2.949606436" velocity="1.570796327" effort="9.5"/>
  </joint>
  <link name="arm2_link1">
    <inertial>
      <origin xyz="0 0 0.0575" rpy="0 0 0"/>
      <mass value="1.39"/>
      <inertia ixx="0.00223558333" ixy="0" ixz="0" iyy="0.00223558333" iyz="0" izz="0.001407375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0575" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.115"/></geometry>
      <material name="youbot_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0575" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.115"/></geometry>
    </collision>
  </link>

  <joint name="arm2_joint2" type="revolute">
    <parent link="arm2_link1"/>
    <child link="arm2_link2"/>
    <origin xyz="0 0 0.115" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.705260341" velocity="1.570796327" effort="9.5"/>
  </joint>
  <link name="arm2_link2">
    <inertial>
      <origin xyz="0.0472591329 0 0" rpy="0 0 0"/>
      <mass value="1.318"/>
      <inertia ixx="0.000908847244" ixy="0" ixz="0" iyy="0.00415543485" iyz="0" izz="0.00415543485"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.0775 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.155"/></geometry>
      <material name="youbot_orange"/>
    </visual>
    <collision>
      <origin xyz="0.0775 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.155"/></geometry>
    </collision>
  </link>

  <joint name="arm2_joint3" type="revolute">
    <parent link="arm2_link2"/>
    <child link="arm2_link3"/>
    <origin xyz="0.155 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.548180708" upper="2.635447171" velocity="1.570796327" effort="6"/>
  </joint>
  <link name="arm2_link3">
    <inertial>
      <origin xyz="0.0421305746 0 0" rpy="0 0 0"/>
      <mass value="0.821"/>
      <inertia ixx="0.000408823198" ixy="0" ixz="0" iyy="0.00194929107" iyz="0" izz="0.00194929107"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.038"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.038"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.0675 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.135"/></geometry>
      <material name="youbot_orange"/>
    </visual>
    <collision>
      <origin xyz="0.0675 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.135"/></geometry>
    </collision>
  </link>

  <joint name="arm2_joint4" type="revolute">
    <parent link="arm2_link3"/>
    <child link="arm2_link4"/>
    <origin xyz="0.135 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.788962483" upper="1.788962483" velocity="1.570796327" effort="2"/>
  </joint>
  <link name="arm2_link4">
    <inertial>
      <origin xyz="0.0618340911 0 0" rpy="0 0 0"/>
      <mass value="1.576"/>
      <inertia ixx="0.000689288058" ixy="0" ixz="0" iyy="0.00553329042" iyz="0" izz="0.00563352226"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.033"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.033"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.065 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.028" length="0.13"/></geometry>
      <material name="youbot_orange"/>
    </visual>
    <collision>
      <origin xyz="0.065 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.028" length="0.13"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.14 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.08 0.04"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.14 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.08 0.04"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.18375 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0675 0.01 0.02"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.18375 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0675 0.01 0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.18375 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0675 0.01 0.02"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.18375 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0675 0.01 0.02"/></geometry>
    </collision>
  </link>

  <joint name="arm2_tool_joint" type="fixed">
    <parent link="arm2_link4"/>
    <child link="arm2_tool"/>
    <origin xyz="0.2175 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm2_tool"/>

</robot>
