# vins_estimator core: manifold, preintegration, factors, marginalization.
vins_add_gtest(vins_estimator_manifold_test SOURCES test_pose_manifold.cpp
  LIBS vins_estimator vins_test_common GTest::gmock)
