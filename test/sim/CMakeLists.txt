# vins_sim: the EuRoC-style sequence generator (motion + IMU half). ROS-free, Eigen only.
add_library(vins_sim
  src/spline.cpp
  src/spline_fit.cpp
  src/imu.cpp
  src/io.cpp
  src/presets.cpp
)
target_include_directories(vins_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vins_sim PUBLIC Eigen3::Eigen)

# vins_sim_motion --preset NAME --out DIR [--seed N] [--zero-noise] [--data DIR]
add_executable(vins_sim_motion tools/vins_sim_motion.cpp)
target_link_libraries(vins_sim_motion PRIVATE vins_sim)
target_compile_definitions(vins_sim_motion PRIVATE
  VINS_SHARED_DATA_DIR="${VINS_SHARED_DATA_DIR}")
install(TARGETS vins_sim_motion RUNTIME DESTINATION ${VINS_BIN_DESTINATION})

vins_add_gtest(vins_sim_test
  SOURCES
    test_spline.cpp
    test_imu.cpp
    test_fit_real.cpp
    test_presets.cpp
  LIBS vins_sim vins_test_common)
