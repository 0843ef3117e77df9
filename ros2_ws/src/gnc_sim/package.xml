<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gnc_sim</name>
  <version>0.1.0</version>
  <description>Sim-time clock (lockstep, paced, fast), the lockstep participant protocol, the launch-free orchestrator and a small demo graph.</description>
  <maintainer email="gnc-sim@example.com">GNC simulation developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>gnc_msgs</exec_depend>
  <exec_depend>simulation_interfaces</exec_depend>
  <exec_depend>gnc_core</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
