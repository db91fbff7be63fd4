<?xml version="1.0"?>
<!-- A dual-arm mobile manipulator for dualmm's tests: two 3-joint arms on a box platform. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="xacro_dual_arm">
  <xacro:arg name="arm_length" default="0.3"/>
  <xacro:arg name="mount_height" default="0.2"/>
  <xacro:arg name="with_grippers" default="true"/>

  <xacro:property name="arm_length" value="$(arg arm_length)"/>
  <xacro:property name="mount_x" value="0.15"/>

  <xacro:include filename="$(find dualmm_test_description)/urdf/arm.xacro"/>
  <xacro:include filename="$(find dualmm_test_grippers)/urdf/gripper.xacro"/>

  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <visual>
      <geometry><mesh filename="package://dualmm_test_description/meshes/base.stl" scale="0.5 0.4 0.1"/></geometry>
    </visual>
    <inertial>
      <mass value="20"/>
      <inertia ixx="0.3" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.6"/>
    </inertial>
  </link>

  <xacro:arm name="arm1" x="${mount_x}" z="$(arg mount_height)" length="${arm_length}"/>
  <xacro:arm name="arm2" x="${-mount_x}" z="$(arg mount_height)" length="${arm_length}"/>

  <xacro:if value="$(arg with_grippers)">
    <xacro:gripper arm="arm1"/>
    <xacro:gripper arm="arm2"/>
  </xacro:if>
</robot>
