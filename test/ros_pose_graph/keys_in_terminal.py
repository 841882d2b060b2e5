#!/usr/bin/python3
"""Runs a pose_graph node in a pseudo-terminal and types the original's keys into it.

    keys_in_terminal.py LOG COMMAND [ARG ...]

Waits for the node's "type s + Enter" line, types `n` + Enter and `s` + Enter, waits for "a new
sequence starts (key n)" and "saved N keyframes", then sends SIGINT and expects exit code 0
within 10 s (the key reader's thread must not keep the process alive). Everything the node
printed goes to LOG. Exits 1 with a reason on a failed step.
"""
import os
import pty
import select
import signal
import sys
import time


def main():
    log_path, command = sys.argv[1], sys.argv[2:]
    pid, fd = pty.fork()
    if pid == 0:
        os.execvp(command[0], command)
    out = b""

    def wait_for(text, seconds):
        nonlocal out
        deadline = time.monotonic() + seconds
        while text.encode() not in out:
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            ready, _, _ = select.select([fd], [], [], min(left, 0.2))
            if ready:
                try:
                    chunk = os.read(fd, 4096)
                except OSError:
                    return False
                if not chunk:
                    return False
                out += chunk
        return True

    def finish(code, reason=""):
        with open(log_path, "wb") as f:
            f.write(out)
        if reason:
            print("FAIL: " + reason)
        sys.exit(code)

    if not wait_for("type s + Enter", 60):
        os.kill(pid, signal.SIGKILL)
        finish(1, "the node did not announce its keys within 60 s")
    os.write(fd, b"n\n")
    if not wait_for("a new sequence starts (key n)", 10):
        os.kill(pid, signal.SIGKILL)
        finish(1, "the key n did not start a new sequence")
    os.write(fd, b"s\n")
    if not wait_for(" keyframes to ", 60):
        os.kill(pid, signal.SIGKILL)
        finish(1, "the key s did not save the map")
    os.kill(pid, signal.SIGINT)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            wait_for("\0", 0.5)  # what is left to read
            code = os.waitstatus_to_exitcode(status)
            finish(0 if code == 0 else 1, "" if code == 0 else f"exit code {code} after SIGINT")
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            try:
                out += os.read(fd, 4096)
            except OSError:
                pass
    os.kill(pid, signal.SIGKILL)
    finish(1, "the node still ran 10 s after SIGINT")


if __name__ == "__main__":
    main()
