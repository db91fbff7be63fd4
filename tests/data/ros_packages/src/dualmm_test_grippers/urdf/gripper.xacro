<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- A rigid finger on the tool of ARM (visual only: it does not move). -->
  <xacro:macro name="gripper" params="arm">
    <joint name="${arm}_finger_joint" type="fixed">
      <parent link="${arm}_tool"/>
      <child link="${arm}_finger"/>
      <origin xyz="0 0 0" rpy="0 ${pi / 2} 0"/>
    </joint>
    <link name="${arm}_finger">
      <visual>
        <geometry><mesh filename="package://dualmm_test_grippers/meshes/finger.obj"/></geometry>
      </visual>
    </link>
  </xacro:macro>
</robot>
