# vins_feature_tracker: the KLT/Shi-Tomasi front end (ROS-free core).
add_library(vins_feature_tracker
  src/tracker_params.cpp
)
target_include_directories(vins_feature_tracker PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vins_feature_tracker PUBLIC vins_camera_models)
install(TARGETS vins_feature_tracker
  ARCHIVE DESTINATION ${VINS_LIB_DESTINATION}
  LIBRARY DESTINATION ${VINS_LIB_DESTINATION})
