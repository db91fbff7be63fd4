<?xml version="1.0" ?>
<!-- expanded from robots/youbot_dual_arm.urdf.xacro (youbot_description) -->
<robot name="youbot">
  <link name="base_footprint">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="base_footprint_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_footprint"/>
    <child link="base_link"/>
  </joint>
  <link name="base_link">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_base/base.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_base/base_convex.dae"/></geometry></collision>
  </link>
  <joint name="caster_joint_fl" type="continuous">
    <origin xyz="0.228 0.158 -0.034" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="caster_link_fl"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" velocity="10"/>
  </joint>
  <link name="caster_link_fl">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="wheel_joint_fl" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="caster_link_fl"/>
    <child link="wheel_link_fl"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" velocity="10"/>
  </joint>
  <link name="wheel_link_fl">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="caster_joint_fr" type="continuous">
    <origin xyz="0.228 -0.158 -0.034" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="caster_link_fr"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" velocity="10"/>
  </joint>
  <link name="caster_link_fr">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="wheel_joint_fr" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="caster_link_fr"/>
    <child link="wheel_link_fr"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" velocity="10"/>
  </joint>
  <link name="wheel_link_fr">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="caster_joint_bl" type="continuous">
    <origin xyz="-0.228 0.158 -0.034" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="caster_link_bl"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" velocity="10"/>
  </joint>
  <link name="caster_link_bl">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="wheel_joint_bl" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="caster_link_bl"/>
    <child link="wheel_link_bl"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" velocity="10"/>
  </joint>
  <link name="wheel_link_bl">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="caster_joint_br" type="continuous">
    <origin xyz="-0.228 -0.158 -0.034" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="caster_link_br"/>
    <axis xyz="0 0 1"/>
    <limit effort="30" velocity="10"/>
  </joint>
  <link name="caster_link_br">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="wheel_joint_br" type="continuous">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="caster_link_br"/>
    <child link="wheel_link_br"/>
    <axis xyz="0 1 0"/>
    <limit effort="30" velocity="10"/>
  </joint>
  <link name="wheel_link_br">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="plate_joint" type="fixed">
    <origin xyz="-0.159 0 0.046" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="plate_link"/>
  </joint>
  <link name="plate_link">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_plate/plate.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_plate/plate_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_2_joint_0" type="fixed">
    <origin xyz="-0.123 0 0.046" rpy="0 0 3.1415"/>
    <parent link="base_link"/>
    <child link="arm_2_link_0"/>
  </joint>
  <link name="arm_2_link_0">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm0.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm0_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_2_joint_1" type="revolute">
    <origin xyz="0.024 0 0.096" rpy="0 0 2.967059728"/>
    <parent link="arm_2_link_0"/>
    <child link="arm_2_link_1"/>
    <axis xyz="0 0 -1"/>
    <limit effort="9.5" velocity="1.570796327" lower="0" upper="5.899212872"/>
  </joint>
  <link name="arm_2_link_1">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm1.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm1_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_2_joint_2" type="revolute">
    <origin xyz="0.033 0 0.019" rpy="0 -1.134464014 0"/>
    <parent link="arm_2_link_1"/>
    <child link="arm_2_link_2"/>
    <axis xyz="0 1 0"/>
    <limit effort="9.5" velocity="1.570796327" lower="0" upper="2.705260341"/>
  </joint>
  <link name="arm_2_link_2">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm2.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm2_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_2_joint_3" type="revolute">
    <origin xyz="0 0 0.155" rpy="0 2.548180708 0"/>
    <parent link="arm_2_link_2"/>
    <child link="arm_2_link_3"/>
    <axis xyz="0 1 0"/>
    <limit effort="9.5" velocity="1.570796327" lower="-5.183627878" upper="0"/>
  </joint>
  <link name="arm_2_link_3">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm3.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm3_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_2_joint_4" type="revolute">
    <origin xyz="0 0 0.135" rpy="0 -1.788962483 0"/>
    <parent link="arm_2_link_3"/>
    <child link="arm_2_link_4"/>
    <axis xyz="0 1 0"/>
    <limit effort="9.5" velocity="1.570796327" lower="0" upper="3.577924967"/>
  </joint>
  <link name="arm_2_link_4">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm4.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm4_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_2_joint_5" type="revolute">
    <origin xyz="-0.002 0 0.13" rpy="0 0 2.923426497"/>
    <parent link="arm_2_link_4"/>
    <child link="arm_2_link_5"/>
    <axis xyz="0 0 -1"/>
    <limit effort="9.5" velocity="1.570796327" lower="0" upper="5.846852994"/>
  </joint>
  <link name="arm_2_link_5">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm5.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm5_convex.dae"/></geometry></collision>
  </link>
  <joint name="gripper_2_palm_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="arm_2_link_5"/>
    <child link="gripper_2_palm_link"/>
  </joint>
  <link name="gripper_2_palm_link">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/palm.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/palm_convex.dae"/></geometry></collision>
  </link>
  <joint name="gripper_2_finger_joint_l" type="prismatic">
    <origin xyz="0.004 0.008 0.046" rpy="0 0 3.141592654"/>
    <parent link="gripper_2_palm_link"/>
    <child link="gripper_2_finger_link_l"/>
    <axis xyz="0 -1 0"/>
    <limit effort="9.5" velocity="0.1" lower="0" upper="0.0115"/>
  </joint>
  <link name="gripper_2_finger_link_l">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/finger.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/finger_convex.dae"/></geometry></collision>
  </link>
  <joint name="gripper_2_finger_joint_r" type="prismatic">
    <origin xyz="0.004 -0.008 0.046" rpy="0 0 0"/>
    <parent link="gripper_2_palm_link"/>
    <child link="gripper_2_finger_link_r"/>
    <axis xyz="0 -1 0"/>
    <limit effort="9.5" velocity="0.1" lower="0" upper="0.0115"/>
  </joint>
  <link name="gripper_2_finger_link_r">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/finger.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/finger_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_joint_0" type="fixed">
    <origin xyz="0.123 0 0.046" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="arm_link_0"/>
  </joint>
  <link name="arm_link_0">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm0.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm0_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_joint_1" type="revolute">
    <origin xyz="0.024 0 0.096" rpy="0 0 2.967059728"/>
    <parent link="arm_link_0"/>
    <child link="arm_link_1"/>
    <axis xyz="0 0 -1"/>
    <limit effort="9.5" velocity="1.570796327" lower="0" upper="5.899212872"/>
  </joint>
  <link name="arm_link_1">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm1.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm1_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_joint_2" type="revolute">
    <origin xyz="0.033 0 0.019" rpy="0 -1.134464014 0"/>
    <parent link="arm_link_1"/>
    <child link="arm_link_2"/>
    <axis xyz="0 1 0"/>
    <limit effort="9.5" velocity="1.570796327" lower="0" upper="2.705260341"/>
  </joint>
  <link name="arm_link_2">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm2.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm2_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_joint_3" type="revolute">
    <origin xyz="0 0 0.155" rpy="0 2.548180708 0"/>
    <parent link="arm_link_2"/>
    <child link="arm_link_3"/>
    <axis xyz="0 1 0"/>
    <limit effort="9.5" velocity="1.570796327" lower="-5.183627878" upper="0"/>
  </joint>
  <link name="arm_link_3">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm3.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm3_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_joint_4" type="revolute">
    <origin xyz="0 0 0.135" rpy="0 -1.788962483 0"/>
    <parent link="arm_link_3"/>
    <child link="arm_link_4"/>
    <axis xyz="0 1 0"/>
    <limit effort="9.5" velocity="1.570796327" lower="0" upper="3.577924967"/>
  </joint>
  <link name="arm_link_4">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm4.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm4_convex.dae"/></geometry></collision>
  </link>
  <joint name="arm_joint_5" type="revolute">
    <origin xyz="-0.002 0 0.13" rpy="0 0 2.923426497"/>
    <parent link="arm_link_4"/>
    <child link="arm_link_5"/>
    <axis xyz="0 0 -1"/>
    <limit effort="9.5" velocity="1.570796327" lower="0" upper="5.846852994"/>
  </joint>
  <link name="arm_link_5">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm5.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_arm/arm5_convex.dae"/></geometry></collision>
  </link>
  <joint name="gripper_palm_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="arm_link_5"/>
    <child link="gripper_palm_link"/>
  </joint>
  <link name="gripper_palm_link">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/palm.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/palm_convex.dae"/></geometry></collision>
  </link>
  <joint name="gripper_finger_joint_l" type="prismatic">
    <origin xyz="0.004 0.008 0.046" rpy="0 0 3.141592654"/>
    <parent link="gripper_palm_link"/>
    <child link="gripper_finger_link_l"/>
    <axis xyz="0 -1 0"/>
    <limit effort="9.5" velocity="0.1" lower="0" upper="0.0115"/>
  </joint>
  <link name="gripper_finger_link_l">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/finger.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/finger_convex.dae"/></geometry></collision>
  </link>
  <joint name="gripper_finger_joint_r" type="prismatic">
    <origin xyz="0.004 -0.008 0.046" rpy="0 0 0"/>
    <parent link="gripper_palm_link"/>
    <child link="gripper_finger_link_r"/>
    <axis xyz="0 -1 0"/>
    <limit effort="9.5" velocity="0.1" lower="0" upper="0.0115"/>
  </joint>
  <link name="gripper_finger_link_r">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/finger.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://youbot_description/meshes/youbot_gripper/finger_convex.dae"/></geometry></collision>
  </link>
  <joint name="base_laser_front_joint" type="fixed">
    <origin xyz="0.3 0 -0.03" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="base_laser_front_link"/>
  </joint>
  <link name="base_laser_front_link">
    <inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
</robot>
