// rosrun vins feature_tracker _config_file:=<vins config>
//
// Thin ROS node around vins::tracker::FeatureTracker: subscribes `image_topic` (mono8, or
// bgr8/rgb8 converted), publishes ~feature (sensor_msgs/PointCloud, VINS-Mono's layout),
// ~feature_img (the tracks, when show_track) and ~restart (std_msgs/Bool). Every image passes an
// ImageGuard first: a wrong size, a uniform or frozen image, a duplicate or backward stamp is
// dropped, counted and logged (rate-limited); the counts are printed on exit. Single-threaded:
// callbacks run in ros::spin(), so Ctrl-C ends it cleanly.
#include <cv_bridge/cv_bridge.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud.h>
#include <std_msgs/Bool.h>

#include <cstdint>
#include <cstdio>
#include <exception>
#include <memory>
#include <sstream>
#include <string>
#include <utility>

#include "conversions.h"
#include "vins/camera_models/camera.h"
#include "vins/feature_tracker/feature_tracker.h"
#include "vins/feature_tracker/image_guard.h"
#include "vins/feature_tracker/tracker_params.h"

namespace {

namespace conv = vins::tracker::ros_conversions;

class FeatureTrackerNode {
 public:
  FeatureTrackerNode(ros::NodeHandle& nh, ros::NodeHandle& pnh,
                     const vins::tracker::TrackerParams& params,
                     vins::camera_models::CameraPtr camera)
      : guard_(vins::tracker::ImageGuardOptions::forCamera(*camera)),
        tracker_(params, std::move(camera)) {
    feature_pub_ = pnh.advertise<sensor_msgs::PointCloud>("feature", 1000);
    image_pub_ = pnh.advertise<sensor_msgs::Image>("feature_img", 1000);
    restart_pub_ = pnh.advertise<std_msgs::Bool>("restart", 1000);
    image_sub_ = nh.subscribe(params.image_topic, 100, &FeatureTrackerNode::onImage, this);
    ROS_INFO("feature_tracker: listening on %s", params.image_topic.c_str());
  }

  /// One line a test can parse: what the image guard dropped over the run (plain stdout: after
  /// ros::shutdown() rosconsole no longer prints).
  ~FeatureTrackerNode() {
    const vins::tracker::ImageGuardCounts& c = guard_.counts();
    std::printf(
        "feature_tracker summary: images_accepted=%lld image_empty=%lld image_wrong_type=%lld "
        "image_wrong_size=%lld image_duplicate_stamp=%lld image_out_of_order=%lld "
        "image_uniform=%lld image_frozen=%lld image_clock_resets=%lld other_rejected=%lld\n",
        ll(c.accepted), ll(c.empty), ll(c.wrong_type), ll(c.wrong_size), ll(c.duplicate_stamp),
        ll(c.out_of_order), ll(c.uniform), ll(c.frozen), ll(c.clock_resets), ll(rejected_));
    std::fflush(stdout);
  }
  FeatureTrackerNode(const FeatureTrackerNode&) = delete;
  FeatureTrackerNode& operator=(const FeatureTrackerNode&) = delete;

 private:
  static long long ll(std::int64_t v) { return static_cast<long long>(v); }

  void reject(const std::string& why) {
    ++rejected_;
    ROS_WARN_THROTTLE(5.0, "feature_tracker: image dropped: %s (%lld dropped so far)", why.c_str(),
                      static_cast<long long>(rejected_));
  }

  void onImage(const sensor_msgs::ImageConstPtr& msg) {
    std::string error;
    const cv::Mat mono = conv::toMono8(msg, &error);
    if (mono.empty()) {
      reject(error);
      return;
    }
    // Wrong size, uniform, frozen, duplicate or backward stamps: dropped and counted, one line
    // per kind at most every 5 s of data (the guard's message carries the count).
    const std::int64_t t_ns = conv::stampNs(msg->header);
    std::string message;
    const vins::tracker::ImageVerdict verdict = guard_.check(t_ns, mono, &message);
    if (!message.empty()) ROS_WARN("feature_tracker: %s", message.c_str());
    if (!vins::tracker::isAccepted(verdict)) return;
    vins::tracker::FeatureFrame frame;
    try {
      frame = tracker_.processImage(t_ns, mono);
    } catch (const std::exception& e) {
      reject(e.what());
      return;
    }
    if (frame.restart) {
      ROS_WARN("feature_tracker: image stamp jumped (backwards or a gap over 1 s): restart");
      std_msgs::Bool restart;
      restart.data = true;
      restart_pub_.publish(restart);
    }
    if (!frame.publish) return;
    feature_pub_.publish(conv::toFeatureCloud(frame, msg->header));
    if (tracker_.params().show_track && image_pub_.getNumSubscribers() > 0) {
      cv_bridge::CvImage out(msg->header, "bgr8", vins::tracker::drawTracks(mono, frame));
      image_pub_.publish(out.toImageMsg());
    }
  }

  vins::tracker::ImageGuard guard_;
  vins::tracker::FeatureTracker tracker_;
  ros::Publisher feature_pub_, image_pub_, restart_pub_;
  ros::Subscriber image_sub_;
  std::int64_t rejected_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "feature_tracker");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  std::string config_file;
  if (!pnh.getParam("config_file", config_file) || config_file.empty()) {
    ROS_FATAL(
        "feature_tracker: the private parameter ~config_file is not set (e.g. "
        "_config_file:=config/euroc/euroc_config.yaml)");
    return 1;
  }
  std::unique_ptr<FeatureTrackerNode> node;
  try {
    const vins::tracker::TrackerParams params = vins::tracker::TrackerParams::fromYaml(config_file);
    vins::camera_models::CameraPtr camera = vins::camera_models::cameraFromYaml(config_file);
    std::ostringstream os;
    params.print(os);
    ROS_INFO("%s", os.str().c_str());
    node = std::make_unique<FeatureTrackerNode>(nh, pnh, params, std::move(camera));
  } catch (const std::exception& e) {
    ROS_FATAL("feature_tracker: %s", e.what());
    return 1;
  }
  ros::spin();
  node.reset();
  return 0;
}
