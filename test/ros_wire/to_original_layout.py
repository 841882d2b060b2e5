#!/usr/bin/python3
"""Writes a bag in the original VINS-Mono's layouts, for the estimator node alone.

    to_original_layout.py FEATURE_BAG SENSOR_BAG OUT_BAG

From FEATURE_BAG, each /feature_tracker/feature message is rebuilt as the original's tracker
sends it (docs/topics.md): the same header and points, then exactly five channels with EMPTY
names, in the order id, u, v, velocity x, velocity y (the values taken from the named channels
of the recorded message). From SENSOR_BAG, /imu0 is copied. Every message is written at its
header stamp (a recording holds the wall time of its arrival, which would put the features hours
or years away from the IMU on playback). Uses Debian's /usr/bin/python3 with rosbag; sensor_msgs'
Python module is read through the bag's own message classes.
"""
import sys

import rosbag

ROLES = ["id_of_point", "u_of_point", "v_of_point", "velocity_x_of_point", "velocity_y_of_point"]


def main():
    feature_bag, sensor_bag, out_bag = sys.argv[1:4]
    n_features = n_imu = 0
    with rosbag.Bag(out_bag, "w") as out:
        with rosbag.Bag(feature_bag) as bag:
            for topic, msg, _t in bag.read_messages(topics=["/feature_tracker/feature"]):
                by_name = {c.name: c for c in msg.channels}
                channel_type = type(msg.channels[0])
                rebuilt = type(msg)()
                rebuilt.header = msg.header
                rebuilt.points = msg.points
                for role in ROLES:
                    c = channel_type()
                    c.name = ""
                    c.values = list(by_name[role].values)
                    rebuilt.channels.append(c)
                out.write(topic, rebuilt, msg.header.stamp)
                n_features += 1
        with rosbag.Bag(sensor_bag) as bag:
            for topic, msg, _t in bag.read_messages(topics=["/imu0"]):
                out.write(topic, msg, msg.header.stamp)
                n_imu += 1
    print(f"{n_features} feature messages in the original's layout, {n_imu} IMU samples")
    if n_features == 0 or n_imu == 0:
        sys.exit(1)


if __name__ == "__main__":
    main()
