"""The floor of the socket round trip: a bare threaded line echo server on loopback.

One thread per connection, ``TCP_NODELAY``, blocking ``recv``; every complete line
``VERB seq ...`` is answered at once by ``ACK seq 0.0 seq`` -- the size of the plant
server's ACK, with no decoding, no checks, no plant and no servo thread. It prints
``listening on HOST:PORT`` and serves until killed. ``bench_socket_rtt.py`` starts it
beside the plant server and measures both in the same run.

    python benchmarks/echo_server.py [--port 0] [--fifo PRIORITY]

``--fifo``: run it SCHED_FIFO at that priority (its connection threads inherit it), as
``bench_socket_rtt.py --fifo`` runs the plant server, so the floor is scheduled alike.
"""

from __future__ import annotations

import argparse
import os
import socket
import threading


def _serve(conn: socket.socket) -> None:
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    buffer = b""
    with conn:
        while True:
            data = conn.recv(65536)
            if not data:
                return
            buffer += data
            while b"\n" in buffer:
                line, buffer = buffer.split(b"\n", 1)
                parts = line.split(b" ", 2)
                seq = parts[1] if len(parts) > 1 else b"0"
                conn.sendall(b"ACK " + seq + b" 0.0 " + seq + b"\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--port", type=int, default=0)
    parser.add_argument("--fifo", type=int, metavar="PRIORITY")
    args = parser.parse_args()
    if args.fifo is not None:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.fifo))
    listener = socket.create_server(("127.0.0.1", args.port))
    host, port = listener.getsockname()[:2]
    print(f"listening on {host}:{port}", flush=True)
    while True:
        conn, _ = listener.accept()
        threading.Thread(target=_serve, args=(conn,), daemon=True).start()


if __name__ == "__main__":
    main()
