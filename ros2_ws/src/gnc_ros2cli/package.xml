<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gnc_ros2cli</name>
  <version>0.1.0</version>
  <description>A subset of the ros2 command line (run, topic list/echo/hz/info/pub, node list, service list/type/call, param list/get/set/dump/describe, interface list/show) for machines without ros2cli. Never installed over a real ros2.</description>
  <maintainer email="gnc-sim@example.com">GNC simulation developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>gnc_sim</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosidl_adapter</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
