# Command-line programs (ROS-free; installed where rosrun finds them).
add_executable(vins_config_check vins_config_check.cpp)
target_link_libraries(vins_config_check PRIVATE
  vins_camera_models vins_feature_tracker vins_estimator vins_pose_graph)
install(TARGETS vins_config_check RUNTIME DESTINATION ${VINS_BIN_DESTINATION})
