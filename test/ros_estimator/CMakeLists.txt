# ROS integration test of the estimator node through euroc.launch (ROS builds only). It uses the
# colcon install tree, so it runs after `colcon build` has installed the package, and takes the
# sequence generator from there too (`rosrun vins vins_sim_generate`).
get_filename_component(VINS_WORKSPACE_INSTALL "${CMAKE_INSTALL_PREFIX}/.." ABSOLUTE)
add_test(NAME ros_estimator_node
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_ros_estimator.sh ${VINS_WORKSPACE_INSTALL}
    ${VINS_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/asl_to_rosbag.py)
set_tests_properties(ros_estimator_node PROPERTIES TIMEOUT 240)
