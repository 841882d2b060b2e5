# Pose-graph tests: BRIEF pattern and descriptors, vocabulary training / file round trip /
# retrieval on rendered views, the keyframe database and loop-candidate rule, geometric
# verification (PnP against rendered ground truth), and the real EuRoC loop pairs.
vins_add_gtest(vins_pose_graph_test
  SOURCES
    test_brief.cpp
    test_vocabulary.cpp
    test_database.cpp
    test_verification.cpp
    test_real_loop_pairs.cpp
  LIBS vins_pose_graph vins_render vins_test_common opencv_imgproc opencv_imgcodecs)
target_include_directories(vins_pose_graph_test PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/render)
target_compile_definitions(vins_pose_graph_test PRIVATE
  VINS_POSE_GRAPH_VOCABULARY="${VINS_POSE_GRAPH_VOCABULARY}"
  VINS_EUROC_CONFIG="${PROJECT_SOURCE_DIR}/config/euroc/euroc_config.yaml")

# The 4-DOF pose graph (generated drifting trajectories) and map save/load/merge.
vins_add_gtest(vins_pose_graph_4dof_test
  SOURCES
    test_pose_graph.cpp
    test_map_io.cpp
  LIBS vins_pose_graph vins_test_common Ceres::ceres)
target_include_directories(vins_pose_graph_4dof_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# The LoopClosure pipeline on rendered keyframes with injected drift (shipped vocabulary).
vins_add_gtest(vins_loop_closure_test
  SOURCES
    test_loop_closure.cpp
  LIBS vins_pose_graph vins_render vins_test_common opencv_imgproc)
target_include_directories(vins_loop_closure_test PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/render)
target_compile_definitions(vins_loop_closure_test PRIVATE
  VINS_POSE_GRAPH_VOCABULARY="${VINS_POSE_GRAPH_VOCABULARY}")

# The original VINS-Mono's vocabulary, BRIEF pattern and saved map, from files the tests write
# from the format descriptions; loops with the shipped vocabulary in the original's format.
vins_add_gtest(vins_pose_graph_original_test
  SOURCES
    test_original_files.cpp
  LIBS vins_pose_graph vins_render vins_test_common opencv_imgproc)
target_include_directories(vins_pose_graph_original_test PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/render)
target_compile_definitions(vins_pose_graph_original_test PRIVATE
  VINS_POSE_GRAPH_VOCABULARY="${VINS_POSE_GRAPH_VOCABULARY}"
  VINS_EUROC_CONFIG="${PROJECT_SOURCE_DIR}/config/euroc/euroc_config.yaml")

# vins_pg_render_views --out DIR: rendered training images for vins_train_vocabulary.
add_executable(vins_pg_render_views tools/render_training_views.cpp)
target_link_libraries(vins_pg_render_views PRIVATE vins_render vins_pose_graph opencv_imgcodecs
  opencv_imgproc)
target_include_directories(vins_pg_render_views PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/render)
