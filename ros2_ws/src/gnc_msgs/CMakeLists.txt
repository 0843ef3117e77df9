cmake_minimum_required(VERSION 3.8)
project(gnc_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/OrbitState.msg"
  "msg/AttitudeState.msg"
  "msg/ImpulseCommand.msg"
  "msg/DipoleCommand.msg"
  "msg/GuidanceStatus.msg"
  "msg/TickAck.msg"
  "msg/TickParked.msg"
  "msg/ClockStatus.msg"
  "msg/MissionPhase.msg"
  "msg/GuidanceTiming.msg"
  "srv/StepClock.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs sensor_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
