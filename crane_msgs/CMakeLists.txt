cmake_minimum_required(VERSION 3.8)
project(crane_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AdcFrame.msg"
  "msg/DigitalInputs.msg"
  "msg/WinchFeedback.msg"
  "msg/ActuatorCurrents.msg"
  "msg/WinchCommand.msg"
  "msg/EstimatorState.msg"
  "msg/JointReference.msg"
  "msg/ControllerStatus.msg"
  "msg/WinchStatus.msg"
  "action/SoftLand.action"
  DEPENDENCIES std_msgs builtin_interfaces
)

# The ROS 2 wheels on PyPI export CMake targets whose
# INTERFACE_INCLUDE_DIRECTORIES name the wheel builder's Python include dir
# (/opt/python/...), which does not exist here and breaks the generate step.
# Drop those entries; on a regular ROS 2 install no target matches and this is
# a no-op.
get_directory_property(_crane_msgs_imported IMPORTED_TARGETS)
foreach(_target IN LISTS _crane_msgs_imported)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    list(FILTER _dirs EXCLUDE REGEX "^/opt/python/")
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_dirs}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
