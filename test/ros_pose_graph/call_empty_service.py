#!/usr/bin/python3
"""Calls a std_srvs/Empty service over TCPROS without the std_srvs Python module.

    call_empty_service.py SERVICE [TIMEOUT_S]

Debian's ROS ships the Python message modules of std_msgs only, so `rosservice call` cannot load
std_srvs/Empty. This looks the service up at the master, sends the connection header (md5sum "*")
and an empty request, and exits 0 when the service answered ok, 1 otherwise.
"""
import socket
import struct
import sys
from urllib.parse import urlparse

import rosgraph


def pack_header(fields):
    body = b"".join(struct.pack("<I", len(f)) + f for f in (f"{k}={v}".encode() for k, v in fields.items()))
    return struct.pack("<I", len(body)) + body


def recv_exact(sock, n):
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise ConnectionError("connection closed by the service")
        data += chunk
    return data


def main():
    service = sys.argv[1]
    timeout = float(sys.argv[2]) if len(sys.argv) > 2 else 60.0
    uri = rosgraph.Master("/call_empty_service").lookupService(service)
    u = urlparse(uri)
    with socket.create_connection((u.hostname, u.port), timeout=timeout) as s:
        s.sendall(pack_header({"callerid": "/call_empty_service", "service": service,
                               "md5sum": "*", "persistent": "0"}))
        (n,) = struct.unpack("<I", recv_exact(s, 4))
        header = recv_exact(s, n)
        if b"error=" in header:
            print(f"{service}: {header!r}")
            return 1
        s.sendall(struct.pack("<I", 0))  # the empty request
        ok = recv_exact(s, 1)[0]
        (n,) = struct.unpack("<I", recv_exact(s, 4))
        payload = recv_exact(s, n)
        if ok != 1:
            print(f"{service} failed: {payload.decode(errors='replace')}")
            return 1
    print(f"{service}: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
