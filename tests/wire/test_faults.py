"""Bad input on the wire, against the real programs: malformed sentences, wrong checksums, unknown
talkers, 1 MB lines, a 10 kHz flood, half-open and dropped connections, a client that never reads.
The programs keep running, count what they dropped, never block the loop; the autopilot's watchdog
acts within its documented time and nothing is sent after disengage. Every wait here is bounded."""

import json
import math
import signal
import socket
import struct
import threading
import time

import pytest

from adpilot.wire import nmea
from adpilot.wire.loopback import start, wait_port
from tests.helpers.wire import Peer

R = math.radians
WATCHDOG_S = 0.5


def wait_for(cond, timeout: float, what: str) -> None:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if cond():
            return
        time.sleep(0.01)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture
def autopilot(tmp_path):
    log = tmp_path / "ap.jsonl"
    proc = start(
        [
            "autopilot",
            "--nmea",
            "tcp-listen://127.0.0.1:0",
            "--engage",
            "--heading-deg",
            "10",
            "--watchdog-s",
            str(WATCHDOG_S),
            "--accept-talkers",
            "HE,TI,RC,GP",
            "--log",
            str(log),
            "--quiet",
        ],
        stderr=__import__("subprocess").PIPE,
    )
    port = wait_port(proc)
    yield proc, port, log
    if proc.poll() is None:
        proc.terminate()
        proc.wait(30)


def test_junk_floods_and_huge_lines_do_not_stop_the_autopilot(autopilot):
    proc, port, _log = autopilot
    src = Peer(port)
    junk = Peer(port, read=False)
    corpus = [
        b"$HEHDT,10.0,T*00\r\n",  # wrong checksum
        b"$HEHDT,10.0,T\r\n",  # no checksum
        (nmea.hdt("XX", R(50)) + "\r\n").encode(),  # a talker not accepted
        (nmea.sentence("HE", "HDT", ["abc", "T"]) + "\r\n").encode(),  # malformed field
        b"\x00\xff\xfe garbage\r\n",
        b"$" + b"9" * (1 << 20) + b"\r\n",  # a 1 MB line
        b"\r\n\r\n",
    ]
    for c in corpus:
        junk.send(c)
    # a 10 kHz flood of junk on one connection for 2 s, headings at 20 Hz on another
    stop = threading.Event()

    def flood():
        good = nmea.sentence("HE", "XDR", ["C", "19.5", "C", "ENV"])
        line = (good[:-2] + f"{int(good[-2:], 16) ^ 0x55:02X}\r\n").encode()  # a wrong checksum
        t0 = time.monotonic()
        i = 0
        while not stop.is_set():
            i += 1
            due = t0 + i / 10_000
            if due > time.monotonic():
                time.sleep(max(0.0, due - time.monotonic()))
            try:
                junk.send(line * 1)
            except OSError:
                return

    th = threading.Thread(target=flood, daemon=True)
    th.start()
    sent = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.0:
        src.send(nmea.hdt("HE", R(5.0)))
        sent += 1
        time.sleep(0.05)
    stop.set()
    th.join(5)
    # every heading is answered (the controller's period is shorter than the compass's); under the
    # flood on a loaded machine the last answers may still be on their way when the headings stop
    # (one CI run had 38 of 40 at the first look), so wait for them rather than look once
    wait_for(lambda: len(src.orders()) >= sent - 1, 5, "orders for the headings")
    assert proc.poll() is None
    assert len(src.orders()) >= sent - 1
    junk.close()
    src.close()
    proc.terminate()
    out, _err = proc.communicate(timeout=30)
    status = out.strip().splitlines()[-1]
    dropped = json.loads(status.split("dropped ", 1)[1])
    for reason in ("bad-checksum", "no-checksum", "talker", "bad-field", "too-long", "not-nmea"):
        assert dropped.get(reason, 0) >= 1, (reason, dropped, status)
    assert dropped["bad-checksum"] > 10_000, status  # the flood, counted
    assert proc.returncode == 0


