# ROS integration tests (built only with VINS_BUILD_ROS and catkin). They use the colcon install
# tree, so they run after `colcon build` has installed the package.
get_filename_component(VINS_WORKSPACE_INSTALL "${CMAKE_INSTALL_PREFIX}/.." ABSOLUTE)
add_test(NAME ros_install_rosrun_roslaunch
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_ros_install.sh ${VINS_WORKSPACE_INSTALL})
set_tests_properties(ros_install_rosrun_roslaunch PROPERTIES TIMEOUT 180)
