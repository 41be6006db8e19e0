"""A board process that streams ``N`` frames mixed with garbage over a pty, as fast as
the pty takes them, for the reader fuzz (``python fuzzboard.py N SEED``; prints the pty
path, writes, then waits for stdin to close). Garbage: random bytes, corrupted frames
(one byte flipped), overlong runs without newline, truncated lines, and stray E lines."""

from __future__ import annotations

import os
import random
import sys
import tty

from smarig.protocol.lines import format_frame
from smarig.types import Flags, Frame


def chunks(n: int, seed: int):
    rng = random.Random(seed)
    for i in range(n):
        taps = ((rng.randrange(1024), rng.randrange(1024), rng.randrange(1024)),)
        f = format_frame(Frame(i, 50 * i, Flags.PULSE, taps, rng.randrange(1024),
                               rng.randrange(1024), (rng.randrange(256),)))
        r = rng.random()
        if r < 0.05:
            yield bytes(rng.randrange(256) for _ in range(rng.randrange(1, 120)))
        elif r < 0.08:
            b = bytearray(f)
            b[rng.randrange(len(b) - 2)] ^= 1 << rng.randrange(8)
            f = bytes(b)
        elif r < 0.09:
            yield b"x" * rng.randrange(200, 3000)  # no newline: dropped, bounded
        elif r < 0.10:
            f = f[: rng.randrange(1, len(f))]
        yield f


def main() -> None:
    n, seed = int(sys.argv[1]), int(sys.argv[2])
    master, slave = os.openpty()
    tty.setraw(slave)
    print(os.ttyname(slave), flush=True)
    sys.stdin.readline()  # the host has opened the port
    buf = bytearray()
    for c in chunks(n, seed):
        buf += c
        if len(buf) > 16384:
            os.write(master, bytes(buf))
            buf.clear()
    os.write(master, bytes(buf) + b"F,END\r\n")
    sys.stdin.readline()
    os.close(master)


if __name__ == "__main__":
    main()
