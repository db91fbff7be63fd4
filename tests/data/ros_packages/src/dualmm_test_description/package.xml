<?xml version="1.0"?>
<package format="3">
  <name>dualmm_test_description</name>
  <version>0.0.1</version>
  <description>A small dual-arm mobile manipulator written for dualmm's xacro tests.</description>
  <maintainer email="dualmm@example.com">dualmm</maintainer>
  <license>MIT</license>
  <exec_depend>dualmm_test_grippers</exec_depend>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
