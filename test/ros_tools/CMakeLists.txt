# The ROS shell tools (rostopic echo / pub, rosservice call) on the installed nodes' topics and
# services (ROS builds only): fails when a Python message package is missing. Uses the colcon
# install tree (run after `colcon build` has installed the package), like ros_pose_graph_node.
get_filename_component(VINS_WORKSPACE_INSTALL "${CMAKE_INSTALL_PREFIX}/.." ABSOLUTE)
add_test(NAME ros_shell_tools
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_ros_tools.sh ${VINS_WORKSPACE_INSTALL})
set_tests_properties(ros_shell_tools PROPERTIES TIMEOUT 300)
