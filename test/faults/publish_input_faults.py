#!/usr/bin/env python3
"""Publishes a short stream of images and IMU samples with known faults, for
test_node_input_faults.sh; prints what it sent as "expect key=value" lines.

  publish_input_faults.py <image topic> <imu topic> <width> <height>
"""
import math
import sys

import numpy as np
import rospy
from sensor_msgs.msg import Image, Imu

T0 = 1600000000.0


def image_msg(t, pixels):
    m = Image()
    m.header.stamp = rospy.Time.from_sec(t)
    m.header.frame_id = "cam0"
    m.height, m.width = pixels.shape
    m.encoding = "mono8"
    m.step = m.width
    m.data = pixels.tobytes()
    return m


def imu_msg(t, acc, gyr):
    m = Imu()
    m.header.stamp = rospy.Time.from_sec(t)
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = acc
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = gyr
    return m


def wait_for(pub, what):
    for _ in range(300):
        if pub.get_num_connections() > 0:
            return
        rospy.sleep(0.1)
    sys.exit("no subscriber on " + what)


def main():
    image_topic, imu_topic, w, h = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    rospy.init_node("publish_input_faults", anonymous=True)
    image_pub = rospy.Publisher(image_topic, Image, queue_size=100)
    imu_pub = rospy.Publisher(imu_topic, Imu, queue_size=5000)
    wait_for(image_pub, image_topic)
    wait_for(imu_pub, imu_topic)
    rospy.sleep(0.5)
    rng = np.random.default_rng(3)

    # IMU: 1 s at 200 Hz, then a 1 s gap, then 0.5 s; faults inside the first second.
    nan = float("nan")
    sent = {"nonfinite": 0, "out_of_order": 0, "duplicate": 0, "out_of_range": 0}
    stamps = [T0 + 0.005 * i for i in range(200)] + [T0 + 2.0 + 0.005 * i for i in range(100)]
    for i, t in enumerate(stamps):
        acc, gyr = (0.1, 0.0, 9.81), (0.01, 0.0, 0.0)
        if i in (20, 21, 22):
            acc = (nan, 0.0, 9.81) if i != 22 else (0.0, math.inf, 9.81)
            sent["nonfinite"] += 1
        if i == 40:
            acc = (300.0, 0.0, 9.81)
            sent["out_of_range"] += 1
        imu_pub.publish(imu_msg(t, acc, gyr))
        if i in (60, 90):  # the previous sample again, and one from 20 ms earlier
            imu_pub.publish(imu_msg(t, acc, gyr))
            sent["duplicate"] += 1
            imu_pub.publish(imu_msg(t - 0.02, acc, gyr))
            sent["out_of_order"] += 1
        rospy.sleep(0.001)

    # Images: textured ones, one of a wrong size, a black one, a duplicate stamp, a frozen one,
    # a backward stamp.
    def texture():
        return rng.integers(0, 256, size=(h, w), dtype=np.uint8)

    last = texture()
    images = [(T0, last)]
    for k in range(1, 4):
        last = texture()
        images.append((T0 + 0.05 * k, last))
    images.append((T0 + 0.20, last.copy()))                                              # frozen
    images.append((T0 + 0.25, rng.integers(0, 256, size=(h, w - 112), dtype=np.uint8)))  # size
    images.append((T0 + 0.30, np.zeros((h, w), dtype=np.uint8)))                         # black
    images.append((T0 + 0.15, texture()))                                                # dup stamp
    images.append((T0 + 0.05, texture()))                                                # backwards
    images.append((T0 + 0.35, texture()))
    for t, pixels in images:
        image_pub.publish(image_msg(t, pixels))
        rospy.sleep(0.02)
    rospy.sleep(1.0)
    print("expect vins_estimator imu_dropped_nonfinite=%d imu_dropped_out_of_range=%d "
          "imu_dropped_duplicate=%d imu_dropped_out_of_order=%d imu_held_after_gap=1 "
          "imu_gap_resets=1 imu_restarts=1"
          % (sent["nonfinite"], sent["out_of_range"], sent["duplicate"], sent["out_of_order"]))
    print("expect feature_tracker images_accepted=5 image_frozen=1 image_wrong_size=1 "
          "image_uniform=1 image_duplicate_stamp=1 image_out_of_order=1")


if __name__ == "__main__":
    main()
