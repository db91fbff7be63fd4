<?xml version="1.0"?>
<package format="3">
  <name>dualmm_test_grippers</name>
  <version>0.0.1</version>
  <description>The grippers of dualmm's xacro test robot.</description>
  <maintainer email="dualmm@example.com">dualmm</maintainer>
  <license>MIT</license>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
