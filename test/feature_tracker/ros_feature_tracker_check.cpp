// vins_ros_feature_tracker_check CAM_DIR: talks to a running feature_tracker node (ROS master from
// ROS_MASTER_URI). Publishes 20 real EuRoC images on /cam0/image_raw (mono8, five of them as
// bgr8), one 16UC1 image (to be dropped) and three stamped back in time (a clock reset: restart),
// and checks /feature_tracker/feature (VINS-Mono's PointCloud layout), /feature_tracker/feature_img
// and /feature_tracker/restart. Exit 0 on success.
#include <cv_bridge/cv_bridge.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud.h>
#include <std_msgs/Bool.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace {

int failures = 0;
#define CHECK(cond, ...)                 \
  do {                                   \
    if (!(cond)) {                       \
      ++failures;                        \
      std::printf("FAIL: " __VA_ARGS__); \
      std::printf("\n");                 \
    }                                    \
  } while (0)

std::vector<std::pair<ros::Time, std::string>> readCsv(const std::string& cam_dir) {
  std::vector<std::pair<ros::Time, std::string>> out;
  std::ifstream in(cam_dir + "/data.csv");
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::size_t comma = line.find(',');
    std::string name = line.substr(comma + 1);
    while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
    ros::Time t;
    t.fromNSec(std::stoull(line.substr(0, comma)));
    out.emplace_back(t, cam_dir + "/data/" + name);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "feature_tracker_check", ros::init_options::AnonymousName);
  if (argc < 2) {
    std::printf("usage: vins_ros_feature_tracker_check CAM_DIR\n");
    return 2;
  }
  const auto list = readCsv(argv[1]);
  if (list.size() < 22) {
    std::printf("FAIL: too few images in %s\n", argv[1]);
    return 1;
  }
  ros::NodeHandle nh;
  std::vector<sensor_msgs::PointCloud> clouds;
  std::vector<bool> restarts;
  int track_images = 0;
  std::string track_encoding;
  ros::Subscriber s1 = nh.subscribe<sensor_msgs::PointCloud>(
      "/feature_tracker/feature", 100,
      [&](const sensor_msgs::PointCloud::ConstPtr& m) { clouds.push_back(*m); });
  ros::Subscriber s2 = nh.subscribe<std_msgs::Bool>(
      "/feature_tracker/restart", 100,
      [&](const std_msgs::Bool::ConstPtr& m) { restarts.push_back(m->data); });
  ros::Subscriber s3 = nh.subscribe<sensor_msgs::Image>("/feature_tracker/feature_img", 100,
                                                        [&](const sensor_msgs::Image::ConstPtr& m) {
                                                          ++track_images;
                                                          track_encoding = m->encoding;
                                                        });
  ros::Publisher pub = nh.advertise<sensor_msgs::Image>("/cam0/image_raw", 100);

  // Wait for the node: it subscribes to the images and publishes the three outputs.
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(30.0);
  while (ros::ok() && ros::WallTime::now() < deadline &&
         (pub.getNumSubscribers() == 0 || s1.getNumPublishers() == 0 ||
          s2.getNumPublishers() == 0 || s3.getNumPublishers() == 0)) {
    ros::spinOnce();
    ros::WallDuration(0.05).sleep();
  }
  if (pub.getNumSubscribers() == 0 || s1.getNumPublishers() == 0) {
    std::printf("FAIL: the feature_tracker node did not connect within 30 s\n");
    return 1;
  }
  ros::WallDuration(0.3).sleep();

  auto send = [&](const cv::Mat& img, const std::string& encoding, const ros::Time& t) {
    std_msgs::Header h;
    h.stamp = t;
    h.frame_id = "cam0";
    pub.publish(cv_bridge::CvImage(h, encoding, img).toImageMsg());
    ros::spinOnce();
    ros::WallDuration(0.05).sleep();
    ros::spinOnce();
  };
  std::set<ros::Time> sent;
  for (int i = 0; i < 20; ++i) {
    cv::Mat mono = cv::imread(list[i].second, cv::IMREAD_GRAYSCALE);
    if (mono.empty()) {
      std::printf("FAIL: cannot read %s\n", list[i].second.c_str());
      return 1;
    }
    if (i >= 5 && i < 10) {
      cv::Mat bgr;
      cv::cvtColor(mono, bgr, cv::COLOR_GRAY2BGR);
      send(bgr, "bgr8", list[i].first);
    } else {
      send(mono, "mono8", list[i].first);
    }
    sent.insert(list[i].first);
  }
  send(cv::Mat(480, 752, CV_16UC1, cv::Scalar(1000)), "16UC1", list[20].first);  // dropped
  // The clock goes back for good (as with rosbag play --loop): three images stamped before the
  // last one. The image guard drops a single late image as out of order; the third in a row is
  // a clock reset, and the tracker restarts.
  for (int i = 10; i < 13; ++i) {
    send(cv::imread(list[static_cast<std::size_t>(i)].second, cv::IMREAD_GRAYSCALE), "mono8",
         list[static_cast<std::size_t>(i)].first);
  }
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(1.5);
  while (ros::ok() && ros::WallTime::now() < end) {
    ros::spinOnce();
    ros::WallDuration(0.02).sleep();
  }

  // Layout.
  CHECK(clouds.size() >= 8, "only %zu feature messages for 20 images at freq 10", clouds.size());
  const char* names[5] = {"id_of_point", "u_of_point", "v_of_point", "velocity_x_of_point",
                          "velocity_y_of_point"};
  std::set<long> seen;
  long max_seen = -1;
  std::size_t points = 0;
  for (const auto& c : clouds) {
    CHECK(c.header.stamp != list[0].first, "the first image was published");
    CHECK(sent.count(c.header.stamp) == 1, "a feature message with an unknown stamp");
    CHECK(c.header.frame_id == "world", "frame_id '%s'", c.header.frame_id.c_str());
    CHECK(c.channels.size() == 5, "%zu channels", c.channels.size());
    if (c.channels.size() != 5) continue;
    for (int k = 0; k < 5; ++k) {
      CHECK(c.channels[k].name == names[k], "channel %d is '%s'", k, c.channels[k].name.c_str());
      CHECK(c.channels[k].values.size() == c.points.size(), "channel %d size", k);
    }
    CHECK(!c.points.empty(), "an empty feature message");
    points += c.points.size();
    std::vector<long> fresh;
    for (std::size_t i = 0; i < c.points.size(); ++i) {
      CHECK(c.points[i].z == 1.0f, "point z = %f", c.points[i].z);
      const float u = c.channels[1].values[i], v = c.channels[2].values[i];
      CHECK(u >= 0.0f && u < 752.0f && v >= 0.0f && v < 480.0f, "pixel (%f, %f)", u, v);
      CHECK(std::isfinite(c.channels[3].values[i]) && std::isfinite(c.channels[4].values[i]),
            "velocity not finite");
      const long id = std::lround(c.channels[0].values[i]);
      if (!seen.count(id)) fresh.push_back(id);
    }
    for (long id : fresh) {
      CHECK(id > max_seen, "new id %ld not above the earlier ids (max %ld)", id, max_seen);
    }
    for (long id : fresh) {
      seen.insert(id);
      max_seen = std::max(max_seen, id);
    }
  }
  CHECK(restarts.size() == 1 && restarts[0], "%zu restart messages for a clock that went back",
        restarts.size());
  CHECK(track_images >= 1 && track_encoding == "bgr8", "%d track images, encoding '%s'",
        track_images, track_encoding.c_str());
  std::printf("%zu feature messages (%zu points, %zu ids), %zu restart, %d track images\n",
              clouds.size(), points, seen.size(), restarts.size(), track_images);
  std::printf(failures == 0 ? "PASS\n" : "FAILED (%d checks)\n", failures);
  return failures == 0 ? 0 : 1;
}
