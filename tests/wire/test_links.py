"""The other links of the bus: a serial device (a pty stands in for the USB adapter) and UDP, end to end
through ``adpilot autopilot``; and the line reader's edge cases."""

import math
import os
import select
import socket
import time
import tty

from adpilot.wire import nmea
from adpilot.wire.bus import MAX_LINE, Bus, parse_endpoint
from adpilot.wire.loopback import start, wait_port

R = math.radians


def test_the_autopilot_on_a_serial_device(tmp_path):
    """Headings in on a pty, a steering order out. By design rather than by timing: the heading is
    written every 0.1 s until an order that steers arrives (the watchdog's midships orders, sent while
    the process is still starting on a busy machine, are not the answer looked for)."""
    master, slave = os.openpty()
    tty.setraw(slave)  # as the adapter's driver has it: no echo of what is written, no line editing
    path = os.ttyname(slave)
    proc = start(["autopilot", "--nmea", f"serial://{path}?baud=38400", "--engage", "--heading-deg", "0", "--quiet"])
    try:
        buf, steer = b"", None
        t_end = time.monotonic() + 60.0
        while steer is None and time.monotonic() < t_end:
            assert proc.poll() is None
            os.write(master, (nmea.hdt("HE", R(20.0)) + "\r\n").encode())
            r, _, _ = select.select([master], [], [], 0.1)
            if r:
                buf += os.read(master, 4096)
            *done, buf = buf.split(b"\r\n")
            orders = [nmea.parse(ln).order_rad for ln in done if b"ROR" in ln]
            steer = next((o for o in orders if o != 0.0), None)
        assert steer is not None, "no steering order within 60 s"
        assert steer < 0  # 20° to starboard of the course: rudder to port
    finally:
        proc.terminate()
        proc.wait(30)
        os.close(master)
        os.close(slave)


def test_the_autopilot_over_udp(tmp_path):
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(10)
    proc = start(
        [
            "autopilot",
            "--nmea",
            "udp-listen://127.0.0.1:0",
            "--nmea",
            f"udp://127.0.0.1:{rx.getsockname()[1]}",
            "--engage",
            "--heading-deg",
            "0",
            "--quiet",
        ]
    )
    try:
        port = wait_port(proc)
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        data = b""
        for _ in range(20):
            tx.sendto((nmea.hdt("HE", R(-20.0)) + "\r\n").encode(), ("127.0.0.1", port))
            try:
                data, _ = rx.recvfrom(4096)
                break
            except TimeoutError:
                continue
        assert nmea.parse(data).order_rad > 0  # 20° to port of the course: rudder to starboard
    finally:
        proc.terminate()
        proc.wait(30)


def test_lines_split_across_reads_long_lines_and_resync():
    a, b = socket.socketpair()
    bus = Bus()
    bus.open(parse_endpoint("tcp-listen://127.0.0.1:0"))  # (unused: the socketpair is attached below)
    from adpilot.wire.bus import Link

    a.setblocking(False)
    link = Link("pair", "tcp-accepted", a.fileno(), sock=a)
    bus.links[a.fileno()] = link
    bus.sel.register(a, 1, "link")
    got = []
    b.sendall(b"$HEHDT,1")
    got += bus.poll(0.5)
    b.sendall(b"0.0,T*1F\r\n" + b"x" * (MAX_LINE + 10))
    got += bus.poll(0.5)
    b.sendall(b"y" * 1000 + b"\r\n$A\r\n")
    got += bus.poll(0.5)
    assert [ln for _, ln in got] == [b"$HEHDT,10.0,T*1F\r", b"$A\r"]
    assert bus.counters["too-long"] == 1
    b.close()
    bus.poll(0.5)
    assert bus.counters["disconnects"] == 1
    bus.close()
