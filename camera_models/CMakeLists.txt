# vins_camera_models: camera models and the shared low-level headers (config reading).
add_library(vins_camera_models
  src/config_reader.cpp
  src/algorithm_choice.cpp
  src/camera_factory.cpp
  src/pinhole_camera.cpp
  src/kannala_brandt_camera.cpp
  src/mei_camera.cpp
  src/radtan_distortion.cpp
)
target_include_directories(vins_camera_models PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vins_camera_models PUBLIC Eigen3::Eigen opencv_core)
install(TARGETS vins_camera_models
  ARCHIVE DESTINATION ${VINS_LIB_DESTINATION}
  LIBRARY DESTINATION ${VINS_LIB_DESTINATION})
