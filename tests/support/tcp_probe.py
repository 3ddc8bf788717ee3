#!/usr/bin/python3
"""TCP probe for the WAN test bed (tests/support/wan_testbed.hpp), bounded in time and size.

  tcp_probe.py serve ADDRESS PORT TIMEOUT_S   accept one connection, read until the peer
                                              closes, answer "peer=ADDR bytes=N", exit
  tcp_probe.py send ADDRESS PORT BYTES TIMEOUT_S
                                              connect, send BYTES, read the answer, print it
                                              and "seconds=S"; exit 1 when it cannot connect
"""
import socket
import sys
import time


def serve(address, port, timeout_s):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind((address, port))
    s.listen(1)
    s.settimeout(timeout_s)
    deadline = time.monotonic() + timeout_s
    c, peer = s.accept()
    n = 0
    while time.monotonic() < deadline:
        c.settimeout(max(0.1, deadline - time.monotonic()))
        b = c.recv(65536)
        if not b:
            break
        n += len(b)
    c.sendall(("peer=%s bytes=%d\n" % (peer[0], n)).encode())
    c.close()
    print("peer=%s bytes=%d" % (peer[0], n), flush=True)


def send(address, port, count, timeout_s):
    start = time.monotonic()
    try:
        c = socket.create_connection((address, port), timeout=timeout_s)
    except OSError as e:
        print("connect failed: %s" % e, flush=True)
        return 1
    c.settimeout(timeout_s)
    chunk = b"x" * 4096
    left = count
    while left > 0:
        left -= c.send(chunk[: min(left, len(chunk))])
    c.shutdown(socket.SHUT_WR)
    answer = c.recv(4096).decode().strip()
    print("%s seconds=%.3f" % (answer, time.monotonic() - start), flush=True)
    return 0


if __name__ == "__main__":
    if sys.argv[1] == "serve":
        serve(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]))
    else:
        sys.exit(send(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])))
