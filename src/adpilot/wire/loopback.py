"""The closed loop over loopback TCP, measured against the simulator: ``adpilot autopilot`` ↔ ``adpilot sil``.

:func:`closed_loop` starts ``adpilot sil`` (rudder from an external autopilot) and
``adpilot autopilot`` as two processes on 127.0.0.1, plays the chart plotter itself (a third client
of the sil that sends one APB when the ship's clock, read from its RMC, passes ``step_at_s``), lets
the run finish, and compares the sil's settling time with :func:`adpilot.sim.run` of the same
controller, hull and step. The tests, ``make bench`` and docs/wire.md use it.
"""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from . import nmea

__all__ = ["closed_loop", "keeping_loop", "plotter_step", "simulator_settling", "start", "stop", "wait_port"]


def start(args: list[str], **kw: Any) -> subprocess.Popen:
    """``python -m adpilot ARGS`` as a child process (stdout piped, line by line)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "adpilot", *args],
        stdout=subprocess.PIPE,
        stderr=kw.pop("stderr", subprocess.DEVNULL),
        text=True,
        env=env,
        **kw,
    )


def stop(*procs: subprocess.Popen | None) -> None:
    """Terminate each process still running (killed if it has not ended within 30 s)."""
    for p in procs:
        if p is not None and p.poll() is None:
            p.terminate()
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()


def wait_port(proc: subprocess.Popen, timeout: float = 60.0) -> int:
    """The port a child prints in its ``listening on …:PORT`` line."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        line = proc.stdout.readline()  # type: ignore[union-attr]
        if not line:
            if proc.poll() is not None:
                raise RuntimeError(f"the process ended (status {proc.returncode}) before it listened")
            continue
        if "listening on" in line:
            return int(line.rsplit(":", 1)[1])
    raise TimeoutError("no 'listening on' line")


def plotter_step(port: int, step_at_s: float, heading_deg: float, timeout: float = 600.0) -> float:
    """Be a chart plotter on the sil's bus: one APB to ``heading_deg`` once RMC's clock passes ``step_at_s``.

    Returns the ship time [s] of the RMC after which the APB was sent. Reads until the sil closes.
    """
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    buf = b""
    sent_at = math.nan
    t_end = time.monotonic() + timeout
    try:
        while time.monotonic() < t_end:
            try:
                data = s.recv(65536)
            except TimeoutError:
                break
            if not data:
                break
            buf += data
            *lines, buf = buf.split(b"\n")
            if not math.isnan(sent_at):
                continue
            for ln in lines:
                if b"RMC," not in ln:
                    continue
                msg = nmea.parse(ln)
                hhmmss = ln.split(b",")[1].decode()
                t = int(hhmmss[:2]) * 3600 + int(hhmmss[2:4]) * 60 + float(hhmmss[4:]) - 43200.0
                if t >= step_at_s and isinstance(msg, nmea.CourseOverGround):
                    s.sendall((nmea.apb("GP", math.radians(heading_deg)) + "\r\n").encode())
                    sent_at = t
                    break
    finally:
        s.close()
    return sent_at


def simulator_settling(ship: str, controller: str, step_at_s: float, heading_deg: float, duration_s: float) -> float:
    """Settling time [s] of the same step in the simulator (pid on the hull, rudder ``fast``, ship time scale)."""
    from ..metrics import leg_metrics
    from ..sim import RunSpec, run

    sc = {
        "name": "wire-step",
        "duration_s": duration_s,
        "setpoint": [{"t_s": 0.0, "heading_deg": 0.0}, {"t_s": step_at_s, "heading_deg": heading_deg}],
    }
    spec = RunSpec.from_dict(
        {
            "controller": controller,
            "scenario": sc,
            "rudder": "fast",
            "ship": ship,
            "disturbance": "none",
            "seed": 0,
            "simulation": {"dt_s": 0.01, "time_scale": "ship"},
        }
    )
    return float(leg_metrics(run(spec, "python"))[1]["settling_time_s"])


