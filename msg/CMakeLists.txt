# Builds graspkit_msgs (C/C++/Python type support) for rclpy tests and users' ROS 2 tools.
# scripts/setup-ros.sh builds it against the pip ROS 2 wheels in .venv; in a colcon
# workspace it builds as a normal ament package.
cmake_minimum_required(VERSION 3.16)
project(graspkit_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/HandContact.msg"
  "msg/HandContactArray.msg"
  "msg/GraspState.msg"
  "msg/PlannedGrasp.msg"
  "srv/Analyze.srv"
  "srv/PlanGrasps.srv"
  DEPENDENCIES std_msgs geometry_msgs sensor_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
