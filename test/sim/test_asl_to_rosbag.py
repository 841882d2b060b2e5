"""scripts/asl_to_rosbag.py on a small generated sequence: the bag reads back with the right
topics, counts, encodings, sizes, pixel data and monotonic stamps equal to the ASL folder's.

Run by ctest as: python -m unittest test_asl_to_rosbag, with VINS_SIM_GENERATE set to the
vins_sim_generate binary. Debian's ROS 1 `rosbag` module, when importable by /usr/bin/python3,
reads the bag too (the check that real ROS tools accept it)."""
import csv
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "asl_to_rosbag.py"


def asl_stamps(path):
    with open(path, newline="") as f:
        return [int(r[0]) for r in csv.reader(f) if r and not r[0].startswith("#")]


class AslToRosbag(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        gen = os.environ.get("VINS_SIM_GENERATE")
        if not gen or not pathlib.Path(gen).exists():
            raise unittest.SkipTest("VINS_SIM_GENERATE does not name the vins_sim_generate binary")
        cls.tmp = pathlib.Path(tempfile.mkdtemp(prefix="vins_bag_test_"))
        cls.seq = cls.tmp / "seq"
        subprocess.run([gen, "--preset", "short", "--out", str(cls.seq), "--duration", "1.0",
                        "--supersampling", "1", "--seed", "3"], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        cls.bag = cls.tmp / "seq.bag"
        out = subprocess.run([sys.executable, str(SCRIPT), str(cls.seq), str(cls.bag)],
                             check=True, capture_output=True, text=True)
        cls.report = out.stdout

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_bag_matches_the_asl_folder(self):
        from rosbags.rosbag1 import Reader
        from rosbags.typesys import Stores, get_typestore
        from PIL import Image

        ts = get_typestore(Stores.ROS1_NOETIC)
        cam = asl_stamps(self.seq / "mav0" / "cam0" / "data.csv")
        imu = asl_stamps(self.seq / "mav0" / "imu0" / "data.csv")
        self.assertEqual(len(cam), 21)
        self.assertEqual(len(imu), 201)
        got = {"/cam0/image_raw": [], "/imu0": []}
        last_t = -1
        with Reader(self.bag) as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
            self.assertEqual(types, {"/cam0/image_raw": "sensor_msgs/msg/Image",
                                     "/imu0": "sensor_msgs/msg/Imu"})
            for conn, t, raw in reader.messages():
                self.assertGreaterEqual(t, last_t, "bag not in time order")
                last_t = t
                msg = ts.deserialize_ros1(raw, conn.msgtype)
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                self.assertEqual(stamp, t, "bag time differs from the header stamp")
                got[conn.topic].append(stamp)
                if conn.topic == "/cam0/image_raw":
                    self.assertEqual(msg.encoding, "mono8")
                    self.assertEqual((msg.width, msg.height, msg.step), (752, 480, 752))
                    if len(got[conn.topic]) == 7:
                        png = self.seq / "mav0" / "cam0" / "data" / f"{stamp}.png"
                        with Image.open(png) as im:
                            self.assertEqual(bytes(msg.data), im.tobytes())
                else:
                    self.assertEqual(msg.orientation_covariance[0], -1.0)
        self.assertEqual(got["/cam0/image_raw"], cam)
        self.assertEqual(got["/imu0"], imu)

    def test_debian_rosbag_reads_it(self):
        probe = subprocess.run(["/usr/bin/python3", "-c", "import rosbag"], capture_output=True)
        if probe.returncode != 0:
            self.skipTest("Debian's python3-rosbag is not installed")
        code = ("import rosbag,sys\n"
                "info=rosbag.Bag(sys.argv[1]).get_type_and_topic_info()\n"
                "print(info.topics['/cam0/image_raw'].message_count, info.topics['/imu0'].message_count,"
                " info.topics['/cam0/image_raw'].msg_type, info.topics['/imu0'].msg_type)\n")
        out = subprocess.run(["/usr/bin/python3", "-c", code, str(self.bag)], check=True,
                             capture_output=True, text=True).stdout.split()
        self.assertEqual(out, ["21", "201", "sensor_msgs/Image", "sensor_msgs/Imu"])

    def test_missing_folder_is_a_clear_error(self):
        out = subprocess.run([sys.executable, str(SCRIPT), str(self.tmp / "nothing"),
                              str(self.tmp / "x.bag")], capture_output=True, text=True)
        self.assertEqual(out.returncode, 1)
        self.assertIn("does not exist", out.stderr)


if __name__ == "__main__":
    unittest.main()
