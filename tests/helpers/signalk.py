"""Find, configure and start a real Signal K server for the tests, on loopback only (docs/wire.md).

The server (npm ``signalk-server``, pinned in the Makefile) is installed by ``make signalk`` into
``.cache/signalk`` (or where ``ADPILOT_SIGNALK`` points). It listens on every interface and has no
setting for that, so it is started with ``sk_loopback.js`` preloaded (every listen bound to
127.0.0.1, every non-loopback connect or datagram refused) and with mDNS, the app store and the
MFD web-app multicast switched off; :func:`non_loopback_sockets` checks what it really opened.
"""

import json
import os
import shutil
import socket
import subprocess
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HELPERS = Path(__file__).resolve().parent
PREFIX = Path(os.environ.get("ADPILOT_SIGNALK", ROOT / ".cache" / "signalk"))
SERVER_DIR = PREFIX / "lib" / "node_modules" / "signalk-server"
PARSER_DIRS = [
    SERVER_DIR / "node_modules" / "@signalk" / "nmea0183-signalk",
    ROOT / ".cache" / "signalk-parser" / "node_modules" / "@signalk" / "nmea0183-signalk",
]


def node() -> str | None:
    return shutil.which("node")


def parser_dir() -> Path | None:
    return next((d for d in PARSER_DIRS if (d / "package.json").exists()), None)


def why_no_server() -> str | None:
    """None if the server can be started here, else why not."""
    if node() is None:
        return "node is not installed"
    if not (SERVER_DIR / "bin" / "signalk-server").exists():
        return f"signalk-server is not installed in {PREFIX} (make signalk installs it; it needs npm and the registry)"
    return None


def sk_parse(lines: list[str]) -> list[dict]:
    """Each line through @signalk/nmea0183-signalk with validateChecksum on."""
    out = subprocess.run(
        [node(), str(HELPERS / "sk_parse.js"), str(parser_dir())],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    return json.loads(out.stdout)


def free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Server:
    """A running server: ``http`` and ``nmea`` ports, ``get(path)``, ``put(path, body)``."""

    def __init__(self, workdir: Path, source_port: int) -> None:
        cfg = workdir / "signalk-config"
        (cfg / "plugin-config-data").mkdir(parents=True, exist_ok=True)
        provider = {
            "type": "providers/simple",
            "options": {
                "type": "NMEA0183",
                "subOptions": {"type": "tcp", "host": "127.0.0.1", "port": source_port, "validateChecksum": True},
            },
        }
        settings = {
            "interfaces": {"mfd_webapp": False, "appstore": False},
            "mdns": False,
            "ssl": False,
            "pipedProviders": [{"id": "sil", "enabled": True, "pipeElements": [provider]}],
        }
        (cfg / "settings.json").write_text(json.dumps(settings))
        # the NMEA 0183 output plugin, with APB (true bearings) for the course API's destination
        (cfg / "plugin-config-data" / "sk-to-nmea0183.json").write_text(
            json.dumps({"enabled": True, "configuration": {"APB-true": True}})
        )
        self.http, self.nmea = free_port(), free_port()
        env = {
            **os.environ,
            "PORT": str(self.http),
            "NMEA0183PORT": str(self.nmea),
            "SIGNALK_DISABLE_SERVER_UPDATES": "1",
            "SCARF_ANALYTICS": "false",
            "DO_NOT_TRACK": "1",
        }
        self.log = workdir / "signalk.log"
        self.proc = subprocess.Popen(
            [node(), "-r", str(HELPERS / "sk_loopback.js"), str(SERVER_DIR / "bin" / "signalk-server"), "-c", str(cfg)],
            env=env,
            stdout=self.log.open("w"),
            stderr=subprocess.STDOUT,
        )

    def url(self, path: str) -> str:
        return f"http://127.0.0.1:{self.http}{path}"

    def get(self, path: str):
        with urllib.request.urlopen(self.url(path), timeout=5) as r:
            return json.loads(r.read())

    def put(self, path: str, body: dict):
        req = urllib.request.Request(
            self.url(path), data=json.dumps(body).encode(), method="PUT", headers={"Content-Type": "application/json"}
        )
        with urllib.request.urlopen(req, timeout=10) as r:
            return json.loads(r.read())

    def wait_value(self, path: str, timeout: float = 90.0):
        """The REST value at ``path`` once the server answers with one."""
        t_end = time.monotonic() + timeout
        last = None
        while time.monotonic() < t_end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"signalk-server exited ({self.proc.returncode}): {self.log.read_text()[-2000:]}")
            try:
                return self.get(path)
            except Exception as exc:  # not up yet, or no value yet
                last = exc
                time.sleep(0.3)
        raise TimeoutError(f"no {path} from signalk-server in {timeout} s ({last})")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(15)


def _inodes(pid: int) -> set[str]:
    out = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            out.add(target[8:-1])
    return out


def non_loopback_sockets(pid: int) -> tuple[list[str], int]:
    """(the local addresses of ``pid``'s TCP/UDP sockets not on loopback, how many sockets were checked)."""
    mine = _inodes(pid)
    bad = []
    checked = 0
    for table in ("tcp", "tcp6", "udp", "udp6"):
        path = Path(f"/proc/{pid}/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            f = line.split()
            if len(f) < 10 or f[9] not in mine:
                continue
            checked += 1
            addr = f[1].split(":")[0]
            if table.endswith("6"):
                loop = addr in ("00000000000000000000000001000000", "0000000000000000FFFF00000100007F")
            else:
                loop = addr.endswith("7F")  # 127.x.x.x, little-endian hex
            if not loop:
                bad.append(f"{table} {f[1]}")
    return bad, checked
