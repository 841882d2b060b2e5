#!/usr/bin/env bash
# The cores (each module's include/ and src/) may use Eigen, Ceres, OpenCV and the standard
# library only. Debian installs ROS headers under /usr/include, so a plain build cannot catch a
# ROS include that crept into a core: this check does.
set -eo pipefail
root="$1"
pattern='^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"](ros|rosbag|roscpp|std_msgs|sensor_msgs|geometry_msgs|nav_msgs|visualization_msgs|std_srvs|tf|tf2|tf2_ros|cv_bridge|image_transport|message_filters|xmlrpcpp)/'
found=0
for module in camera_models feature_tracker vins_estimator pose_graph; do
  for sub in include src; do
    d="$root/$module/$sub"
    [[ -d "$d" ]] || continue
    if grep -rnE "$pattern" "$d"; then found=1; fi
  done
done
if [[ $found -ne 0 ]]; then
  echo "FAIL: ROS headers included in a ROS-free core (move that code to the module's ros/ folder)"
  exit 1
fi
echo "PASS: no ROS include in the cores"
