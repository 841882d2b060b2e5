# vins_estimator: preintegration, factors, initialization, sliding window (ROS-free core).
add_library(vins_estimator
  src/estimator_params.cpp
  src/pose_manifold.cpp
  src/preintegration.cpp
  src/imu_factor.cpp
  src/imu_propagator.cpp
  src/projection_factor.cpp
  src/marginalization.cpp
  src/marginalization_factor.cpp
)
target_include_directories(vins_estimator PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vins_estimator PUBLIC vins_camera_models Eigen3::Eigen Ceres::ceres)
install(TARGETS vins_estimator
  ARCHIVE DESTINATION ${VINS_LIB_DESTINATION}
  LIBRARY DESTINATION ${VINS_LIB_DESTINATION})
