<?xml version="1.0"?>
<!-- robot.urdf.xacro of dualmm_test_description expanded by hand, with arm_length:=0.35 and the
     other arguments at their defaults (mount_height 0.2, with_grippers true). tests/test_xacro.py
     compares it, parsed, with what dualmm's xacro expansion gives. -->
<robot name="xacro_dual_arm">
  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/><child link="base_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <visual><geometry><mesh filename="package://dualmm_test_description/meshes/base.stl" scale="0.5 0.4 0.1"/></geometry></visual>
    <inertial><mass value="20"/><inertia ixx="0.3" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.6"/></inertial>
  </link>

  <joint name="arm1_joint1" type="revolute">
    <parent link="base_link"/><child link="arm1_link1"/>
    <origin xyz="0.15 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="1.5"/>
  </joint>
  <link name="arm1_link1">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="arm1_joint2" type="revolute">
    <parent link="arm1_link1"/><child link="arm1_link2"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="1.5"/>
  </joint>
  <link name="arm1_link2">
    <inertial><origin xyz="0.175 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="arm1_joint3" type="revolute">
    <parent link="arm1_link2"/><child link="arm1_link3"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="1.5"/>
  </joint>
  <link name="arm1_link3">
    <inertial><origin xyz="0.175 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="arm1_tool_joint" type="fixed">
    <parent link="arm1_link3"/><child link="arm1_tool"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm1_tool"/>

  <joint name="arm2_joint1" type="revolute">
    <parent link="base_link"/><child link="arm2_link1"/>
    <origin xyz="-0.15 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="1.5"/>
  </joint>
  <link name="arm2_link1">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="arm2_joint2" type="revolute">
    <parent link="arm2_link1"/><child link="arm2_link2"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="1.5"/>
  </joint>
  <link name="arm2_link2">
    <inertial><origin xyz="0.175 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="arm2_joint3" type="revolute">
    <parent link="arm2_link2"/><child link="arm2_link3"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="1.5"/>
  </joint>
  <link name="arm2_link3">
    <inertial><origin xyz="0.175 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="arm2_tool_joint" type="fixed">
    <parent link="arm2_link3"/><child link="arm2_tool"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm2_tool"/>

  <joint name="arm1_finger_joint" type="fixed">
    <parent link="arm1_tool"/><child link="arm1_finger"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="arm1_finger">
    <visual><geometry><mesh filename="package://dualmm_test_grippers/meshes/finger.obj"/></geometry></visual>
  </link>
  <joint name="arm2_finger_joint" type="fixed">
    <parent link="arm2_tool"/><child link="arm2_finger"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="arm2_finger">
    <visual><geometry><mesh filename="package://dualmm_test_grippers/meshes/finger.obj"/></geometry></visual>
  </link>
</robot>
