<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>detumble_ctrl</name>
  <version>0.1.0</version>
  <description>Magnetorquer detumbling controller: rate feedback and B-dot laws with coil saturation (issue 4).</description>
  <maintainer email="gnc-sim@example.com">GNC simulation developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>gnc_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>gnc_core</exec_depend>
  <exec_depend>gnc_sim</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
