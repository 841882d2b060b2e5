# Code the modules share. ros/: the nodes' shared ROS helpers (markers, paths, stamps), ROS builds
# only.
if(VINS_ROS_ENABLED)
  add_library(vins_ros_common STATIC ros/visualization.cpp)
  target_include_directories(vins_ros_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ros
                             ${catkin_INCLUDE_DIRS})
  target_link_libraries(vins_ros_common PUBLIC Eigen3::Eigen ${catkin_LIBRARIES})
endif()
