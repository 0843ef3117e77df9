<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gnc_core</name>
  <version>0.1.0</version>
  <description>Functional core of the GNC simulation: astrodynamics, attitude dynamics, geomagnetic field, detumbling laws. Plain numpy, no rclpy, vectorised over batches.</description>
  <maintainer email="gnc-sim@example.com">GNC simulation developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
