"""A minimal hilbench/1 controller, written from docs/protocol.md alone (stdlib only).

Connects to a plant server, opens a lockstep session, enables the robot, drives the
hand towards the target with a proportional law on the image error for a few
seconds (a VEL and a STEP per period), and says goodbye. Prints one line per
second and the final image error; exits 1 if the server refused anything.

    hil-bench plant --transport socket --port 50123 &
    python examples/minimal_client.py 127.0.0.1 50123
"""

from __future__ import annotations

import math
import socket
import sys
import time

PERIOD_S = 0.02
GAIN_PER_S = 2.0  # mm/s of hand velocity per px of image error (the workcell: ~0.7 px/mm)


class Link:
    """One TCP connection: send a request line, read its reply (skipping pushes)."""

    def __init__(self, host: str, port: int) -> None:
        self.sock = socket.create_connection((host, port), timeout=5.0)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.buffer = b""
        self.seq = 0

    def request(self, verb: str, *fields: object) -> list[str]:
        """Send ``VERB seq t_s FIELDS``; return the reply's tokens (``re`` = our seq)."""
        self.seq += 1
        words = [f if isinstance(f, str) else repr(float(f)) for f in fields]
        parts = [verb, str(self.seq), repr(time.monotonic()), *words]
        self.sock.sendall((" ".join(parts) + "\n").encode("ascii"))
        while True:
            tokens = self.line().split(" ")
            if tokens[0] == "ERR" and tokens[3] == str(self.seq):
                raise RuntimeError(" ".join(tokens[4:]))
            if len(tokens) > 3 and tokens[3] == str(self.seq):
                return tokens
            # anything else: a pushed STATE (re -1) in real time; not ours

    def line(self) -> str:
        while b"\n" not in self.buffer:
            data = self.sock.recv(65536)
            if not data:
                raise ConnectionError("the plant server closed the connection")
            self.buffer += data
        line, self.buffer = self.buffer.split(b"\n", 1)
        return line.decode("ascii")

    def close(self) -> None:
        self.sock.close()


def state_fields(tokens: list[str]) -> dict[str, str]:
    """The ``key=value`` fields of a STATE (``reason=`` takes the rest of the line)."""
    fields: dict[str, str] = {}
    for index, token in enumerate(tokens[4:], start=4):
        key, _, value = token.partition("=")
        if key == "reason":
            fields[key] = " ".join([value, *tokens[index + 1 :]])
            break
        fields[key] = value
    return fields


def pixels(value: str) -> tuple[float, float] | None:
    if value in ("", "-"):
        return None
    u, v = value.split(",")
    return float(u), float(v)


def main(argv: list[str]) -> int:
    host, port = (argv[1], int(argv[2])) if len(argv) == 3 else ("127.0.0.1", 50123)
    duration_s = 6.0
    link = Link(host, port)
    try:
        welcome = link.request("HELLO", "hilbench/1", "lockstep", PERIOD_S)
        max_speed = float(welcome[7])
        link.request("ENABLE")
        error_px = math.nan
        state = state_fields(link.request("STATE?"))
        for k in range(round(duration_s / PERIOD_S)):
            hand, target = pixels(state.get("hand_px", "-")), pixels(state.get("target_px", "-"))
            vx = vy = 0.0
            if hand is not None and target is not None:
                ex, ey = target[0] - hand[0], target[1] - hand[1]
                error_px = math.hypot(ex, ey)
                vx, vy = GAIN_PER_S * ex, GAIN_PER_S * ey  # workcell: image x, y ~ base x, y
                speed = math.hypot(vx, vy)
                if speed > max_speed:
                    vx, vy = vx * max_speed / speed, vy * max_speed / speed
            link.request("VEL", vx, vy, 0.0)
            state = state_fields(link.request("STEP"))
            if k % round(1.0 / PERIOD_S) == 0:
                print(f"t={state['t']} s  error {error_px:.1f} px  status {state['status']}")
        print(f"final image error {error_px:.2f} px")
        link.request("BYE")
    except RuntimeError as refused:
        print(f"refused: {refused}", file=sys.stderr)
        return 1
    finally:
        link.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
