"""Line-oriented NMEA links (TCP server and client, UDP, serial device) on one non-blocking selector.

Nothing here blocks: every socket is non-blocking, reads take at most :data:`READ_CHUNK` bytes per
link per poll (one flooding peer cannot starve the others or the control loop), a line longer than
:data:`MAX_LINE` is dropped whole (counted as ``too-long``), and each link's output is a bounded
buffer: a peer that does not read loses its oldest sentences (counted as ``dropped-out``) and is
disconnected once it has not read for :data:`STALL_S`. A TCP client reconnects by itself.

Endpoints are written as URLs (:func:`parse_endpoint`)::

    tcp://HOST:PORT          connect to a server (reconnects every ``reconnect_s``)
    tcp-listen://HOST:PORT   accept clients (HOST 127.0.0.1 unless you mean to expose it)
    udp://HOST:PORT          send datagrams there
    udp-listen://HOST:PORT   receive datagrams (and answer the last sender)
    serial:///dev/ttyUSB0?baud=4800   a serial device (or a pty), raw 8N1
"""

from __future__ import annotations

import errno
import os
import selectors
import socket
import time
from collections import Counter, deque
from dataclasses import dataclass
from typing import NamedTuple
from urllib.parse import parse_qs, urlsplit

from ..errors import ConfigError

__all__ = [
    "BAUD_RATES",
    "MAX_LINE",
    "READ_CHUNK",
    "Bus",
    "Endpoint",
    "Link",
    "parse_endpoint",
]

#: A partial line longer than this [bytes] is dropped until its end (NMEA's limit is 82).
MAX_LINE = 256
#: Bytes read from one link per poll.
READ_CHUNK = 65536
#: Bytes queued for one link before its oldest lines are dropped.
MAX_OUT = 65536
#: The kernel's send buffer of a TCP link [bytes]: small, so that a slow reader gets drops, not seconds-old data.
SNDBUF = 32768
#: A peer that has not read for this long [s] while its output overflows is disconnected.
STALL_S = 5.0
#: Serial speeds accepted (NMEA 0183: 4800; "high speed": 38400).
BAUD_RATES = (4800, 9600, 19200, 38400, 57600, 115200)
SCHEMES = ("tcp", "tcp-listen", "udp", "udp-listen", "serial")


class Endpoint(NamedTuple):
    """A parsed endpoint URL (:func:`parse_endpoint`)."""

    scheme: str
    host: str
    port: int
    path: str = ""
    baud: int = 4800

    def __str__(self) -> str:
        if self.scheme == "serial":
            return f"serial://{self.path}?baud={self.baud}"
        return f"{self.scheme}://{self.host}:{self.port}"


def parse_endpoint(text: object, field: str = "--connect") -> Endpoint:
    """An :class:`Endpoint` from its URL, or a one-line :class:`ConfigError` naming ``field``."""
    allowed = (
        "tcp://HOST:PORT, tcp-listen://HOST:PORT, udp://HOST:PORT, udp-listen://HOST:PORT or serial:///dev/X?baud=4800"
    )
    if not isinstance(text, str) or len(text) > 300:
        raise ConfigError(field, text, f"must be {allowed}")
    try:
        u = urlsplit(text)
    except ValueError:
        raise ConfigError(field, text, f"must be {allowed}") from None
    if u.scheme not in SCHEMES:
        raise ConfigError(field, text, f"unknown scheme {u.scheme!r}; must be {allowed}")
    if u.scheme == "serial":
        path = u.path
        if not path.startswith("/"):
            raise ConfigError(field, text, "a serial endpoint needs a device path: serial:///dev/ttyUSB0?baud=4800")
        q = parse_qs(u.query)
        try:
            baud = int(q.get("baud", ["4800"])[0])
        except ValueError:
            baud = -1
        if baud not in BAUD_RATES:
            raise ConfigError(field, text, f"baud must be one of {list(BAUD_RATES)}")
        return Endpoint("serial", "", 0, path, baud)
    try:
        port = u.port
    except ValueError:
        port = None
    if port is None or not 0 <= port <= 65535 or (port == 0 and not u.scheme.endswith("listen")):
        raise ConfigError(field, text, "needs a port in 1..65535 (0 = any free port, for a listener)")
    host = u.hostname or ("127.0.0.1" if u.scheme.endswith("listen") else "")
    if not host:
        raise ConfigError(field, text, "needs a host, e.g. tcp://127.0.0.1:10110")
    return Endpoint(u.scheme, host, port)