def test_watchdog_sends_midships_within_its_time_and_nothing_after_disengage(autopilot):
    proc, port, log = autopilot
    src = Peer(port)
    t_start = time.monotonic()  # (engaged with no heading yet, it may already be sending midships)
    for _ in range(10):
        last_heading = time.monotonic()
        src.send(nmea.hdt("HE", R(40.0)))
        time.sleep(0.02)
    # 30° off course: the rudder is over
    wait_for(lambda: any(o != 0.0 for _, o in src.orders(t_start)), 5, "orders")
    wait_for(lambda: any(o == 0.0 for _, o in src.orders(last_heading)), 5, "midships")
    t_mid = next(t for t, o in src.orders(last_heading) if o == 0.0)
    # never before WATCHDOG_S (a busy machine may delay the process, never hasten it); that it acts
    # within one control period of its time is the in-process test's, on the autopilot's own clock
    # (tests/wire/test_autopilot.py), which no scheduler can move
    assert t_mid - last_heading >= WATCHDOG_S
    assert all(o == 0.0 for _, o in src.orders(t_mid))
    recs = [json.loads(x) for x in log.read_text().splitlines()]
    assert [r["why"] for r in recs].count("watchdog") == 1
    # the heading returns: steering resumes (the clock is read before the heading goes out, so that
    # the answer to it counts however the two processes are scheduled)
    t_back = time.monotonic()
    src.send(nmea.hdt("HE", R(40.0)))
    src.send(nmea.hdt("HE", R(40.0)))
    wait_for(lambda: any(o != 0.0 for _, o in src.orders(t_back)), 5, f"orders again {src.orders(t_mid)[-5:]}")
    # disengage (SIGUSR2): nothing more is sent, headings or not. The autopilot's log says when it
    # took the signal; the orders it sent before are drained for a second before the wire is watched
    proc.send_signal(signal.SIGUSR2)
    wait_for(lambda: '"why": "disengage"' in log.read_text() or '"why":"disengage"' in log.read_text(), 10,
             "the disengage in the log")  # fmt: skip
    time.sleep(1.0)
    t_off = time.monotonic()
    for _ in range(20):
        src.send(nmea.hdt("HE", R(40.0)))
        time.sleep(0.05)
    time.sleep(WATCHDOG_S + 0.3)
    assert src.orders(t_off) == []
    recs = [json.loads(x) for x in log.read_text().splitlines()]
    off = max(i for i, r in enumerate(recs) if r["why"] == "disengage")
    assert not [r for r in recs[off + 1 :] if r["why"] in ("order", "watchdog")]
    assert proc.poll() is None
    # engage again (SIGUSR1): orders resume
    proc.send_signal(signal.SIGUSR1)
    time.sleep(0.2)
    src.send(nmea.hdt("HE", R(40.0)))
    wait_for(lambda: src.orders(t_off) != [], 5, "orders after engaging again")
    src.close()


def test_half_open_dropped_and_reset_connections(autopilot):
    proc, port, _ = autopilot
    silent = Peer(port, read=False)  # connects and never sends nor reads
    for _ in range(20):  # connections dropped at once, some with a reset
        s = socket.create_connection(("127.0.0.1", port), timeout=5)
        s.sendall(b"$HEHDT,1")  # half a sentence
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        s.close()
    src = Peer(port)
    for _ in range(5):
        src.send(nmea.hdt("HE", R(20.0)))
        time.sleep(0.05)
    wait_for(lambda: len(src.orders()) >= 4, 5, "orders after the dropped connections")
    assert proc.poll() is None
    silent.close()
    src.close()


def test_the_autopilot_reconnects_to_a_source_that_comes_and_goes(tmp_path):
    lst = socket.socket()
    lst.bind(("127.0.0.1", 0))
    port = lst.getsockname()[1]
    lst.close()  # nothing listens yet
    proc = start(
        [
            "autopilot",
            "--nmea",
            f"tcp://127.0.0.1:{port}",
            "--engage",
            "--heading-deg",
            "0",
            "--quiet",
            "--reconnect-s",
            "0.2",
            "--watchdog-s",
            "0.5",
        ]
    )
    try:
        time.sleep(0.5)
        for _round in range(2):
            srv = socket.socket()
            srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            srv.bind(("127.0.0.1", port))
            srv.listen(1)
            srv.settimeout(10)
            conn, _ = srv.accept()
            conn.settimeout(5)
            conn.sendall((nmea.hdt("HE", R(10.0)) + "\r\n").encode())
            data = b""
            while b"ROR" not in data:
                data += conn.recv(4096)
            conn.close()  # the source goes away; the autopilot must come back
            srv.close()
            assert proc.poll() is None
    finally:
        proc.terminate()
        proc.wait(30)


def test_the_sil_survives_a_client_that_never_reads_and_a_flood(tmp_path):
    proc = start(
        [
            "sil",
            "--nmea",
            "tcp-listen://127.0.0.1:0",
            "--speed",
            "25",
            "--duration",
            "200",
            "--quiet",
            "--heading-deg",
            "30",
            "--sensor-period",
            "0.01",
            "--out",
            str(tmp_path / "sil"),
        ]
    )
    port = wait_port(proc)
    lazy = Peer(port, read=False, rcvbuf=4096)
    good = Peer(port)
    junk = Peer(port, read=False)
    t_end = time.monotonic() + 3
    n = 0
    while time.monotonic() < t_end:
        try:
            junk.send(b"$GPAPB,garbage*00\r\n" * 50 + b"$" + b"x" * 5000 + b"\r\n")
        except OSError:
            break
        n += 1
        time.sleep(0.005)
    proc.wait(60)
    assert proc.returncode == 0
    meta = json.loads((tmp_path / "sil" / "sil.json").read_text())
    # ship time kept pace with the wall clock (the loop never blocked on the lazy client)
    assert meta["ship_s"] == pytest.approx(200.0) and meta["real_time_factor"] == pytest.approx(25.0, rel=0.1)
    # the lazy client is stalled; the junk one never reads either, and on a loaded machine it stalls too
    assert meta["bus"].get("dropped-out", 0) > 0 and meta["bus"].get("stalled", 0) in (1, 2), meta["bus"]
    assert meta["ship"]["bad-checksum"] > 1000 and meta["bus"]["too-long"] >= 1
    # the good client read to the end
    hdt = [ln for _, ln in good.lines if b"HDT" in ln]
    assert len(hdt) > 19_000
    metrics = json.loads((tmp_path / "sil" / "metrics.json").read_text())
    assert metrics["legs"][0]["setpoint_deg"] == pytest.approx(30.0)  # the junk APBs changed nothing
    for p in (lazy, good, junk):
        p.close()
