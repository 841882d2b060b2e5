# vins_run --dataset file.bag (ROS builds only: the bag reader needs librosbag). It runs the build
# tree's vins_run and vins_sim_generate, needs no master and no install.
add_test(NAME ros_runner_bag
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_ros_runner.sh $<TARGET_FILE:vins_run>
    $<TARGET_FILE:vins_sim_generate> ${VINS_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/asl_to_rosbag.py)
set_tests_properties(ros_runner_bag PROPERTIES TIMEOUT 240)
