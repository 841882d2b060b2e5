# vins_pose_graph: BRIEF, vocabulary, loop detection, 4-DOF pose graph, map I/O (ROS-free core).
add_library(vins_pose_graph
  src/pose_graph_params.cpp
)
target_include_directories(vins_pose_graph PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vins_pose_graph PUBLIC vins_camera_models)
install(TARGETS vins_pose_graph
  ARCHIVE DESTINATION ${VINS_LIB_DESTINATION}
  LIBRARY DESTINATION ${VINS_LIB_DESTINATION})
