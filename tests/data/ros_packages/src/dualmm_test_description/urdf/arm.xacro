<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- One arm: yaw, two pitches, and the tool frame NAME_tool at the tip (length [m]). -->
  <xacro:macro name="arm" params="name x z length">
    <xacro:property name="half" value="${length / 2}"/>
    <joint name="${name}_joint1" type="revolute">
      <parent link="base_link"/>
      <child link="${name}_link1"/>
      <origin xyz="${x} 0 ${z}" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="-2.9" upper="2.9" effort="10" velocity="1.5"/>
    </joint>
    <link name="${name}_link1">
      <inertial>
        <mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
      </inertial>
    </link>
    <joint name="${name}_joint2" type="revolute">
      <parent link="${name}_link1"/>
      <child link="${name}_link2"/>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
      <limit lower="-1.5" upper="1.5" effort="10" velocity="1.5"/>
    </joint>
    <link name="${name}_link2">
      <inertial>
        <origin xyz="${half} 0 0"/>
        <mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
      </inertial>
    </link>
    <joint name="${name}_joint3" type="revolute">
      <parent link="${name}_link2"/>
      <child link="${name}_link3"/>
      <origin xyz="${length} 0 0" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
      <limit lower="-2.5" upper="2.5" effort="10" velocity="1.5"/>
    </joint>
    <link name="${name}_link3">
      <inertial>
        <origin xyz="${half} 0 0"/>
        <mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
      </inertial>
    </link>
    <joint name="${name}_tool_joint" type="fixed">
      <parent link="${name}_link3"/>
      <child link="${name}_tool"/>
      <origin xyz="${length} 0 0" rpy="0 0 0"/>
    </joint>
    <link name="${name}_tool"/>
  </xacro:macro>
</robot>
