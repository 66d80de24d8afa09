#!/usr/bin/env python3
"""The sd_notify side of deploy/launch.sh's supervision (what systemd does for the units).

    notify_listen.py DIR NAME...

Binds one datagram socket DIR/NAME.sock per service (the launcher starts each service with
NOTIFY_SOCKET pointing at its socket) and touches DIR/NAME.alive for every READY=1 or WATCHDOG=1
a service sends. The launcher compares
NAME.alive's modification time with the watchdog interval. Ends on SIGTERM or when its parent (the
launcher) is gone. Debian's python3 only.
"""
import os
import select
import signal
import socket
import sys


def touch(path):
    with open(path, "a"):
        pass
    os.utime(path, None)


def main():
    if len(sys.argv) < 3:
        print("usage: notify_listen.py DIR NAME...", file=sys.stderr)
        return 2
    directory, names = sys.argv[1], sys.argv[2:]
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    parent = os.getppid()
    socks = {}
    for name in names:
        path = os.path.join(directory, name + ".sock")
        if os.path.exists(path):
            os.unlink(path)
        s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        s.bind(path)
        socks[s] = name
    touch(os.path.join(directory, "listening"))
    while True:
        if os.getppid() != parent:
            return 0
        readable, _, _ = select.select(list(socks), [], [], 0.5)
        for s in readable:
            data = s.recv(4096).decode("utf-8", "replace").split("\n")
            name = socks[s]
            if "READY=1" in data or "WATCHDOG=1" in data:
                touch(os.path.join(directory, name + ".alive"))


if __name__ == "__main__":
    sys.exit(main())
