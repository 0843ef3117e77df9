<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>simulation_interfaces</name>
  <version>0.1.0</version>
  <description>The simulation-control interfaces of the ROS 2 standard simulation_interfaces (ros-simulation/simulation_interfaces, Apache License 2.0): StepSimulation, GetSimulationState, SetSimulationState and the messages they use (SimulationState, Result), with the standard's package name, type names, field names, default values and constants, so that clients written for other simulators call the GNC simulation's sim clock unchanged. Carried in this workspace because no Jazzy build of the package is on the package index here; on a machine with ros-jazzy-simulation-interfaces installed, remove this package and use that one. See README.md.</description>
  <maintainer email="gnc-sim@example.com">GNC simulation developers</maintainer>
  <license>Apache-2.0</license>
  <url type="repository">https://github.com/ros-simulation/simulation_interfaces</url>
  <author>The simulation_interfaces authors (ros-simulation/simulation_interfaces)</author>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
