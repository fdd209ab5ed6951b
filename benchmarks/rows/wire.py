"""The wire's rows: ``adpilot sil`` as fast as it can, and the autopilot's latency over loopback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from adpilot.sim import RunSpec, run

from .common import best_of, row


def _latencies(port: int, n: int, flood_hz: float) -> list[float]:
    """Client-side HDT → ROR round trips [s] to an autopilot on ``port`` (``flood_hz`` junk lines/s beside)."""
    import math
    import socket
    import threading

    from adpilot.wire import nmea

    src = socket.create_connection(("127.0.0.1", port))
    src.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    stop = threading.Event()
    flooder = None
    if flood_hz:
        junk = socket.create_connection(("127.0.0.1", port))
        good = nmea.sentence("II", "XDR", ["C", "19.5", "C", "ENV"])
        line = (good[:-2] + f"{int(good[-2:], 16) ^ 0x55:02X}\r\n").encode()

        def flood() -> None:
            t0, i = time.monotonic(), 0
            while not stop.is_set():
                i += 10
                junk.sendall(line * 10)
                lag = t0 + i / flood_hz - time.monotonic()
                if lag > 0:
                    time.sleep(lag)

        flooder = threading.Thread(target=flood, daemon=True)
        flooder.start()
    out = []
    buf = b""
    hdt = (nmea.hdt("HE", math.radians(40.0)) + "\r\n").encode()
    for _ in range(n):
        t0 = time.perf_counter()
        src.sendall(hdt)
        while b"ROR" not in buf:
            buf += src.recv(4096)
        out.append(time.perf_counter() - t0)
        buf = b""
        time.sleep(0.005)
    stop.set()
    if flooder is not None:
        flooder.join(2)
    src.close()
    return out


def _echo_latencies(n: int) -> list[float]:
    """The same round trip to a bare Python echo over loopback TCP (the transport's own share)."""
    import socket
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def echo() -> None:
        c, _ = srv.accept()
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        while data := c.recv(4096):
            c.sendall(data)

    threading.Thread(target=echo, daemon=True).start()
    s = socket.create_connection(srv.getsockname())
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        s.sendall(b"$HEHDT,40.00,T*1C\r\n")
        s.recv(4096)
        out.append(time.perf_counter() - t0)
        time.sleep(0.005)
    s.close()
    return out


def bench_wire(n: int) -> None:
    """The sil as fast as it can, and the autopilot's heading-to-order latency."""
    from adpilot.wire.loopback import start, wait_port

    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "adpilot", "sil", "--speed", "max", "--duration", "600", "--heading-deg", "30",
             "--nmea", "tcp-listen://127.0.0.1:0", "--out", d, "--quiet"],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        wall = time.perf_counter() - t0
        meta = json.loads((Path(d) / "sil.json").read_text())
    loop_s = meta["wall_s"]
    row("`adpilot sil` as fast as it can, paper hull, `pid-nomoto`, 600 s of ship time (the loop)", loop_s, 600.0,
        "real time", "≥ 100× real time", 600.0 / loop_s >= 100)  # fmt: skip
    row("  the same, the whole command (start-up, writing the results)", wall, 600.0, "real time")
    sc = {"name": "s30", "duration_s": 600.0, "setpoint": [{"t_s": 0.0, "heading_deg": 30.0}]}
    spec = RunSpec.from_dict({"controller": "pid-nomoto", "scenario": sc, "rudder": "fast", "disturbance": "none",
                              "simulation": {"time_scale": "ship"}})  # fmt: skip
    t_ref = best_of(lambda: run(spec, "python"), 2)
    row("  the sil's loop against the same run on the reference engine", loop_s, t_ref, "reference engine")
    proc = start(["autopilot", "--nmea", "tcp-listen://127.0.0.1:0", "--engage", "--heading-deg", "10",
                  "--clock", "heading", "--quiet"])  # fmt: skip
    try:
        port = wait_port(proc)
        _latencies(port, 50, 0)  # warm-up
        echo = np.array(_echo_latencies(n))
        for flood in (0, 10_000):
            lat = np.array(_latencies(port, n, flood))
            p99, e99 = float(np.percentile(lat, 99)), float(np.percentile(echo, 99))
            what = "quiet machine" if not flood else "quiet machine, a 10 kHz junk flood on another link"
            row(f"`adpilot autopilot` HDT in → ROR out, p99 of {n} (p50 {np.median(lat) * 1e3:.2f} ms), {what}", p99,
                e99, "bare echo over loopback, p99", "p99 ≤ 5 ms", p99 <= 5e-3)  # fmt: skip
        # the same with two CPU-bound processes per core beside it (load ≈ 2 per core: a busy machine,
        # the figure a user on a loaded computer sees; the echo is measured under the same load)
        n_burn = 2 * (os.cpu_count() or 1)
        burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n_burn)]
        try:
            time.sleep(0.5)
            echo_l = np.array(_echo_latencies(n))
            lat = np.array(_latencies(port, n, 0))
        finally:
            for b in burners:
                b.kill()
                b.wait()
        p99, e99 = float(np.percentile(lat, 99)), float(np.percentile(echo_l, 99))
        row(f"  the same beside {n_burn} CPU-bound processes on {os.cpu_count()} cores (p50 "
            f"{np.median(lat) * 1e3:.2f} ms)", p99, e99, "bare echo under the same load, p99",
            "p99 ≤ 5 ms", p99 <= 5e-3)  # fmt: skip
    finally:
        proc.terminate()
        proc.wait(30)
