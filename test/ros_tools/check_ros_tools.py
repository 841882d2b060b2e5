#!/usr/bin/python3
"""The ROS shell tools against the running nodes: every message type they publish decodes in
`rostopic echo`, and `rosservice call` works on every service they offer.

    check_ros_tools.py [--wait S] [--service NAME ...] NODE [NODE ...]
    (ROS_MASTER_URI names the nodes' master; --wait: up to S seconds for every NODE to publish
    and every --service to be offered)

The topics and their types come from the master, so a type a node starts publishing later is
checked too (and fails until SAMPLES has a message of it). For each type, a sample message is
published with `rostopic pub -l` on /vins_tools_check/<the node's topic> (the nodes' own topics
stay quiet without sensor data, and a check message there would reach the nodes' subscribers)
and read back with `rostopic echo -n 1`; the echoed fields must equal the sample's. The pose
graph's latched path, which the node publishes at start, is echoed from its own topic. Every
service of the nodes is called with `rosservice call` (of the roscpp logger services, which every
node has, one of each type; ~set_logger_level only with `rosservice args`, see SERVICE_ARGS).
Exit code 0 when all of it works; the output names the Debian package of a type that cannot be
loaded.
"""
import argparse
import importlib
import math
import signal
import subprocess
import sys
import time

import rosgraph
import yaml

