# vins_render: ray-casting image renderer of the synthetic hall (the image half of the EuRoC-style
# sequence generator). ROS-free: camera models, OpenCV and Eigen only.
add_library(vins_render
  src/texture.cpp
  src/scene.cpp
  src/renderer.cpp
)
target_include_directories(vins_render PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vins_render PUBLIC
  vins_camera_models Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs)

if(VINS_BUILD_CORE_TESTS)
  # vins_render_bench [--out PNG]: seconds per frame for 1x1/2x2/3x3 supersampling, corner counts.
  add_executable(vins_render_bench bench_render.cpp)
  target_link_libraries(vins_render_bench PRIVATE vins_render opencv_imgproc opencv_imgcodecs)

  vins_add_gtest(vins_render_test
    SOURCES
      test_texture.cpp
      test_render.cpp
    LIBS vins_render vins_test_common opencv_imgproc)
endif()

install(TARGETS vins_render
  ARCHIVE DESTINATION ${VINS_LIB_DESTINATION}
  LIBRARY DESTINATION ${VINS_LIB_DESTINATION})
