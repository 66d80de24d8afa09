#!/usr/bin/python3
"""Sets a qemu guest's CLOCK_REALTIME to its host's over the guest's network (tests/vcan/README.md).

    clock_sync.py serve ADDR PORT          answer time requests on ADDR:PORT (UDP) until SIGTERM
    clock_sync.py step ADDR PORT [N]       step this machine's clock to the server's (root)
    clock_sync.py query ADDR PORT [N]      only print the offset to the server

The guest boots with the clock of qemu's emulated RTC, whole seconds off the host's (up to 1 s),
while every DDS stamp is CLOCK_REALTIME and the stack tolerates 50 ms between two machines'
clocks (the tracker's max_clock_skew_s). On the vehicles chrony does this; here the guest must not
reach any NTP server but its host, and installing Debian's chrony package also starts a system
daemon on the machine that installs it. So this is the NTP on-wire computation, alone: N (default
16) requests, each stamped by the client when sent (t1) and received (t4) and by the server when
received (t2) and sent (t3); of those the one with the shortest round trip (t4 - t1) - (t3 - t2)
gives the offset ((t2 - t1) + (t3 - t4)) / 2, off by at most half that round trip. `step` adds it
to the clock (clock_settime), then measures again and prints the offset left. Output, one line:
"clock_sync: offset +12.345 ms (round trip 0.456 ms, best of 16)". Exit 2 on bad arguments, 1
when no answer came (1 s per request).
"""
import ipaddress
import signal
import socket
import struct
import sys
import time

PACKET = struct.Struct("!qqq")  # t1 (the client's), t2, t3 (the server's), ns of CLOCK_REALTIME


def now():
    return time.clock_gettime_ns(time.CLOCK_REALTIME)


def usage(msg):
    print(f"clock_sync.py: {msg}", file=sys.stderr)
    print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
    sys.exit(2)


def serve(sock):
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    while True:
        data, peer = sock.recvfrom(64)
        t2 = now()
        if len(data) != PACKET.size:
            continue  # not a request: nothing to answer
        t1, _, _ = PACKET.unpack(data)
        sock.sendto(PACKET.pack(t1, t2, now()), peer)


def measure(sock, server, n):
    """(offset_ns, round_trip_ns) of the exchange with the shortest round trip."""
    best = None
    for _ in range(n):
        t1 = now()
        sock.sendto(PACKET.pack(t1, 0, 0), server)
        while True:
            try:
                data, peer = sock.recvfrom(64)
            except socket.timeout:
                data = None
                break
            t4 = now()
            if peer == server and len(data) == PACKET.size and PACKET.unpack(data)[0] == t1:
                break
        if data is None:
            continue
        _, t2, t3 = PACKET.unpack(data)
        rtt = (t4 - t1) - (t3 - t2)
        offset = ((t2 - t1) + (t3 - t4)) // 2
        if best is None or rtt < best[1]:
            best = (offset, rtt)
    if best is None:
        print(f"clock_sync.py: no answer from {server[0]}:{server[1]} to {n} requests", file=sys.stderr)
        sys.exit(1)
    return best


def main(argv):
    if len(argv) < 4 or argv[1] not in ("serve", "step", "query"):
        usage("expected serve|step|query ADDR PORT [N]")
    mode = argv[1]
    try:
        addr = str(ipaddress.IPv4Address(argv[2]))
    except ValueError:
        usage(f"'{argv[2]}' is not an IPv4 address")
    if not argv[3].isdigit() or not 1 <= int(argv[3]) <= 65535:
        usage(f"'{argv[3]}' is not a UDP port (1..65535)")
    port = int(argv[3])
    n = 16
    if len(argv) > 4:
        if not argv[4].isdigit() or not 1 <= int(argv[4]) <= 1000:
            usage(f"'{argv[4]}' is not a request count (1..1000)")
        n = int(argv[4])
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    if mode == "serve":
        sock.bind((addr, port))
        serve(sock)
        return 0
    sock.settimeout(1.0)
    offset, rtt = measure(sock, (addr, port), n)
    line = f"offset {offset / 1e6:+.3f} ms (round trip {rtt / 1e6:.3f} ms, best of {n})"
    if mode == "step":
        time.clock_settime_ns(time.CLOCK_REALTIME, now() + offset)
        left, rtt2 = measure(sock, (addr, port), n)
        line += f", stepped; then offset {left / 1e6:+.3f} ms (round trip {rtt2 / 1e6:.3f} ms)"
    print(f"clock_sync: {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
