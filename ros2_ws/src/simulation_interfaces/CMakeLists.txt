cmake_minimum_required(VERSION 3.8)
project(simulation_interfaces)

# The simulation-control part of the ROS 2 standard simulation_interfaces (same package name,
# types, fields and constants; README.md says where from and why it is carried here).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Result.msg"
  "msg/SimulationState.msg"
  "srv/StepSimulation.srv"
  "srv/GetSimulationState.srv"
  "srv/SetSimulationState.srv"
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
