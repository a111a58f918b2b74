# Test copy of the ros_gz_interfaces contact messages, built into .venv by
# scripts/setup-ros.sh for the Gazebo-path tests.
cmake_minimum_required(VERSION 3.16)
project(ros_gz_interfaces)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Entity.msg"
  "msg/JointWrench.msg"
  "msg/Contact.msg"
  "msg/Contacts.msg"
  DEPENDENCIES std_msgs geometry_msgs
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
