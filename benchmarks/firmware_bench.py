"""Firmware benchmark: highest sustainable frame rate with two wires at 115200 baud,
and the speed of the simulated firmware relative to real time.

    PYTHONPATH=src python3 benchmarks/firmware_bench.py [--seconds 10]

Sustainable rate: a firmware build that accepts rates up to 400 Hz
(``make MAX_RATE_HZ=400``) is run at increasing rates with a host answering
every frame with a D command; a rate is sustainable when, over the window,
every tick gives a frame (no seq gap, no OVERRUN flag) and the period error is
under 1 % ("streaming"), and also each D reaches the next frame ("closed loop"). Speed: simulated seconds per
wall second for the stock build at 20 and 100 Hz with the host loop.
"""

from __future__ import annotations

import argparse
import sys
import time
from binascii import crc_hqx
from pathlib import Path

import serial

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from smarig.protocol import FrameReader, SetDuties, SetWatchdog, format_command  # noqa: E402
from smarig.sim.avr import build_firmware  # noqa: E402
from smarig.types import Flags, Frame  # noqa: E402

if "smarig.sim" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("smarig.sim")


def session(elf: Path, hz: int, seconds: float) -> dict:
    port = serial.serial_for_url(f"avrsim://?wires=sma1,sma2&seed=1&elf={elf}", timeout=1.0)
    reader = FrameReader()
    port.write(format_command(SetWatchdog(1000)))
    body = b"R,%d" % hz  # sealed by hand: format_command keeps to protocol v1's 10..100 Hz
    port.write(b"%s*%04X\n" % (body, crc_hqx(body, 0)))
    frames: list[Frame] = []
    acked = False
    t_wall = time.perf_counter()
    t_dev = port.device_time_s
    while port.device_time_s - t_dev < seconds + 0.2:
        for item in reader.feed(port.read(max(1, port.in_waiting))):
            if isinstance(item, Frame):
                if acked:
                    frames.append(item)
                port.write(format_command(SetDuties((item.seq % 256, 100))))
            elif getattr(item, "command", None) == "R":
                acked = True
    wall = time.perf_counter() - t_wall
    dev = port.device_time_s - t_dev
    frames = frames[3:]
    seq_ok = all(b.seq == a.seq + 1 for a, b in zip(frames, frames[1:], strict=False))
    overrun = sum(bool(f.flags & Flags.OVERRUN) for f in frames)
    t = [f.t_ms for f in frames]
    period = (t[-1] - t[0]) / (len(t) - 1) if len(t) > 1 else float("nan")
    echo = sum(b.duties[0] == a.seq % 256 for a, b in zip(frames, frames[1:], strict=False)) / max(
        len(frames) - 1, 1
    )
    err = abs(period - 1000 / hz) / (1000 / hz)
    port.bench.close()
    return {
        "hz": hz,
        "frames": len(frames),
        "seq_ok": seq_ok,
        "overrun": overrun,
        "period_ms": period,
        "period_err": err,
        "echo_next": echo,
        "speed": dev / wall,
        "stream_ok": seq_ok and overrun == 0 and err < 0.01,
        "ok": seq_ok and overrun == 0 and err < 0.01 and echo > 0.99,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per rate")
    args = ap.parse_args()
    stock = build_firmware(2)
    for hz in (20, 100):
        r = session(stock, hz, args.seconds)
        print(
            f"stock firmware {hz:3d} Hz: {r['speed']:.1f}x real time, period {r['period_ms']:.3f} ms "
            f"(error {100 * r['period_err']:.3f} %), sustained={r['ok']}"
        )
    fast = build_firmware(2, max_rate_hz=400)
    best_loop = best_stream = None
    for hz in (100, 110, 125, 150, 175, 200, 225, 250):
        r = session(fast, hz, min(args.seconds, 3.0))
        print(
            f"MAX_RATE_HZ=400 build {hz:3d} Hz: overrun {r['overrun']}, seq ok {r['seq_ok']}, "
            f"period {r['period_ms']:.3f} ms, D echoed in the next frame {100 * r['echo_next']:.0f} %, "
            f"streaming={r['stream_ok']}, closed loop={r['ok']}"
        )
        if r["ok"]:
            best_loop = hz
        if r["stream_ok"]:
            best_stream = hz
    print(
        f"highest sustainable frame rate, two wires, 115200 baud: {best_stream} Hz streaming "
        f"(every tick a frame, no OVERRUN), {best_loop} Hz closed loop (each D in the next frame)"
    )


if __name__ == "__main__":
    main()
