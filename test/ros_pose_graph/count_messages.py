#!/usr/bin/python3
"""Counts the messages of the given topics until Ctrl-C, then writes {topic: count} as JSON.

    count_messages.py OUT_JSON TOPIC [TOPIC ...]

Any message type (rospy.AnyMsg): Debian ships the Python modules of std_msgs only.
"""
import json
import sys

import rospy


def main():
    out, topics = sys.argv[1], sys.argv[2:]
    rospy.init_node("vins_test_message_counter", anonymous=True)
    counts = {t: 0 for t in topics}

    def make_callback(topic):
        def callback(_msg):
            counts[topic] += 1
        return callback

    for t in topics:
        rospy.Subscriber(t, rospy.AnyMsg, make_callback(t), queue_size=1000)

    def write():
        with open(out, "w") as f:
            json.dump(counts, f, indent=1)

    rospy.on_shutdown(write)
    rospy.Timer(rospy.Duration(1.0), lambda _: write())
    rospy.spin()
    write()


if __name__ == "__main__":
    main()
