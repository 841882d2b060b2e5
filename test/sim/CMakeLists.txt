# vins_sim: the EuRoC-style sequence generator (motion + IMU half). ROS-free, Eigen only.
add_library(vins_sim
  src/spline.cpp
  src/spline_fit.cpp
  src/imu.cpp
  src/io.cpp
  src/presets.cpp
  src/motion_edit.cpp
)
target_include_directories(vins_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vins_sim PUBLIC Eigen3::Eigen)

# vins_sim_sequence: the whole sequence (images through vins_render, IMU, ground truth, config).
add_library(vins_sim_sequence src/sequence.cpp)
target_link_libraries(vins_sim_sequence PUBLIC vins_sim vins_render vins_camera_models
  PRIVATE opencv_imgcodecs)

# vins_sim_generate --preset NAME --out DIR [options]
add_executable(vins_sim_generate tools/vins_sim_generate.cpp)
target_link_libraries(vins_sim_generate PRIVATE vins_sim_sequence)
target_compile_definitions(vins_sim_generate PRIVATE
  VINS_SHARED_DATA_DIR="${VINS_SHARED_DATA_DIR}")
install(TARGETS vins_sim_generate RUNTIME DESTINATION ${VINS_BIN_DESTINATION})

if(VINS_BUILD_CORE_TESTS)
  vins_add_gtest(vins_sim_test
    SOURCES
      test_spline.cpp
      test_imu.cpp
      test_fit_real.cpp
      test_presets.cpp
      test_motion_edit.cpp
    LIBS vins_sim vins_test_common)

  vins_add_gtest(vins_sim_sequence_test SOURCES test_sequence.cpp
    LIBS vins_sim_sequence vins_estimator vins_test_common opencv_imgcodecs)

  # scripts/asl_to_rosbag.py end to end on a generated sequence (Python, the project's venv).
  vins_test_program(vins_sim_generate_command vins_sim_generate)
  add_test(NAME sim_asl_to_rosbag
    COMMAND ${VINS_PYTHON} -m unittest -v test_asl_to_rosbag
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(sim_asl_to_rosbag PROPERTIES
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;VINS_SIM_GENERATE=${vins_sim_generate_command}"
    TIMEOUT 300)
endif()

# The libraries vins_sim_generate links (installed with it, so that `rosrun vins
# vins_sim_generate` and `make demo` work from the install tree).
install(TARGETS vins_sim vins_sim_sequence
  ARCHIVE DESTINATION ${VINS_LIB_DESTINATION}
  LIBRARY DESTINATION ${VINS_LIB_DESTINATION})
