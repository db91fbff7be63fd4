<?xml version="1.0"?>
<!--
  KUKA youBot with two 5-DOF arms (the real youBot arm, wrist roll included) on its omnidirectional
  (mecanum) platform: 13 DOF. The same root joint "base_planar" and tool frames "arm1_tool",
  "arm2_tool" as youbot_dual.urdf (DESIGN.md section 1b).

  Source of every figure: the public ROS package youbot_description (a2s-institute/youbot_description
  on GitHub), files
    [arm]    urdf/youbot_arm/arm.urdf.xacro       joint origins, axes, efforts
    [lim]    urdf/youbot_arm/limits.urdf.xacro    joint ranges, arm link masses ("Alu data sheet")
    [dual]   robots/youbot_dual_arm.urdf.xacro    arm mounts (+-0.123, 0, 0.046), arm 2 yawed 180 deg
    [base]   urdf/youbot_base/base.urdf.xacro     platform box, wheel radius and positions, masses
    [grip]   urdf/youbot_gripper/gripper.urdf.xacro  palm and finger masses
  and the youBot DH tables for the tool point (d5 = 0.2175 m from the joint-4 axis to the gripper
  tip, the 4-DOF model's l4).

  Geometry (dualmm link frames: x along the link, z up when the arm is stretched horizontally):
    * base_link at the floor; platform box 0.570 x 0.360 x 0.100 m centred 0.0815 m up [base]
      (the real base_link sits on the wheel axes: wheel radius 0.0475 + caster offset 0.034).
    * joint 1 (yaw) of arm i at (+-0.147, 0, 0.1275): mount 0.123 [dual] + joint-1 offset 0.024
      [arm]; height 0.0815 + 0.046 [dual]. Arm 2 is yawed 180 deg (rpy 0 0 pi; the xacro writes
      3.1415): at q1 = 0 arm 1 points forward (+x), arm 2 backward (-x).
    * joint 2 at (0.033, 0, 0.115) from joint 1: the 0.033 m offset of the joint-2 axis from the
      yaw axis along the arm's heading, and 0.096 + 0.019 m up [arm].
    * joint 3 at 0.155 m, joint 4 at 0.135 m along the link [arm].
    * joint 5 (wrist roll) at (0.130, 0, 0.002) from joint 4: 0.130 m along the link and the
      real URDF's -0.002 m along its link-4 x axis, which is dualmm's -z (so +0.002 along z) [arm].
    * arm_i_tool 0.0875 m beyond joint 5 (0.130 + 0.0875 = 0.2175 from joint 4, DH d5); the tool
      frame's x axis points out of the gripper, y along the finger opening, z = x cross y.
  Joint convention and the conversion from the real robot's joint angles theta_j [arm, lim]:
    q_j = c_j - theta_j,  c = (170, 155, -146, 102.5, 167.5) deg;
    dualmm axes: q1 about +z (yaw), q2..q4 about -y (pitch, positive raises the arm), q5 about +x
    (roll about the outward link axis); the real axes are -z, +y, +y, +y, -z with the origins' rpy
    offsets (170, -65, 146, -102.5, 167.5 deg). q = 0 is the arm stretched horizontally along its
    heading with the fingers opening sideways; the real "candle" theta = (169, 65, -146, 102.5,
    167.5) deg is q = (1, 90, 0, 0, 0) deg.
    Ranges: theta in [0, 338], [0, 155], [-297, 0], [0, 205], [0, 335] deg [lim], so
    q1 in [-168, 170], q2 in [0, 155], q3 in [-146, 151], q4 in [-102.5, 102.5], q5 in [-167.5, 167.5] deg.
    Effort limits 9.5, 9.5, 6, 2, 1 N m [arm]; speed limits pi/2 rad/s [arm].
  Inertias: the published masses [lim, grip, base]: link 1..5 = 1.390, 1.318, 0.821, 0.769, 0.687 kg,
    gripper palm 0.1 + fingers 2 x 0.01 kg on link 5; platform box 22.0 kg and wheels 4 x 1.4 kg
    [base], each arm's fixed link 0 (0.961 kg [lim]) on the mounting plates. Each link's inertia is
    that of its collision primitives filled with uniform density (the base: each primitive with the
    mass above), about the composite centre of mass (tests/test_inertias.py recomputes it).
    The published per-link CAD tensors [lim] belong to the real (mesh) link shapes, not these.
  Visual and collision shapes are primitives (boxes, cylinders, spheres).
-->
<robot name="youbot_dual_5dof">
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

  <!-- Platform: box, four mecanum wheels (radius 0.0475 m at (+-0.228, +-0.158) m), the two arm
       mounting plates (each arm's link 0). -->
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
      <origin xyz="0.147 0 0.1365" rpy="0 0 0"/>
      <geometry><box size="0.12 0.12 0.01"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0.147 0 0.1365" rpy="0 0 0"/>
      <geometry><box size="0.12 0.12 0.01"/></geometry>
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

  <!-- Arm 1 (front, +a, pointing forward at q1 = 0) -->
  <joint name="arm1_joint1" type="revolute">
    <parent link="base_link"/>
    <child link="arm1_link1"/>
    <origin xyz="0.147 0 0.1275" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.932153143" upper="2.967059728" velocity="1.570796327" effort="9.5"/>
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
    <origin xyz="0.033 0 0.115" rpy="0 0 0"/>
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
      <origin xyz="0.0442136736 0 0" rpy="0 0 0"/>
      <mass value="0.769"/>
      <inertia ixx="0.000312170035" ixy="0" ixz="0" iyy="0.00165306114" iyz="0" izz="0.00165306114"/>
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
  </link>

  <joint name="arm1_joint5" type="revolute">
    <parent link="arm1_link4"/>
    <child link="arm1_link5"/>
    <origin xyz="0.13 0 0.002" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.923426497" upper="2.923426497" velocity="1.570796327" effort="1"/>
  </joint>
  <link name="arm1_link5">
    <inertial>
      <origin xyz="0.0273994178 0 0" rpy="0 0 0"/>
      <mass value="0.807"/>
      <inertia ixx="0.000429360055" ixy="0" ixz="0" iyy="0.000406496418" iyz="0" izz="0.000606171607"/>
    </inertial>
    <visual>
      <origin xyz="0.01 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.028" length="0.02"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0.01 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.028" length="0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.08 0.04"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.08 0.04"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.06375 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0475 0.01 0.02"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.06375 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0475 0.01 0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.06375 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0475 0.01 0.02"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.06375 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0475 0.01 0.02"/></geometry>
    </collision>
  </link>

  <joint name="arm1_tool_joint" type="fixed">
    <parent link="arm1_link5"/>
    <child link="arm1_tool"/>
    <origin xyz="0.0875 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm1_tool"/>

  <!-- Arm 2 (rear, -a, yawed 180 degrees: pointing backward at q1 = 0) -->
  <joint name="arm2_joint1" type="revolute">
    <parent link="base_link"/>
    <child link="arm2_link1"/>
    <origin xyz="-0.147 0 0.1275" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.932153143" upper="2.967059728" velocity="1.570796327" effort="9.5"/>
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
    <origin xyz="0.033 0 0.115" rpy="0 0 0"/>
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
      <origin xyz="0.0442136736 0 0" rpy="0 0 0"/>
      <mass value="0.769"/>
      <inertia ixx="0.000312170035" ixy="0" ixz="0" iyy="0.00165306114" iyz="0" izz="0.00165306114"/>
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
  </link>

  <joint name="arm2_joint5" type="revolute">
    <parent link="arm2_link4"/>
    <child link="arm2_link5"/>
    <origin xyz="0.13 0 0.002" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.923426497" upper="2.923426497" velocity="1.570796327" effort="1"/>
  </joint>
  <link name="arm2_link5">
    <inertial>
      <origin xyz="0.0273994178 0 0" rpy="0 0 0"/>
      <mass value="0.807"/>
      <inertia ixx="0.000429360055" ixy="0" ixz="0" iyy="0.000406496418" iyz="0" izz="0.000606171607"/>
    </inertial>
    <visual>
      <origin xyz="0.01 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.028" length="0.02"/></geometry>
      <material name="joint_grey"/>
    </visual>
    <collision>
      <origin xyz="0.01 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.028" length="0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.08 0.04"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.08 0.04"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.06375 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0475 0.01 0.02"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.06375 0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0475 0.01 0.02"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.06375 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0475 0.01 0.02"/></geometry>
      <material name="gripper_black"/>
    </visual>
    <collision>
      <origin xyz="0.06375 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.0475 0.01 0.02"/></geometry>
    </collision>
  </link>

  <joint name="arm2_tool_joint" type="fixed">
    <parent link="arm2_link5"/>
    <child link="arm2_tool"/>
    <origin xyz="0.0875 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm2_tool"/>

</robot>
