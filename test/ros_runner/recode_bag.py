#!/usr/bin/env python3
"""Copy a bag of mono8 images with the images re-encoded, for the bag reader's tests.

    recode_bag.py <in.bag> <out.bag> [--mono16 K]

Image k is written as bgr8, rgb8, bgra8, rgba8 in turn (the grey value in every colour channel,
alpha 255: cv::cvtColor gives the grey back exactly, its weights sum to 1 in fixed point); with
--mono16 K, image K instead as mono16 (which the reader does not take). Everything else is copied
as it is. Uses the pure-Python `rosbags` package (the project's venv).
"""
import argparse
import pathlib
import sys

import numpy as np
from rosbags.rosbag1 import Reader, Writer
from rosbags.typesys import Stores, get_typestore

IMAGE = "sensor_msgs/msg/Image"
COLOUR = [("bgr8", 3), ("rgb8", 3), ("bgra8", 4), ("rgba8", 4)]


def recode(msg, k, mono16, Image):
    grey = np.asarray(msg.data, dtype=np.uint8).reshape(msg.height, msg.step)[:, : msg.width]
    if k == mono16:
        encoding, step = "mono16", 2 * msg.width
        data = (grey.astype("<u2") * 257).tobytes()
    else:
        encoding, channels = COLOUR[k % len(COLOUR)]
        pixels = np.repeat(grey[:, :, None], channels, axis=2)
        if channels == 4:
            pixels[:, :, 3] = 255
        step, data = channels * msg.width, pixels.tobytes()
    return Image(header=msg.header, height=msg.height, width=msg.width, encoding=encoding,
                 is_bigendian=0, step=step, data=np.frombuffer(data, dtype=np.uint8))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("inp")
    ap.add_argument("out")
    ap.add_argument("--mono16", type=int, default=-1, help="this image as mono16")
    args = ap.parse_args()
    ts = get_typestore(Stores.ROS1_NOETIC)
    Image = ts.types[IMAGE]
    out = pathlib.Path(args.out)
    if out.exists():
        out.unlink()
    k = 0
    with Reader(args.inp) as reader, Writer(out) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=ts)
                 for c in reader.connections}
        for conn, t, raw in reader.messages():
            if conn.msgtype == IMAGE:
                msg = ts.deserialize_ros1(raw, IMAGE)
                raw = ts.serialize_ros1(recode(msg, k, args.mono16, Image), IMAGE)
                k += 1
            writer.write(conns[conn.id], t, raw)
    print(f"recode_bag: {out}: {k} images re-encoded")
    return 0


if __name__ == "__main__":
    sys.exit(main())
