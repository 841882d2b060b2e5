#!/usr/bin/python3
"""Counts the estimator node's outputs until Ctrl-C, then writes a JSON summary.

    count_topics.py OUT_JSON

For each topic: the number of messages and the first and last header stamps [ns]; for the
odometry topics also the largest |‖q‖ - 1| and whether the stamps strictly increase, and for
imu_propagate whether every value is finite; for odometry how many messages carry a pose
covariance with a positive diagonal; and the latency the node adds to the IMU stream: the wall
time at which an imu_propagate message arrives minus the one at which /imu0 of the same stamp
arrived here (median and 95th percentile, ms). Uses /usr/bin/python3 with rospy (ROS from Debian).
Debian ships the Python modules of std_msgs only, so the messages are taken as rospy.AnyMsg and
the few fields needed are read from the ROS 1 wire format.
"""
import json
import math
import struct
import sys
import time

import rospy

NS = "/vins_estimator/"
ODOMETRY, POINT_CLOUD, OTHER = "nav_msgs/Odometry", "sensor_msgs/PointCloud", "other"
ARRAY = "an array of messages (no header of its own)"
TOPICS = {
    NS + "odometry": ODOMETRY,
    NS + "imu_propagate": ODOMETRY,
    NS + "camera_pose": ODOMETRY,
    NS + "extrinsic": ODOMETRY,
    NS + "keyframe_pose": ODOMETRY,
    NS + "keyframe_point": POINT_CLOUD,
    NS + "point_cloud": POINT_CLOUD,
    NS + "history_cloud": POINT_CLOUD,
    NS + "path": OTHER,
    NS + "relocalization_path": OTHER,
    NS + "key_poses": OTHER,
    NS + "camera_pose_visual": ARRAY,
    "/imu0": OTHER,
}


def read_header(buf):
    """(stamp [ns], offset after the header) of a message starting with std_msgs/Header."""
    _seq, sec, nsec, n = struct.unpack_from("<IIII", buf, 0)
    return sec * 1_000_000_000 + nsec, 16 + n


def read_string(buf, offset):
    (n,) = struct.unpack_from("<I", buf, offset)
    return buf[offset + 4:offset + 4 + n].decode(), offset + 4 + n


class Counter:
    def __init__(self, topic):
        self.count = 0
        self.first_ns = None
        self.last_ns = None
        self.increasing = True
        self.max_q_err = 0.0
        self.finite = True
        self.points = 0
        self.with_covariance = 0
        self.arrival = {}  # stamp [ns] -> wall time [s] (the IMU and imu_propagate only)
        self.keep_arrival = topic in ("/imu0", NS + "imu_propagate")
        self.kind = TOPICS[topic]
        rospy.Subscriber(topic, rospy.AnyMsg, self.callback, queue_size=5000)

    def callback(self, msg):
        now = time.monotonic()
        buf = msg._buff
        if self.kind == ARRAY:
            self.count += 1
            return
        t, offset = read_header(buf)
        if self.keep_arrival:
            self.arrival.setdefault(t, now)
        if self.last_ns is not None and t <= self.last_ns:
            self.increasing = False
        if self.first_ns is None:
            self.first_ns = t
        self.last_ns = t
        self.count += 1
        if self.kind == ODOMETRY:
            _child, offset = read_string(buf, offset)
            vals = struct.unpack_from("<7d", buf, offset)  # position x y z, orientation x y z w
            if not all(math.isfinite(v) for v in vals):
                self.finite = False
            else:
                n = math.sqrt(sum(v * v for v in vals[3:7]))
                self.max_q_err = max(self.max_q_err, abs(n - 1.0))
            cov = struct.unpack_from("<36d", buf, offset + 7 * 8)
            if all(math.isfinite(c) for c in cov) and all(cov[7 * i] > 0.0 for i in range(6)):
                self.with_covariance += 1
        elif self.kind == POINT_CLOUD:
            (n,) = struct.unpack_from("<I", buf, offset)
            self.points += n

    def summary(self):
        return {"count": self.count, "first_ns": self.first_ns, "last_ns": self.last_ns,
                "increasing": self.increasing, "max_q_err": self.max_q_err,
                "finite": self.finite, "points": self.points,
                "with_covariance": self.with_covariance}


def main():
    out = sys.argv[1]
    rospy.init_node("vins_test_counter", anonymous=True)
    counters = {t: Counter(t) for t in TOPICS}

    def latency():
        imu = counters["/imu0"].arrival
        prop = counters[NS + "imu_propagate"].arrival
        d = sorted(1e3 * (w - imu[t]) for t, w in list(prop.items()) if t in imu)
        if not d:
            return {"count": 0}
        return {"count": len(d), "median_ms": d[len(d) // 2], "p95_ms": d[len(d) * 95 // 100]}

    def write():
        summary = {t: c.summary() for t, c in counters.items()}
        summary["imu_propagate_latency"] = latency()
        with open(out, "w") as f:
            json.dump(summary, f, indent=1)

    rospy.on_shutdown(write)
    rospy.Timer(rospy.Duration(1.0), lambda _: write())
    rospy.spin()
    write()


if __name__ == "__main__":
    main()
