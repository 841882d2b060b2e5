# vins_pose_graph: BRIEF, vocabulary, loop detection, 4-DOF pose graph, map I/O (ROS-free core).
add_library(vins_pose_graph
  src/pose_graph_params.cpp
  src/brief.cpp
  src/keyframe_features.cpp
  src/vocabulary.cpp
  src/original_vocabulary.cpp
  src/vocabulary_setup.cpp
  src/keyframe_database.cpp
  src/loop_detector.cpp
  src/pose_graph.cpp
  src/map_io.cpp
  src/original_map.cpp
  src/loop_closure.cpp
)
target_include_directories(vins_pose_graph PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vins_pose_graph PUBLIC
  vins_camera_models Eigen3::Eigen Ceres::ceres opencv_core opencv_imgproc opencv_features2d opencv_calib3d)
install(TARGETS vins_pose_graph
  ARCHIVE DESTINATION ${VINS_LIB_DESTINATION}
  LIBRARY DESTINATION ${VINS_LIB_DESTINATION})

# The trained vocabulary (vocabulary/brief_k10L5.bin, see vocabulary/README.md).
set(VINS_POSE_GRAPH_VOCABULARY "${CMAKE_CURRENT_SOURCE_DIR}/vocabulary/brief_k10L5.bin"
    CACHE INTERNAL "the shipped BRIEF vocabulary")
install(DIRECTORY vocabulary DESTINATION ${VINS_SHARE_DESTINATION})

# vins_train_vocabulary --out FILE [--k 10] [--levels 5] DIR...: trains a vocabulary on the PNG
# images found (recursively) in the folders.
add_executable(vins_train_vocabulary tools/train_vocabulary.cpp)
target_link_libraries(vins_train_vocabulary PRIVATE vins_pose_graph opencv_imgcodecs)
install(TARGETS vins_train_vocabulary RUNTIME DESTINATION ${VINS_BIN_DESTINATION})

# vins_pose_graph_bench [--vocabulary FILE] [--images DIR]: descriptor extraction, BoW transform,
# database query on 1000 keyframes, matching and memory per keyframe.
add_executable(vins_pose_graph_bench bench/bench_pose_graph.cpp)
target_link_libraries(vins_pose_graph_bench PRIVATE vins_pose_graph opencv_imgcodecs)
target_compile_definitions(vins_pose_graph_bench PRIVATE
  VINS_SHARED_DATA_DIR="${VINS_SHARED_DATA_DIR}"
  VINS_POSE_GRAPH_VOCABULARY="${VINS_POSE_GRAPH_VOCABULARY}")

# The node: rosrun vins pose_graph _config_file:=<config> (see ros/pose_graph_node.cpp).
if(VINS_ROS_ENABLED)
  add_executable(pose_graph_node
    ros/pose_graph_node.cpp
    ros/conversions.cpp
    ros/terminal_keys.cpp
  )
  set_target_properties(pose_graph_node PROPERTIES OUTPUT_NAME pose_graph)
  target_include_directories(pose_graph_node PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(pose_graph_node PRIVATE vins_pose_graph vins_ros_common opencv_imgproc
                        ${catkin_LIBRARIES})
  target_compile_definitions(pose_graph_node PRIVATE
    VINS_INSTALLED_VOCABULARY="${CMAKE_INSTALL_PREFIX}/${VINS_SHARE_DESTINATION}/vocabulary/brief_k10L5.bin")
  install(TARGETS pose_graph_node RUNTIME DESTINATION ${VINS_BIN_DESTINATION})
endif()
