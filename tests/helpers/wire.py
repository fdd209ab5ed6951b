"""A TCP client of the wire tests: reads every line in a thread (kept with its arrival time), sends lines."""

import math
import socket
import threading
import time

from adpilot.wire import nmea


class Peer(threading.Thread):
    """A TCP client of 127.0.0.1:``port``: ``send(line)``; every line read is kept as (arrival time, bytes).

    ``read=False`` never reads (a client that does not read); ``rcvbuf`` sets the receive buffer before
    connecting, so that the window stays small.
    """

    def __init__(self, port: int, read: bool = True, rcvbuf: int | None = None) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket()
        if rcvbuf is not None:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.settimeout(30)
        self.sock.connect(("127.0.0.1", port))
        self.lines: list[tuple[float, bytes]] = []
        self.alive = True
        if read:
            self.start()

    def run(self) -> None:
        buf = b""
        while self.alive:
            try:
                data = self.sock.recv(65536)
            except OSError:
                return
            if not data:
                return
            buf += data
            *lines, buf = buf.split(b"\n")
            now = time.monotonic()
            self.lines += [(now, ln.strip()) for ln in lines]

    def send(self, data: bytes | str) -> None:
        self.sock.sendall(data if isinstance(data, bytes) else (data + "\r\n").encode())

    def messages(self, kind: str, seconds: float = math.inf) -> list:
        """The parsed ``kind`` sentences (e.g. "HDT") read in the last ``seconds``."""
        now = time.monotonic()
        out = []
        for t, ln in list(self.lines):
            if now - t <= seconds and ln[3:6] == kind.encode():
                try:
                    out.append(nmea.parse(ln))
                except nmea.SentenceError:
                    pass
        return out

    def orders(self, since: float = 0.0) -> list[tuple[float, float]]:
        """(arrival time, order [deg, wire sign]) of every ROR read since ``since``."""
        return [
            (t, math.degrees(nmea.parse(ln).order_rad)) for t, ln in list(self.lines) if b"ROR" in ln and t >= since
        ]

    def close(self) -> None:
        self.alive = False
        try:
            self.sock.close()
        except OSError:
            pass
