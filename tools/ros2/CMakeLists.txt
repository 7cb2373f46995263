# cdcr_msgs, the ROS 2 interface package of the topics, generated from the IDL at build time into
# build/ros2/cdcr_msgs (never committed) and installed to share/cdcr/ros2: `colcon build` it in a ROS 2
# workspace and `ros2 topic echo` decodes a system run with CDCR_ROS2_NAMES=1 (docs/services.md).
include(GNUInstallDirs)
set(CDCR_ROS2_DIR ${CMAKE_BINARY_DIR}/ros2)
set(CDCR_ROS2_MSG_DIR ${CDCR_ROS2_DIR}/cdcr_msgs/msg CACHE INTERNAL "the generated .msg files")
add_custom_command(
  OUTPUT ${CDCR_ROS2_DIR}/cdcr_msgs/package.xml
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/idl_to_msg.py ${PROJECT_SOURCE_DIR}/idl/cdcr_msgs.idl ${CDCR_ROS2_DIR}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/idl_to_msg.py ${PROJECT_SOURCE_DIR}/idl/cdcr_msgs.idl
  COMMENT "cdcr_msgs: the ROS 2 .msg files from the IDL")
add_custom_target(cdcr_ros2_msgs ALL DEPENDS ${CDCR_ROS2_DIR}/cdcr_msgs/package.xml)
install(DIRECTORY ${CDCR_ROS2_DIR}/cdcr_msgs DESTINATION ${CMAKE_INSTALL_DATADIR}/cdcr/ros2)
