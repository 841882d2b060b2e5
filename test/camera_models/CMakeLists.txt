# Camera models: projection round trips, analytic Jacobians, OpenCV oracles, YAML factory.
vins_add_gtest(vins_camera_models_test
  SOURCES
    radtan_distortion_test.cpp
    camera_projection_test.cpp
    opencv_oracle_test.cpp
    camera_factory_test.cpp
  LIBS vins_camera_models vins_test_common opencv_calib3d opencv_ccalib)
