# Unit and integration tests. Each subfolder registers its gtest binaries with vins_add_gtest().
set(VINS_PYTHON "${PROJECT_SOURCE_DIR}/build/venv/bin/python" CACHE FILEPATH
    "Python of the project's virtual environment (scripts/install_deps.sh creates it)")

add_test(NAME core_is_ros_free
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_core_is_ros_free.sh ${PROJECT_SOURCE_DIR})

add_subdirectory(common)
add_subdirectory(config)
add_subdirectory(camera_models)
add_subdirectory(sim)
add_subdirectory(eval)
add_subdirectory(render)
add_subdirectory(feature_tracker)
add_subdirectory(vins_estimator)
add_subdirectory(pose_graph)
add_subdirectory(runner)
add_subdirectory(faults)
if(VINS_ROS_ENABLED)
  add_subdirectory(ros)
  add_subdirectory(ros_estimator)
  add_subdirectory(ros_pose_graph)
endif()