#: One message of each type the nodes publish (rostopic pub's YAML, as a dict).
SAMPLES = {
    "nav_msgs/Odometry": {
        "header": {"frame_id": "world"},
        "child_frame_id": "body",
        "pose": {"pose": {"position": {"x": 1.25, "y": -2.5, "z": 0.75},
                          "orientation": {"x": 0.0, "y": 0.0, "z": 0.6, "w": 0.8}}},
        "twist": {"twist": {"linear": {"x": 0.5, "y": 0.0, "z": -0.25}}},
    },
    "nav_msgs/Path": {
        "header": {"frame_id": "world"},
        "poses": [
            {"header": {"frame_id": "world"},
             "pose": {"position": {"x": 1.25, "y": 0.0, "z": 0.0}, "orientation": {"w": 1.0}}},
            {"header": {"frame_id": "world"},
             "pose": {"position": {"x": 2.5, "y": 1.0, "z": 0.0}, "orientation": {"w": 1.0}}},
        ],
    },
    "sensor_msgs/PointCloud": {
        "header": {"frame_id": "world"},
        "points": [{"x": 1.0, "y": 2.0, "z": 3.0}, {"x": -1.0, "y": 0.5, "z": 4.0}],
        "channels": [{"name": "velocity_x", "values": [0.5, -0.25]}],
    },
    "sensor_msgs/Image": {
        "header": {"frame_id": "camera"},
        "height": 2, "width": 3, "encoding": "mono8", "is_bigendian": 0, "step": 3,
        "data": [7, 8, 9, 10, 11, 12],
    },
    "visualization_msgs/Marker": {
        "header": {"frame_id": "world"},
        "ns": "vins_tools_check", "id": 7, "type": 4, "action": 0,
        "pose": {"orientation": {"w": 1.0}},
        "scale": {"x": 0.1, "y": 0.0, "z": 0.0},
        "color": {"r": 1.0, "g": 0.5, "b": 0.0, "a": 1.0},
        "points": [{"x": 1.0, "y": 0.0, "z": 0.0}, {"x": 2.0, "y": 0.5, "z": 0.0}],
    },
    "visualization_msgs/MarkerArray": {
        "markers": [
            {"header": {"frame_id": "world"}, "ns": "vins_tools_check", "id": 3, "type": 5,
             "pose": {"orientation": {"w": 1.0}}, "points": [{"x": 0.5, "y": 0.0, "z": 0.0}]},
        ],
    },
    "std_msgs/Bool": {"data": True},
    "tf2_msgs/TFMessage": {
        "transforms": [
            {"header": {"frame_id": "world"}, "child_frame_id": "body",
             "transform": {"translation": {"x": 1.5, "y": 0.0, "z": -0.5},
                           "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}},
        ],
    },
}
#: The arguments of `rosservice call` for each service type the nodes offer; None: not called,
#: only `rosservice args` (which loads the service class): on Debian 12 a roscpp node, Debian's own
#: rosout too, dies of SIGSEGV in rosconsole when its ~set_logger_level is called.
SERVICE_ARGS = {
    "std_srvs/Empty": [],
    "roscpp/GetLoggers": [],
    "roscpp/SetLoggerLevel": None,
}
#: rosout is the client libraries' own (rosgraph_msgs, a dependency of rospy), not the nodes'.
SKIPPED_TOPICS = {"/rosout"}
CHECK_NS = "/vins_tools_check"
TIMEOUT_S = 60.0


def debian_package(ros_type: str) -> str:
    """The Debian package holding the Python module of a ROS type: nav_msgs -> python3-nav-msgs."""
    return "python3-" + ros_type.split("/")[0].replace("_", "-")


def differences(got, want, path=""):
    """The fields of @p want that @p got lacks or has with another value."""
    if isinstance(want, dict):
        if not isinstance(got, dict):
            return [f"{path or '.'}: {got!r} is not a message"]
        out = []
        for k, v in want.items():
            if k not in got:
                out.append(f"{path}.{k}: missing")
            else:
                out += differences(got[k], v, f"{path}.{k}")
        return out
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return [f"{path}: {got!r}, want {want!r}"]
        return [d for i, (g, w) in enumerate(zip(got, want))
                for d in differences(g, w, f"{path}[{i}]")]
    if isinstance(want, float) and isinstance(got, (int, float)) and not isinstance(got, bool):
        close = math.isclose(got, want, rel_tol=0, abs_tol=1e-9)
        return [] if close else [f"{path}: {got}, want {want}"]
    return [] if got == want else [f"{path}: {got!r}, want {want!r}"]


def module_hint(ros_type: str, kind: str) -> str:
    """Why a type may not load: its Python module (kind "msg" or "srv") is not there."""
    pkg, name = ros_type.split("/", 1)
    try:
        getattr(importlib.import_module(f"{pkg}.{kind}"), name)
        return ""
    except (ImportError, AttributeError):
        return f" (no Python module {pkg}.{kind}.{name}: is {debian_package(ros_type)} installed?)"


def parse_echo(out: str):
    """The first message of `rostopic echo` output as a dict, or None."""
    try:
        msg = yaml.safe_load(out.split("\n---")[0])
    except yaml.YAMLError:
        return None
    return msg if isinstance(msg, dict) else None


def echo_once(topic: str, publisher=None):
    """`rostopic echo -n 1 TOPIC`: (the message as a dict or None, the tools' output). Gives up
    early when @p publisher (a Popen) ends before the message came."""
    echo = subprocess.Popen(["rostopic", "echo", "-n", "1", topic], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + TIMEOUT_S
    note = ""
    while echo.poll() is None:
        if publisher is not None and publisher.poll() is not None:
            note = "(the publisher ended first)"
            break
        if time.monotonic() > deadline:
            note = f"(no message within {TIMEOUT_S:.0f} s)"
            break
        time.sleep(0.1)
    stop(echo)
    out = echo.stdout.read()
    echo.stdout.close()
    msg = parse_echo(out) if echo.returncode == 0 and not note else None
    return msg, f"{out.strip()} {note}".strip()


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def check_topic_type(topic: str, ros_type: str) -> list:
    """Publishes SAMPLES[ros_type] on CHECK_NS + topic and echoes it back; returns the problems."""
    sample = SAMPLES.get(ros_type)
    if sample is None:
        return [f"{topic}: no sample message of {ros_type} in SAMPLES (add one)"]
    check_topic = CHECK_NS + topic
    pub = subprocess.Popen(
        ["rostopic", "pub", "-l", check_topic, ros_type,
         yaml.safe_dump(sample, default_flow_style=True, width=1 << 20).strip()],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        msg, text = echo_once(check_topic, pub)
    finally:
        stop(pub)
        pub_out = pub.stdout.read()
        pub.stdout.close()
    if msg is None:
        return [f"{ros_type}: rostopic echo {check_topic} failed{module_hint(ros_type, 'msg')}:\n"
                f"  echo: {text}\n  pub: {pub_out.strip()}"]
    problems = differences(msg, sample)
    return [f"{ros_type}: echoed message differs: {p}" for p in problems]


def call_service(name: str, srv_type: str) -> list:
    if srv_type not in SERVICE_ARGS:
        return [f"{name}: no call of {srv_type} in SERVICE_ARGS (add one)"]
    call_args = SERVICE_ARGS[srv_type]
    cmd = ["rosservice", "args", name] if call_args is None else ["rosservice", "call", name,
                                                                     *call_args]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return [f"{name} ({srv_type}): {' '.join(cmd[:2])} did not return within {TIMEOUT_S:.0f} s"]
    if r.returncode != 0:
        text = (r.stdout + r.stderr).strip()
        hint = module_hint(srv_type, "srv")
        return [f"{name} ({srv_type}): {' '.join(cmd[:2])} failed{hint}: {text}"]
    return []


def service_type(name: str) -> str:
    """The type the service itself announces (its connection header), or "" when it cannot."""
    try:
        import rosservice  # python3-rosservice, which `rosservice call` needs as well
    except ImportError as e:
        return f"(rosservice missing: is python3-rosservice installed? {e})"
    try:
        return rosservice.get_service_type(name) or ""
    except rosservice.ROSServiceException:
        return ""


def wait_for(master, nodes, services, seconds: float):
    """Waits until every node publishes something and every service is offered; the missing."""
    deadline = time.monotonic() + seconds
    while True:
        try:
            pubs, _, srvs = master.getSystemState()
            publishing = {node for _, who in pubs for node in who}
            missing = [n for n in nodes if n not in publishing]
            missing += [s for s in services if s not in {name for name, _ in srvs}]
        except OSError as e:  # the master is not up yet
            missing = [f"the master ({e})"]
        if not missing or time.monotonic() > deadline:
            return missing
        time.sleep(0.2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("nodes", nargs="+")
    ap.add_argument("--wait", type=float, default=0.0)
    ap.add_argument("--service", action="append", default=[])
    args = ap.parse_args()
    nodes = ["/" + n.lstrip("/") for n in args.nodes]
    master = rosgraph.Master("/vins_tools_check")
    missing = wait_for(master, nodes, args.service, args.wait)
    if missing:
        print(f"FAIL: not up after {args.wait:.0f} s: {', '.join(missing)}")
        return 1
    pubs, _, srvs = master.getSystemState()
    types = dict(master.getTopicTypes())
    topics = sorted(t for t, who in pubs if set(who) & set(nodes) and t not in SKIPPED_TOPICS)
    services = sorted(s for s, who in srvs if set(who) & set(nodes))
    problems = []
    print(f"{len(topics)} topics, {len(set(types[t] for t in topics))} message types, "
          f"{len(services)} services of {' '.join(nodes)}")

    checked = {}
    for topic in topics:
        ros_type = types[topic]
        if ros_type in checked:
            print(f"  {topic:45s} {ros_type:32s} (checked on {checked[ros_type]})")
            continue
        checked[ros_type] = topic
        found = check_topic_type(topic, ros_type)
        problems += found
        print(f"  {topic:45s} {ros_type:32s} {'FAIL' if found else 'echo ok'}")

    # A message the node itself published: the pose graph's latched path.
    if "/pose_graph/pose_graph_path" in topics:
        msg, text = echo_once("/pose_graph/pose_graph_path")
        if msg is None or "poses" not in msg:
            problems.append(f"the pose graph's own path does not decode: {text}")
        else:
            print(f"  /pose_graph/pose_graph_path from the node: {len(msg['poses'])} poses, "
                  f"frame {msg['header']['frame_id']!r}")

    # Every one of the nodes' own services (std_srvs/Empty: ~save_map, ~new_sequence); of the
    # logger services that every roscpp node has, one of each type.
    called = {}
    for name in services:
        srv_type = service_type(name)
        if srv_type.startswith("roscpp/") and srv_type in called:
            print(f"  {name:45s} {srv_type:32s} (called on {called[srv_type]})")
            continue
        called[srv_type] = name
        found = call_service(name, srv_type) if srv_type else [f"{name}: no service type"]
        problems += found
        verb = "args" if SERVICE_ARGS.get(srv_type, []) is None else "call"
        print(f"  {name:45s} {srv_type:32s} {'FAIL' if found else verb + ' ok'}")

    for p in problems:
        print("FAIL:", p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
