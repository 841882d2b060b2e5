# Command-line programs (ROS-free, except vins_run's bag input in ROS builds; installed where
# rosrun finds them).
add_executable(vins_config_check vins_config_check.cpp)
target_link_libraries(vins_config_check PRIVATE
  vins_camera_models vins_feature_tracker vins_estimator vins_pose_graph)
install(TARGETS vins_config_check RUNTIME DESTINATION ${VINS_BIN_DESTINATION})
# vins_config_from_kalibr --camchain CAMCHAIN_IMUCAM.yaml [--imu IMU.yaml] --out CONFIG.yaml: a
# Kalibr calibration as a vins config (Python: Debian's python3-numpy and python3-yaml), installed
# beside vins_run without its .py (`rosrun vins vins_config_from_kalibr`).
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/vins_config_from_kalibr.py
        DESTINATION ${VINS_BIN_DESTINATION} RENAME vins_config_from_kalibr)

# The offline runner: tracker -> estimator in one process.
add_library(vins_runner runner/src/dataset.cpp runner/src/euroc_dataset.cpp
  runner/src/offline_runner.cpp runner/src/initialization_json.cpp)
target_include_directories(vins_runner PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/runner/include>)
target_link_libraries(vins_runner PUBLIC vins_feature_tracker vins_estimator vins_pose_graph
  PRIVATE opencv_imgproc opencv_imgcodecs)
# --dataset file.bag: librosbag, in ROS builds only (the plain build's vins_run says it has no ROS).
if(VINS_ROS_ENABLED)
  target_sources(vins_runner PRIVATE runner/src/bag_dataset.cpp)
  target_include_directories(vins_runner PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(vins_runner PRIVATE ${catkin_LIBRARIES})
  target_compile_definitions(vins_runner PRIVATE VINS_RUNNER_WITH_ROSBAG)
endif()
# Where the runner looks for the shipped vocabulary (loop_closure 1, no --vocabulary).
target_compile_definitions(vins_runner PRIVATE
  VINS_RUNNER_SOURCE_VOCABULARY="${VINS_POSE_GRAPH_VOCABULARY}"
  VINS_RUNNER_INSTALLED_VOCABULARY="${CMAKE_INSTALL_PREFIX}/${VINS_SHARE_DESTINATION}/vocabulary/brief_k10L5.bin")
install(TARGETS vins_runner
  ARCHIVE DESTINATION ${VINS_LIB_DESTINATION}
  LIBRARY DESTINATION ${VINS_LIB_DESTINATION})
add_executable(vins_run vins_run.cpp)
target_link_libraries(vins_run PRIVATE vins_runner)
# vins_run allocates and frees small blocks by the thousand per frame (the Ceres problems, the
# factors, Eigen temporaries of the marginalization): with tcmalloc (Debian's
# libtcmalloc-minimal4) it takes 3-4 % less CPU than with glibc's malloc, the same trajectories
# byte for byte. Off for the sanitizer build (ASan brings its own allocator).
option(VINS_USE_TCMALLOC "link vins_run with tcmalloc_minimal when it is installed" ON)
if(VINS_USE_TCMALLOC)
  find_library(VINS_TCMALLOC_LIBRARY NAMES tcmalloc_minimal libtcmalloc_minimal.so.4)
  if(VINS_TCMALLOC_LIBRARY)
    # Kept although no symbol of it is named (it replaces malloc): not subject to --as-needed.
    target_link_libraries(vins_run PRIVATE
      "-Wl,--push-state,--no-as-needed" ${VINS_TCMALLOC_LIBRARY} "-Wl,--pop-state")
  else()
    message(STATUS "vins_run: tcmalloc_minimal not found, glibc's malloc")
  endif()
endif()
install(TARGETS vins_run RUNTIME DESTINATION ${VINS_BIN_DESTINATION})
