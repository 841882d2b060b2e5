# ROS integration test of the pose_graph node through euroc.launch (ROS builds only), on the
# looping generated preset. Uses the colcon install tree (run after `colcon build` installed the
# package), like ros_estimator_node.
get_filename_component(VINS_WORKSPACE_INSTALL "${CMAKE_INSTALL_PREFIX}/.." ABSOLUTE)
add_test(NAME ros_pose_graph_node
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_ros_pose_graph.sh ${VINS_WORKSPACE_INSTALL}
    ${VINS_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/asl_to_rosbag.py)
set_tests_properties(ros_pose_graph_node PROPERTIES TIMEOUT 420)