def closed_loop(
    out: str | Path,
    *,
    ship: str = "paper",
    controller: str = "pid-nomoto",
    speed: str = "max",
    lockstep: bool = True,
    step_at_s: float = 20.0,
    heading_deg: float = 30.0,
    duration_s: float = 120.0,
    timeout_s: float = 600.0,
    wave_filter: str = "none",
) -> dict[str, Any]:
    """Run the loop once; returns the settling times (loop, simulator), their ratio and the order count.

    ``wave_filter`` is the autopilot's (``none`` by default here: the simulator's run it is compared
    with has no filter in calm water).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clock = ["--clock", "heading"] if lockstep or speed == "max" else ["--time-factor", str(float(speed))]
    sil = start(
        [
            "sil",
            "--particulars",
            ship,
            "--controller",
            controller,
            "--rudder-from",
            "external",
            "--speed",
            speed,
            *(["--lockstep"] if lockstep else []),
            "--wait-clients",
            "2",
            "--duration",
            str(duration_s),
            "--nmea",
            "tcp-listen://127.0.0.1:0",
            "--out",
            str(out / "sil"),
            "--quiet",
        ]
    )
    ap = None
    try:
        port = wait_port(sil)
        log = out / "autopilot.jsonl"
        ap = start(
            [
                "autopilot",
                "--particulars",
                ship,
                "--controller",
                controller,
                "--nmea",
                f"tcp://127.0.0.1:{port}",
                "--engage",
                *clock,
                "--watchdog-s",
                "5",
                "--wave-filter",
                wave_filter,
                "--log",
                str(log),
                "--quiet",
            ]
        )
        t0 = time.monotonic()
        sent_at = plotter_step(port, step_at_s, heading_deg, timeout=timeout_s)
        sil.wait(timeout=timeout_s)
        wall = time.monotonic() - t0
    finally:
        stop(ap, sil)
    meta = json.loads((out / "sil" / "metrics.json").read_text())
    legs = meta["legs"]
    if len(legs) < 2:
        raise RuntimeError(f"the APB did not reach the sil (legs: {legs})")
    t_step = float(legs[1]["t_start_s"])
    loop_settle = legs[1]["settling_time_s"]
    sim_settle = simulator_settling(ship, controller, t_step, heading_deg, duration_s)
    orders = [json.loads(x) for x in log.read_text().splitlines() if '"order"' in x]
    sil_meta = json.loads((out / "sil" / "sil.json").read_text())
    return {
        "ship": ship,
        "controller": controller,
        "speed": speed,
        "lockstep": lockstep,
        "apb_after_s": sent_at,
        "step_s": t_step,
        "loop_settling_s": loop_settle,
        "simulator_settling_s": sim_settle,
        "ratio": (loop_settle / sim_settle) if loop_settle and sim_settle else math.nan,
        "orders_logged": len(orders),
        "orders_received": sil_meta["orders_received"],
        "late_orders": sil_meta["late_orders"],
        "wall_s": wall,
        "events": meta["events"],
    }


def keeping_loop(
    out: str | Path,
    *,
    ship: str = "paper",
    sea: str = "ss5",
    duration_s: float = 600.0,
    seed: int = 0,
    timeout_s: float = 900.0,
) -> dict[str, Any]:
    """Course keeping over the wire: ``adpilot sil --disturbance SEA`` and ``adpilot autopilot`` (no sea given).

    The sil serves the ship in the sea with the marine instruments' noise (0.1° on the compass,
    0.05 °/s on the rate) in lockstep; the autopilot runs its defaults (``pid-nomoto``, its
    course-keeping mode behind the honest observer, which estimates the sea from the compass) and
    holds 0°. Returns the leg's steering criterion J (after the first minute, as the simulator
    scores it), J* of the hull in that sea, their ratio, and the run's events.
    """
    from ..experiments.keeping_limit import keeping_limit
    from ..sim import RunSpec

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sil = start(
        ["sil", "--particulars", ship, "--disturbance", sea, "--seed", str(seed), "--rudder-from", "external",
         "--speed", "max", "--lockstep", "--wait-clients", "1", "--duration", str(duration_s),
         "--heading-deg", "0", "--heading-noise-deg", "0.1", "--rate-noise-degps", "0.05",
         "--nmea", "tcp-listen://127.0.0.1:0", "--out", str(out / "sil"), "--quiet"]
    )  # fmt: skip
    ap = None
    try:
        port = wait_port(sil)
        ap = start(
            ["autopilot", "--particulars", ship, "--nmea", f"tcp://127.0.0.1:{port}", "--engage", "--clock",
             "heading", "--heading-deg", "0", "--watchdog-s", "5", "--log", str(out / "autopilot.jsonl"), "--quiet"]
        )  # fmt: skip
        sil.wait(timeout=timeout_s)
    finally:
        stop(ap, sil)
    meta = json.loads((out / "sil" / "metrics.json").read_text())
    leg = meta["legs"][0]
    # J* at the autopilot's control period (its course-keeping law's: 0.05 s in the paper ship's time)
    spec = RunSpec.create("pid-tuned", ship=ship, disturbance=sea, time_scale="ship", rudder="fast", dt_s=0.05)
    limit = keeping_limit(spec.plant(), spec.disturbance, sensors="marine", period_s=spec.dt_s)
    j = float(leg.get("steering_cost", math.nan))
    return {"ship": ship, "sea": sea, "J": j, "J_star": limit["J"], "ratio": j / limit["J"], "events": meta["events"],
            "rudder_rate_rms_degps": leg.get("rudder_rate_rms_degps"),
            "reversals_per_min": leg.get("rudder_reversals_per_min")}  # fmt: skip
