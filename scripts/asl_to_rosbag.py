#!/usr/bin/env python3
"""Convert an EuRoC ASL folder (mav0/cam0 + mav0/imu0) into a ROS 1 bag like the EuRoC bags.

    asl_to_rosbag.py <sequence folder holding mav0/> <out.bag> [--cam-topic /cam0/image_raw]
                     [--imu-topic /imu0] [--max-seconds S]

Topics: /cam0/image_raw (sensor_msgs/Image, mono8, frame_id cam0) and /imu0 (sensor_msgs/Imu,
frame_id imu4 as in EuRoC; orientation unknown: covariance[0] = -1), written in time order with the
bag time equal to the header stamp. Uses the pure-Python `rosbags` package (in the project's venv),
so no ROS installation is needed.
"""
import argparse
import csv
import heapq
import pathlib
import sys

import numpy as np


def read_rows(path):
    """Rows of an EuRoC csv without its '#' header."""
    with open(path, newline="") as f:
        for lineno, row in enumerate(csv.reader(f), start=1):
            if not row or row[0].startswith("#"):
                continue
            yield lineno, row


def decode_png(path):
    """8-bit greyscale PNG -> (height, width, bytes)."""
    from PIL import Image as PilImage  # pillow, in the venv with matplotlib

    with PilImage.open(path) as im:
        if im.mode != "L":
            raise ValueError(f"{path}: expected an 8-bit greyscale (mono8) image, got mode {im.mode}")
        return im.height, im.width, im.tobytes()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sequence", help="folder holding mav0/")
    ap.add_argument("bag", help="output .bag")
    ap.add_argument("--cam-topic", default="/cam0/image_raw")
    ap.add_argument("--imu-topic", default="/imu0")
    ap.add_argument("--max-seconds", type=float, default=0.0, help="only the first S seconds")
    args = ap.parse_args(argv)

    try:
        from rosbags.rosbag1 import Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        print("asl_to_rosbag: the 'rosbags' package is missing (run scripts/install_deps.sh and "
              "use build/venv/bin/python)", file=sys.stderr)
        return 1

    mav0 = pathlib.Path(args.sequence) / "mav0"
    cam_csv, imu_csv = mav0 / "cam0" / "data.csv", mav0 / "imu0" / "data.csv"
    for p in (cam_csv, imu_csv):
        if not p.is_file():
            print(f"asl_to_rosbag: {p} does not exist", file=sys.stderr)
            return 1

    def images():
        for lineno, row in read_rows(cam_csv):
            if len(row) < 2:
                raise ValueError(f"{cam_csv}:{lineno}: expected 'timestamp,filename'")
            yield int(row[0]), 0, ("image", row[1].strip())

    def imus():
        for lineno, row in read_rows(imu_csv):
            if len(row) < 7:
                raise ValueError(f"{imu_csv}:{lineno}: expected 7 columns")
            yield int(row[0]), 1, ("imu", [float(v) for v in row[1:7]])

    ts = get_typestore(Stores.ROS1_NOETIC)
    Image = ts.types["sensor_msgs/msg/Image"]
    Imu = ts.types["sensor_msgs/msg/Imu"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    Quaternion = ts.types["geometry_msgs/msg/Quaternion"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    no_cov = np.zeros(9, dtype=np.float64)
    unknown_cov = no_cov.copy()
    unknown_cov[0] = -1.0

    out = pathlib.Path(args.bag)
    if out.exists():
        out.unlink()
    counts = {"image": 0, "imu": 0}
    first = None
    with Writer(out) as writer:
        cam_conn = writer.add_connection(args.cam_topic, Image.__msgtype__, typestore=ts)
        imu_conn = writer.add_connection(args.imu_topic, Imu.__msgtype__, typestore=ts)
        for t_ns, _, (kind, payload) in heapq.merge(images(), imus()):
            first = t_ns if first is None else first
            if args.max_seconds > 0 and t_ns - first > args.max_seconds * 1e9:
                break
            stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
            if kind == "image":
                h, w, data = decode_png(mav0 / "cam0" / "data" / payload)
                msg = Image(header=Header(seq=counts["image"], stamp=stamp, frame_id="cam0"),
                            height=h, width=w, encoding="mono8", is_bigendian=0, step=w,
                            data=np.frombuffer(data, dtype=np.uint8))
                writer.write(cam_conn, t_ns, ts.serialize_ros1(msg, Image.__msgtype__))
            else:
                g, a = payload[0:3], payload[3:6]
                msg = Imu(header=Header(seq=counts["imu"], stamp=stamp, frame_id="imu4"),
                          orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=0.0),
                          orientation_covariance=unknown_cov,
                          angular_velocity=Vector3(x=g[0], y=g[1], z=g[2]),
                          angular_velocity_covariance=no_cov,
                          linear_acceleration=Vector3(x=a[0], y=a[1], z=a[2]),
                          linear_acceleration_covariance=no_cov)
                writer.write(imu_conn, t_ns, ts.serialize_ros1(msg, Imu.__msgtype__))
            counts[kind] += 1
    print(f"asl_to_rosbag: {out}: {counts['image']} images on {args.cam_topic}, "
          f"{counts['imu']} IMU messages on {args.imu_topic}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except ValueError as e:
        print(f"asl_to_rosbag: error: {e}", file=sys.stderr)
        sys.exit(1)
