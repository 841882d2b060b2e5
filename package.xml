<?xml version="1.0"?>
<package format="3">
  <name>vins</name>
  <version>0.1.0</version>
  <description>
    A reimplementation of VINS-Mono, the monocular visual-inertial state estimator:
    feature tracker, sliding-window estimator and pose graph, with ROS-free cores.
  </description>
  <maintainer email="vins-dev@example.com">vins developers</maintainer>
  <license>GPLv3</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>rosbag</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>std_srvs</depend>
  <depend>tf2_ros</depend>
  <depend>cv_bridge</depend>
  <depend>image_transport</depend>

  <build_depend>eigen</build_depend>
  <depend>libceres-dev</depend>
  <depend>libopencv-dev</depend>

  <exec_depend>roslaunch</exec_depend>
  <test_depend>gtest</test_depend>

  <export>
    <build_type>catkin</build_type>
  </export>
</package>