@dataclass
class Link:
    """One connection: its reader, its bounded output, its counters."""

    name: str
    kind: str
    fileno: int
    sock: socket.socket | None = None
    fd: int | None = None
    peer: tuple | None = None
    #: Bytes of a partial line; ``None`` while a too-long line is being skipped.
    partial: bytearray | None = None
    out: deque | None = None
    out_bytes: int = 0
    stalled_since: float | None = None
    writable: bool = True

    def __post_init__(self) -> None:
        self.partial = bytearray()
        self.out = deque()


class Bus:
    """Every link of one program on one selector; :meth:`poll` returns the lines read.

    Parameters
    ----------
    reconnect_s : float
        How often a TCP client retries a lost or refused connection [s].
    counters : collections.Counter, optional
        Where the counts go (``rx-lines``, ``too-long``, ``dropped-out``, ``disconnects``, ...).
    """

    def __init__(self, reconnect_s: float = 1.0, counters: Counter | None = None) -> None:
        self.sel = selectors.DefaultSelector()
        self.links: dict[int, Link] = {}
        self.listeners: dict[int, tuple[socket.socket, Endpoint]] = {}
        self.clients: list[tuple[Endpoint, Link | None, float]] = []
        self.udp_out: list[tuple[socket.socket, tuple[str, int]]] = []
        self.reconnect_s = reconnect_s
        self.counters = counters if counters is not None else Counter()
        #: Link events not yet taken (:meth:`take_notes`).
        self.log: list[str] = []
        self._failing: set[str] = set()

    # -- opening ---------------------------------------------------------------------------------------
    def open(self, ep: Endpoint) -> tuple[str, int]:
        """Open ``ep``; returns the bound (host, port) of a listener (useful with port 0)."""
        if ep.scheme == "tcp-listen":
            s = socket.socket(socket.AF_INET6 if ":" in ep.host else socket.AF_INET, socket.SOCK_STREAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((ep.host, ep.port))
            s.listen(16)
            s.setblocking(False)
            self.listeners[s.fileno()] = (s, ep)
            self.sel.register(s, selectors.EVENT_READ, "listen")
            return s.getsockname()[:2]
        if ep.scheme == "udp-listen":
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((ep.host, ep.port))
            s.setblocking(False)
            link = Link(str(ep), "udp-in", s.fileno(), sock=s)
            self.links[s.fileno()] = link
            self.sel.register(s, selectors.EVENT_READ, "udp")
            return s.getsockname()[:2]
        if ep.scheme == "udp":
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            s.setblocking(False)
            self.udp_out.append((s, (ep.host, ep.port)))
            return (ep.host, ep.port)
        if ep.scheme == "tcp":
            self.clients.append((ep, None, 0.0))
            self._reconnect(time.monotonic())
            return (ep.host, ep.port)
        # serial
        import termios
        import tty

        fd = os.open(ep.path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            if os.isatty(fd):
                tty.setraw(fd)
                attrs = termios.tcgetattr(fd)
                speed = getattr(termios, f"B{ep.baud}")
                attrs[4] = attrs[5] = speed
                termios.tcsetattr(fd, termios.TCSANOW, attrs)
        except termios.error:
            pass
        link = Link(str(ep), "serial", fd, fd=fd)
        self.links[fd] = link
        self.sel.register(fd, selectors.EVENT_READ, "link")
        return (ep.path, ep.baud)

    def _reconnect(self, now: float) -> None:
        for i, (ep, link, last) in enumerate(self.clients):
            if link is not None and link.fileno in self.links:
                continue
            if now - last < self.reconnect_s and last != 0.0:
                continue
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.setblocking(False)
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SNDBUF)
            try:
                s.connect((ep.host, ep.port))
            except BlockingIOError:
                pass
            except OSError as exc:
                s.close()
                self.clients[i] = (ep, None, now)
                self.counters["connect-failed"] += 1
                self._failed(str(ep), exc.strerror or str(exc))
                continue
            link = Link(str(ep), "tcp-client", s.fileno(), sock=s, writable=False)
            self.links[s.fileno()] = link
            self.sel.register(s, selectors.EVENT_READ | selectors.EVENT_WRITE, "connecting")
            self.clients[i] = (ep, link, now)

    def _note(self, text: str) -> None:
        self.log.append(text)
        if len(self.log) > 1000:  # nobody is reading them: keep the newest
            del self.log[:500]

    def _failed(self, name: str, why: str) -> None:
        """A failed connect: noted once until the link connects again (the retries are only counted)."""
        if name not in self._failing:
            self._failing.add(name)
            self._note(f"{name}: cannot connect ({why}); retrying every {self.reconnect_s:g} s")

    def take_notes(self) -> list[str]:
        """The link events since the last call (connected, closed and why, cannot connect), oldest first."""
        out, self.log = self.log, []
        return out

    # -- closing ---------------------------------------------------------------------------------------
    def drop(self, link: Link, why: str) -> None:
        """Close ``link`` (counted as a disconnect, with ``why`` in the log)."""
        if self.links.pop(link.fileno, None) is None:
            return
        try:
            self.sel.unregister(link.fileno)
        except (KeyError, ValueError):
            pass
        if link.sock is not None:
            link.sock.close()
        elif link.fd is not None:
            os.close(link.fd)
        self.counters["disconnects"] += 1
        self._note(f"{link.name}: closed ({why})")

    def close(self) -> None:
        """Close every link and listener."""
        for link in list(self.links.values()):
            self.drop(link, "closing")
        for s, _ in self.listeners.values():
            self.sel.unregister(s)
            s.close()
        self.listeners.clear()
        for s, _ in self.udp_out:
            s.close()
        self.udp_out.clear()
        self.sel.close()

    @property
    def connected(self) -> int:
        """Links open now (accepted clients, connected clients, serial devices, UDP listeners)."""
        return sum(1 for lk in self.links.values() if lk.writable or lk.kind == "udp-in")

    # -- reading ---------------------------------------------------------------------------------------
    def _lines(self, link: Link, data: bytes, out: list[tuple[Link, bytes]]) -> None:
        """Split ``data`` into lines of ``link`` (a too-long line is dropped, counted, skipped to its end)."""
        start = 0
        n = len(data)
        partial = link.partial
        while start < n:
            nl = data.find(b"\n", start)
            if nl < 0:
                if partial is not None:
                    partial += data[start:]
                    if len(partial) > MAX_LINE:
                        self.counters["too-long"] += 1
                        link.partial = partial = None
                break
            if partial is None:  # the end of a too-long line: resynchronised
                link.partial = partial = bytearray()
            else:
                if partial:
                    partial += data[start:nl]
                    line = bytes(partial)
                    partial.clear()
                else:
                    line = data[start:nl]
                if len(line) > MAX_LINE:
                    self.counters["too-long"] += 1
                else:
                    out.append((link, line))
            start = nl + 1

    def poll(self, timeout: float) -> list[tuple[Link, bytes]]:
        """Wait at most ``timeout`` [s] for input; return ``(link, line)`` pairs (bytes, CR stripped later)."""
        now = time.monotonic()
        if self.clients:
            self._reconnect(now)
        out: list[tuple[Link, bytes]] = []
        try:
            events = self.sel.select(max(0.0, timeout))
        except InterruptedError:  # pragma: no cover - PEP 475 retries
            events = []
        for key, mask in events:
            what = key.data
            if what == "listen":
                s, ep = self.listeners[key.fd]
                for _ in range(16):
                    try:
                        c, addr = s.accept()
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError as exc:  # e.g. out of file descriptors: keep running
                        self.counters["accept-failed"] += 1
                        self._note(f"{ep}: accept failed ({exc.strerror or exc})")
                        break
                    c.setblocking(False)
                    c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                    c.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SNDBUF)
                    link = Link(f"{addr[0]}:{addr[1]}", "tcp-accepted", c.fileno(), sock=c, peer=addr)
                    self.links[c.fileno()] = link
                    self.sel.register(c, selectors.EVENT_READ, "link")
                    self.counters["accepted"] += 1
                continue
            link = self.links.get(key.fd)
            if link is None:
                continue
            if what == "connecting":
                err = link.sock.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)  # type: ignore[union-attr]
                if err:
                    self.counters["connect-failed"] += 1
                    self.links.pop(link.fileno, None)
                    self.sel.unregister(link.fileno)
                    link.sock.close()  # type: ignore[union-attr]
                    self._failed(link.name, os.strerror(err))
                    continue
                link.writable = True
                self.sel.modify(link.sock, selectors.EVENT_READ, "link")  # type: ignore[arg-type]
                self.counters["connected"] += 1
                self._failing.discard(link.name)
                self._note(f"{link.name}: connected")
                if not mask & selectors.EVENT_READ:
                    continue
            if what == "udp":
                for _ in range(64):
                    try:
                        data, addr = link.sock.recvfrom(READ_CHUNK)  # type: ignore[union-attr]
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:
                        break
                    link.peer = addr
                    if not data.endswith(b"\n"):
                        data += b"\n"
                    self.counters["rx-bytes"] += len(data)
                    link.partial = bytearray()
                    self._lines(link, data, out)
                continue
            try:
                data = link.sock.recv(READ_CHUNK) if link.sock is not None else os.read(link.fd, READ_CHUNK)  # type: ignore[arg-type]
            except (BlockingIOError, InterruptedError):
                continue
            except OSError as exc:
                self.drop(link, exc.strerror or str(exc))
                continue
            if not data:
                if link.kind == "serial":  # a pty whose other end closed: keep the device, count it
                    self.counters["serial-eof"] += 1
                    continue
                self.drop(link, "closed by peer")
                continue
            self.counters["rx-bytes"] += len(data)
            self._lines(link, data, out)
        self.counters["rx-lines"] += len(out)
        return out

    # -- writing ---------------------------------------------------------------------------------------
    def send(self, line: str, to: Link | None = None, exclude: Link | None = None) -> None:
        """Queue ``line`` (CR LF added) to ``to``, or to every link but ``exclude``; flush what can go now."""
        data = (line + "\r\n").encode("ascii")
        targets = [to] if to is not None else [lk for lk in self.links.values() if lk is not exclude]
        for link in targets:
            if not link.writable:
                continue
            if link.kind == "udp-in":
                if link.peer is not None and to is not None:
                    try:
                        link.sock.sendto(data, link.peer)  # type: ignore[union-attr]
                    except OSError:
                        self.counters["dropped-out"] += 1
                continue
            link.out.append(data)  # type: ignore[union-attr]
            link.out_bytes += len(data)
            while link.out_bytes > MAX_OUT and link.out:  # a peer that does not read: its oldest go
                link.out_bytes -= len(link.out.popleft())  # type: ignore[union-attr]
                self.counters["dropped-out"] += 1
            self._flush(link)
        if to is None:
            for s, addr in self.udp_out:
                try:
                    s.sendto(data, addr)
                except OSError:
                    self.counters["dropped-out"] += 1

    def _flush(self, link: Link) -> None:
        out = link.out
        while out:
            buf = out[0]
            try:
                n = link.sock.send(buf) if link.sock is not None else os.write(link.fd, buf)  # type: ignore[arg-type]
            except (BlockingIOError, InterruptedError):
                n = 0
            except OSError as exc:
                if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                    n = 0
                else:
                    self.drop(link, exc.strerror or str(exc))
                    return
            link.out_bytes -= n
            if n < len(buf):
                out[0] = buf[n:]
                now = time.monotonic()
                if link.stalled_since is None:
                    link.stalled_since = now
                elif now - link.stalled_since > STALL_S:
                    self.counters["stalled"] += 1
                    self.drop(link, f"has not read for {STALL_S:g} s")
                return
            out.popleft()
        link.stalled_since = None

    def flush(self) -> None:
        """Try to send what is queued on every link (a stalled peer is dropped after :data:`STALL_S`)."""
        for link in list(self.links.values()):
            if link.out:
                self._flush(link)
