# Unit and integration tests. Each subfolder registers its gtest binaries with vins_add_gtest().
set(VINS_PYTHON "${PROJECT_SOURCE_DIR}/build/venv/bin/python" CACHE FILEPATH
    "Python of the project's virtual environment (scripts/install_deps.sh creates it)")

# Always: the test libraries and the sequence generator (installed: `make demo` and the ROS tests
# use `rosrun vins vins_sim_generate`). The ROS-free tests only with VINS_BUILD_CORE_TESTS (the
# colcon build of `make test` turns them off: the plain build has built and run them already);
# feature_tracker/, faults/ and fuzz/ also hold ROS tests, which their files register in ROS builds
# (fuzz/ also the libFuzzer targets, with VINS_BUILD_FUZZERS).
add_subdirectory(common)
add_subdirectory(render)
add_subdirectory(sim)
add_subdirectory(feature_tracker)
add_subdirectory(faults)
add_subdirectory(fuzz)
if(VINS_BUILD_CORE_TESTS)
  add_test(NAME core_is_ros_free
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_core_is_ros_free.sh ${PROJECT_SOURCE_DIR})
  add_subdirectory(config)
  add_subdirectory(camera_models)
  add_subdirectory(eval)
  add_subdirectory(kalibr)
  add_subdirectory(vins_estimator)
  add_subdirectory(pose_graph)
  add_subdirectory(runner)
endif()
if(VINS_ROS_ENABLED)
  add_subdirectory(ros)
  add_subdirectory(ros_estimator)
  add_subdirectory(ros_pose_graph)
  add_subdirectory(ros_runner)
  add_subdirectory(ros_tools)
  add_subdirectory(ros_wire)
endif()
