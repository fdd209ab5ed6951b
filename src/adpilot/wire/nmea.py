"""NMEA 0183 sentences in and out: framing, checksums, and the sentences a heading autopilot uses.

Reading goes through pynmea2 (framing, checksum, talker and field names); ROR (rudder order), which
pynmea2 does not know, is added to pynmea2's sentence types here (as its documentation shows for new
sentences) and its fields are read here. Writing is done here: a sentence is ``$`` + talker + type +
``,`` + fields + ``*`` + two upper-case hex digits of the XOR of every character between ``$`` and
``*``, at most 82 characters with CR LF (IEC 61162-1 / NMEA 0183 v4).

Everything crossing this module's boundary is SI and radians. The sign conventions are NMEA's:

- heading: degrees true (HDT, HSC, APB, VHW) or magnetic (HDM, HDG), in [0, 360);
- rate of turn (ROT): degrees per minute, negative = bow turning to port; here [rad/s], positive =
  heading increasing (turning to starboard);
- rudder angle (RSA) and order (ROR): degrees, negative = rudder to turn to port. A project rudder
  angle δ turns the ship toward ``rudder_sign·δ`` (the paper's ship has rudder_sign = −1), so its
  wire angle is ``rudder_sign·δ`` (:func:`to_wire_rudder`, :func:`from_wire_rudder`).

Parsing never raises anything but :class:`SentenceError`, whose ``reason`` is one of
:data:`REJECT_REASONS` (what the programs count).
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

import pynmea2

__all__ = [
    "MAX_SENTENCE_CHARS",
    "READ_TYPES",
    "REJECT_REASONS",
    "WRITE_TYPES",
    "CourseOverGround",
    "CrossTrack",
    "Heading",
    "HeadingToSteer",
    "RateOfTurn",
    "RudderAngle",
    "RudderOrder",
    "SentenceError",
    "WaterSpeed",
    "apb",
    "check_talker",
    "checksum",
    "from_wire_rudder",
    "hdg",
    "hdm",
    "hdt",
    "hsc",
    "parse",
    "rmb",
    "rmc",
    "ror",
    "rot",
    "rsa",
    "sentence",
    "to_wire_rudder",
    "vhw",
    "vtg",
    "xte",
]

#: Longest sentence, including ``$`` and CR LF (NMEA 0183).
MAX_SENTENCE_CHARS = 82
#: Why a line was rejected (the counters of :mod:`adpilot.wire.bus` are named after these).
REJECT_REASONS = (
    "empty",
    "not-nmea",
    "too-long",
    "no-checksum",
    "bad-checksum",
    "talker",
    "unsupported",
    "bad-field",
)
#: Sentences this module turns into messages.
READ_TYPES = ("HDT", "HDG", "HDM", "ROT", "RSA", "ROR", "RMC", "VTG", "VHW", "APB", "HSC", "RMB", "XTE")
#: Sentences this module writes.
WRITE_TYPES = ("HDT", "HDG", "HDM", "ROT", "RSA", "ROR", "RMC", "VTG", "VHW", "APB", "HSC", "RMB", "XTE")

_KNOT = 1852.0 / 3600.0  # [m/s]
_TALKER = re.compile(r"^[A-Z][A-Z0-9]$")
_FRAME = re.compile(r"^\$([A-Z][A-Z0-9])([A-Z]{3}),([\x20-\x7e]*)\*([0-9A-Fa-f]{2})$")


class SentenceError(ValueError):
    """A line that is not a usable sentence; ``reason`` is one of :data:`REJECT_REASONS`."""

    def __init__(self, reason: str, detail: str) -> None:
        self.reason = reason
        super().__init__(f"{reason}: {detail}")


if "ROR" not in pynmea2.TalkerSentence.sentence_types:  # pynmea2 has no ROR: defining it registers it there

    class ROR(pynmea2.TalkerSentence):
        """Rudder order (IEC 61162-1): starboard (or single) order, status, port order, status, source."""

        fields = (
            ("Starboard (or single) rudder order", "ror_starboard"),
            ("Starboard status", "ror_starboard_status"),
            ("Port rudder order", "ror_port"),
            ("Port status", "ror_port_status"),
            ("Command source location", "ror_source"),
        )


# -- messages (SI, radians) -------------------------------------------------------------------------


class Heading(NamedTuple):
    """HDT, HDG or HDM: ``heading_rad`` true if ``true`` else magnetic; ``variation_rad`` (east +) if given."""

    talker: str
    heading_rad: float
    true: bool
    variation_rad: float | None = None
    deviation_rad: float = 0.0


class RateOfTurn(NamedTuple):
    """ROT: ``rate_radps`` (positive = heading increasing, to starboard); ``valid`` (status A)."""

    talker: str
    rate_radps: float
    valid: bool


class RudderAngle(NamedTuple):
    """RSA: starboard (or single) and port rudder angles [rad] on the wire's sign (port −), NaN if absent."""

    talker: str
    starboard_rad: float
    starboard_valid: bool
    port_rad: float
    port_valid: bool


class RudderOrder(NamedTuple):
    """ROR: the rudder order [rad] on the wire's sign (port −), ``valid`` (status A), command source."""

    talker: str
    order_rad: float
    valid: bool
    source: str


class HeadingToSteer(NamedTuple):
    """APB (heading to steer to the destination) or HSC (heading steering command) [rad]."""

    talker: str
    kind: str
    heading_rad: float
    true: bool
    valid: bool


class CourseOverGround(NamedTuple):
    """RMC or VTG: course [rad, true] and speed over ground [m/s]; RMC's position [deg] and variation."""

    talker: str
    kind: str
    course_rad: float
    speed_mps: float
    valid: bool
    lat_deg: float = math.nan
    lon_deg: float = math.nan
    variation_rad: float | None = None


class WaterSpeed(NamedTuple):
    """VHW: heading (true, NaN if absent) [rad] and speed through the water [m/s]."""

    talker: str
    heading_rad: float
    speed_mps: float


class CrossTrack(NamedTuple):
    """XTE or RMB: cross-track error [m] (positive: steer right to correct), RMB's bearing to destination."""

    talker: str
    kind: str
    xte_m: float
    valid: bool
    bearing_rad: float = math.nan


Message = Heading | RateOfTurn | RudderAngle | RudderOrder | HeadingToSteer | CourseOverGround | WaterSpeed | CrossTrack


# -- framing ------------------------------------------------------------------------------------------


def checksum(body: str) -> str:
    """The two upper-case hex digits of the XOR of every character of ``body`` (between ``$`` and ``*``)."""
    x = 0
    for ch in body.encode("ascii"):
        x ^= ch
    return f"{x:02X}"


def check_talker(talker: object, field: str = "talker") -> str:
    """``talker`` if it is a two-character talker ID (``HE``, ``AG``, ``II`` …), else a one-line error."""
    from ..errors import ConfigError

    if not isinstance(talker, str) or not _TALKER.match(talker):
        raise ConfigError(field, talker, "must be a two-character NMEA talker ID: a capital letter, then A-Z or 0-9")
    return talker


def sentence(talker: str, kind: str, fields: list[str] | tuple[str, ...]) -> str:
    """One sentence (without CR LF): ``$TTKKK,f1,f2,...*hh``.

    Raises
    ------
    ValueError
        If the talker or type is malformed, a field holds a character NMEA reserves, or the sentence
        would exceed :data:`MAX_SENTENCE_CHARS` with CR LF.
    """
    check_talker(talker)
    if not re.match(r"^[A-Z]{3}$", kind):
        raise ValueError(f"sentence type {kind!r} is not three capital letters")
    body = f"{talker}{kind}," + ",".join(fields)
    if any(c in body for c in "$*!\r\n\\^~") or not body.isascii():
        raise ValueError(f"a field of {kind} holds a reserved or non-ASCII character: {body!r}")
    line = f"${body}*{checksum(body)}"
    if len(line) + 2 > MAX_SENTENCE_CHARS:
        raise ValueError(f"{kind} would be {len(line) + 2} characters with CR LF, more than {MAX_SENTENCE_CHARS}")
    return line


def _num(x: float, decimals: int) -> str:
    """A number field ('' for NaN, which NMEA writes as an empty field)."""
    if not math.isfinite(x):
        return ""
    s = f"{x:.{decimals}f}"
    return s[1:] if s.startswith("-") and float(s) == 0.0 else s  # no "-0.00"


def _deg360(a_rad: float, decimals: int) -> str:
    """An angle [rad] as degrees in [0, 360) with ``decimals`` places (360.0 after rounding becomes 0)."""
    d = math.degrees(a_rad) % 360.0
    s = f"{d:.{decimals}f}"
    return f"{0.0:.{decimals}f}" if float(s) >= 360.0 else s


# -- writers -------------------------------------------------------------------------------------------


def hdt(talker: str, heading_rad: float, decimals: int = 1) -> str:
    """HDT: true heading."""
    return sentence(talker, "HDT", [_deg360(heading_rad, decimals), "T"])


def hdm(talker: str, heading_rad: float, variation_rad: float = 0.0, decimals: int = 1) -> str:
    """HDM: magnetic heading of a true ``heading_rad`` with magnetic ``variation_rad`` (east +)."""
    return sentence(talker, "HDM", [_deg360(heading_rad - variation_rad, decimals), "M"])


def hdg(talker: str, heading_rad: float, variation_rad: float = 0.0, decimals: int = 1) -> str:
    """HDG: magnetic sensor heading (deviation 0) with the variation, of a true ``heading_rad``."""
    var = math.degrees(variation_rad)
    return sentence(
        talker,
        "HDG",
        [_deg360(heading_rad - variation_rad, decimals), "0.0", "E", f"{abs(var):.1f}", "E" if var >= 0 else "W"],
    )


def rot(talker: str, rate_radps: float, valid: bool = True, decimals: int = 2) -> str:
    """ROT: rate of turn in degrees per minute (negative = bow to port)."""
    return sentence(talker, "ROT", [_num(math.degrees(rate_radps) * 60.0, decimals), "A" if valid else "V"])


def rsa(talker: str, starboard_rad: float, port_rad: float = math.nan, decimals: int = 1) -> str:
    """RSA: rudder angle(s) on the wire's sign (port −); ``port_rad`` NaN for a single rudder."""
    sv = "A" if math.isfinite(starboard_rad) else "V"
    pv = "A" if math.isfinite(port_rad) else "V"
    return sentence(
        talker,
        "RSA",
        [_num(math.degrees(starboard_rad), decimals), sv, _num(math.degrees(port_rad), decimals), pv],
    )


def ror(talker: str, order_rad: float, source: str = "B", decimals: int = 2, valid: bool = True) -> str:
    """ROR: rudder order (single rudder, on the wire's sign, port −); ``source``: B bridge, W wing and so on."""
    if source not in ("B", "P", "S", "C", "E", "W", ""):
        raise ValueError(f"ROR command source {source!r} is not one of B P S C E W")
    st = "A" if valid and math.isfinite(order_rad) else "V"
    return sentence(talker, "ROR", [_num(math.degrees(order_rad), decimals), st, "", "V", source])


def hsc(talker: str, heading_rad: float, variation_rad: float | None = None, decimals: int = 1) -> str:
    """HSC: heading steering command, true (and magnetic if the variation is known)."""
    mag = _deg360(heading_rad - variation_rad, decimals) if variation_rad is not None else ""
    return sentence(talker, "HSC", [_deg360(heading_rad, decimals), "T", mag, "M" if mag else ""])


def apb(
    talker: str,
    heading_to_steer_rad: float,
    xte_m: float = 0.0,
    bearing_rad: float | None = None,
    waypoint: str = "DEST",
    valid: bool = True,
    decimals: int = 1,
) -> str:
    """APB: heading to steer to the destination (field 13, true), cross-track error in nautical miles."""
    brg = _deg360(heading_to_steer_rad if bearing_rad is None else bearing_rad, decimals)
    st = "A" if valid else "V"
    return sentence(
        talker,
        "APB",
        [
            st,
            st,
            f"{abs(xte_m) / 1852.0:.3f}",
            "R" if xte_m >= 0 else "L",
            "N",
            "V",
            "V",
            brg,
            "T",
            waypoint,
            brg,
            "T",
            _deg360(heading_to_steer_rad, decimals),
            "T",
            "A" if valid else "V",
        ],
    )


def xte(talker: str, xte_m: float, valid: bool = True) -> str:
    """XTE: cross-track error [m] as nautical miles, direction to steer (R positive)."""
    st = "A" if valid else "V"
    return sentence(talker, "XTE", [st, st, f"{abs(xte_m) / 1852.0:.3f}", "R" if xte_m >= 0 else "L", "N", "A"])


def _latlon(lat_deg: float, lon_deg: float) -> list[str]:
    la, lo = abs(lat_deg), abs(lon_deg)
    lam, lom = (la - int(la)) * 60.0, (lo - int(lo)) * 60.0
    if round(lam, 4) >= 60.0:
        la, lam = int(la) + 1, 0.0
    if round(lom, 4) >= 60.0:
        lo, lom = int(lo) + 1, 0.0
    return [
        f"{int(la):02d}{lam:07.4f}",
        "N" if lat_deg >= 0 else "S",
        f"{int(lo):03d}{lom:07.4f}",
        "E" if lon_deg >= 0 else "W",
    ]


def rmb(talker: str, xte_m: float, lat_deg: float, lon_deg: float, range_m: float, bearing_rad: float) -> str:
    """RMB: recommended minimum navigation information (destination, range [m], bearing true)."""
    return sentence(
        talker,
        "RMB",
        [
            "A",
            f"{abs(xte_m) / 1852.0:.3f}",
            "R" if xte_m >= 0 else "L",
            "ORIG",
            "DEST",
            *_latlon(lat_deg, lon_deg),
            f"{range_m / 1852.0:.3f}",
            _deg360(bearing_rad, 1),
            "",
            "V",
            "A",
        ],
    )


def rmc(
    talker: str,
    t_s: float,
    lat_deg: float,
    lon_deg: float,
    sog_mps: float,
    cog_rad: float,
    variation_rad: float = 0.0,
    date: str = "010126",
) -> str:
    """RMC: UTC time of day ``t_s`` [s since midnight], position, speed [kn] and course over ground."""
    t = t_s % 86400.0
    hh, rem = divmod(t, 3600.0)
    mm, ss = divmod(rem, 60.0)
    ss = math.floor(ss * 100.0) / 100.0
    var = math.degrees(variation_rad)
    return sentence(
        talker,
        "RMC",
        [
            f"{int(hh):02d}{int(mm):02d}{ss:05.2f}",
            "A",
            *_latlon(lat_deg, lon_deg),
            f"{sog_mps / _KNOT:.2f}",
            _deg360(cog_rad, 1),
            date,
            f"{abs(var):.1f}",
            "E" if var >= 0 else "W",
            "A",
        ],
    )


def vtg(talker: str, cog_rad: float, sog_mps: float, variation_rad: float = 0.0) -> str:
    """VTG: course over ground (true and magnetic) and speed (knots, km/h)."""
    return sentence(
        talker,
        "VTG",
        [
            _deg360(cog_rad, 1),
            "T",
            _deg360(cog_rad - variation_rad, 1),
            "M",
            f"{sog_mps / _KNOT:.2f}",
            "N",
            f"{sog_mps * 3.6:.2f}",
            "K",
            "A",
        ],
    )


def vhw(talker: str, heading_rad: float, stw_mps: float, variation_rad: float = 0.0) -> str:
    """VHW: heading (true and magnetic) and speed through the water."""
    return sentence(
        talker,
        "VHW",
        [
            _deg360(heading_rad, 1),
            "T",
            _deg360(heading_rad - variation_rad, 1),
            "M",
            f"{stw_mps / _KNOT:.2f}",
            "N",
            f"{stw_mps * 3.6:.2f}",
            "K",
        ],
    )


def to_wire_rudder(delta_rad: float, rudder_sign: float) -> float:
    """A project rudder angle δ [rad] on the wire's sign (port −): ``rudder_sign·δ``."""
    return rudder_sign * delta_rad


def from_wire_rudder(wire_rad: float, rudder_sign: float) -> float:
    """The project's rudder angle δ [rad] of a wire angle (port −): the inverse of :func:`to_wire_rudder`."""
    return rudder_sign * wire_rad


# -- reader --------------------------------------------------------------------------------------------


def _float(kind: str, name: str, s: str, required: bool = True) -> float:
    if s == "":
        if required:
            raise SentenceError("bad-field", f"{kind} {name} is empty")
        return math.nan
    try:
        x = float(s)
    except ValueError:
        raise SentenceError("bad-field", f"{kind} {name} = {s[:20]!r} is not a number") from None
    if not math.isfinite(x):
        raise SentenceError("bad-field", f"{kind} {name} = {s[:20]!r} is not finite")
    return x


def _angle(kind: str, name: str, s: str, required: bool = True) -> float:
    d = _float(kind, name, s, required)
    if math.isfinite(d) and not -360.0 <= d <= 360.0:
        raise SentenceError("bad-field", f"{kind} {name} = {s[:20]!r} is outside [-360, 360] degrees")
    return math.radians(d)


def _variation(kind: str, value: str, direction: str) -> float | None:
    if value == "":
        return None
    v = _angle(kind, "variation", value)
    if direction not in ("E", "W"):
        raise SentenceError("bad-field", f"{kind} variation direction {direction[:5]!r} is not E or W")
    return v if direction == "E" else -v


def _ror(talker: str, data: list[str]) -> RudderOrder:
    if len(data) < 2:
        raise SentenceError("bad-field", f"ROR has {len(data)} fields, needs at least 2")
    order = _angle("ROR", "starboard order", data[0])
    if abs(order) > math.radians(90.0):
        raise SentenceError("bad-field", f"ROR starboard order = {data[0][:20]!r} is beyond ±90 degrees")
    source = data[4] if len(data) > 4 else ""
    return RudderOrder(talker, order, data[1] == "A", source)


def parse(line: str | bytes, talkers: frozenset[str] | None = None) -> Message:
    """The message of one sentence (checksum required and validated).

    Parameters
    ----------
    line : str or bytes
        One sentence, with or without CR LF.
    talkers : frozenset of str, optional
        Accept only these talker IDs (``None``: any).

    Raises
    ------
    SentenceError
        With ``reason`` in :data:`REJECT_REASONS`.
    """
    if isinstance(line, bytes):
        try:
            line = line.decode("ascii")
        except UnicodeDecodeError:
            raise SentenceError("not-nmea", "non-ASCII bytes") from None
    line = line.strip("\r\n")
    if not line.strip():
        raise SentenceError("empty", "empty line")
    if len(line) + 2 > MAX_SENTENCE_CHARS:
        raise SentenceError("too-long", f"{len(line) + 2} characters with CR LF, more than {MAX_SENTENCE_CHARS}")
    if line[0] != "$":
        raise SentenceError("not-nmea", f"does not start with '$': {line[:20]!r}")
    if "*" not in line:
        raise SentenceError("no-checksum", f"no '*hh' checksum: {line[:20]!r}")
    m = _FRAME.match(line)
    if m is None:
        raise SentenceError("not-nmea", f"not $TTSSS,...*hh: {line[:20]!r}")
    talker, kind, _fields, cs = m.groups()
    body = line[1 : line.rindex("*")]
    if checksum(body) != cs.upper():
        raise SentenceError("bad-checksum", f"checksum {cs} but the sentence sums to {checksum(body)}")
    if talkers is not None and talker not in talkers:
        raise SentenceError("talker", f"talker {talker!r} is not one of {sorted(talkers)}")
    if kind not in READ_TYPES:
        raise SentenceError("unsupported", f"{kind} is not read")
    try:
        msg = pynmea2.parse(line, check=True)
    except pynmea2.ChecksumError as exc:  # pragma: no cover - checked above
        raise SentenceError("bad-checksum", str(exc)) from None
    except (pynmea2.ParseError, ValueError, TypeError, AttributeError) as exc:
        raise SentenceError("bad-field", f"{kind}: {str(exc)[:60]}") from None
    if kind == "ROR":
        return _ror(talker, list(msg.data))
    d = list(msg.data) + [""] * 16
    if kind == "HDT":
        return Heading(talker, _angle(kind, "heading", d[0]), True)
    if kind == "HDM":
        return Heading(talker, _angle(kind, "heading", d[0]), False)
    if kind == "HDG":
        dev = _variation(kind, d[1], d[2]) or 0.0
        return Heading(talker, _angle(kind, "heading", d[0]), False, _variation(kind, d[3], d[4]), dev)
    if kind == "ROT":
        rate = _float(kind, "rate", d[0])
        if abs(rate) > 60.0 * 360.0:
            raise SentenceError("bad-field", f"ROT rate = {d[0][:20]!r} °/min is beyond a turn per second")
        return RateOfTurn(talker, math.radians(rate / 60.0), d[1] == "A")
    if kind == "RSA":
        s = _angle(kind, "starboard", d[0], required=False)
        p = _angle(kind, "port", d[2], required=False)
        return RudderAngle(talker, s, d[1] == "A" and math.isfinite(s), p, d[3] == "A" and math.isfinite(p))
    if kind == "APB":
        valid = d[0] == "A" and d[1] == "A" and (d[14] in ("", "A", "D"))
        h = d[12] or d[10]
        ref = d[13] if d[12] else d[11]
        return HeadingToSteer(talker, "APB", _angle(kind, "heading to steer", h), ref != "M", valid)
    if kind == "HSC":
        if d[0]:
            return HeadingToSteer(talker, "HSC", _angle(kind, "heading true", d[0]), True, True)
        return HeadingToSteer(talker, "HSC", _angle(kind, "heading magnetic", d[2]), False, True)
    if kind == "RMC":
        sog = _float(kind, "speed", d[6], required=False)
        cog = _angle(kind, "course", d[7], required=False)
        try:
            lat, lon = float(msg.latitude), float(msg.longitude)
        except (ValueError, TypeError, AttributeError):
            lat = lon = math.nan
        return CourseOverGround(talker, "RMC", cog, sog * _KNOT, d[1] == "A", lat, lon, _variation(kind, d[9], d[10]))
    if kind == "VTG":
        sog = _float(kind, "speed", d[4], required=False)
        if not math.isfinite(sog):
            sog = _float(kind, "speed km/h", d[6], required=False) / 3.6
        else:
            sog *= _KNOT
        return CourseOverGround(talker, "VTG", _angle(kind, "course", d[0], required=False), sog, d[8] != "N")
    if kind == "VHW":
        stw = _float(kind, "speed", d[4], required=False)
        if not math.isfinite(stw):
            stw = _float(kind, "speed km/h", d[6], required=False) / 3.6
        else:
            stw *= _KNOT
        return WaterSpeed(talker, _angle(kind, "heading", d[0], required=False), stw)
    if kind == "XTE":
        x = _float(kind, "cross-track error", d[2]) * (1852.0 if d[4] in ("N", "") else 1000.0)
        return CrossTrack(talker, "XTE", x if d[3] != "L" else -x, d[0] == "A" and d[1] == "A")
    # RMB
    x = _float(kind, "cross-track error", d[1], required=False) * 1852.0
    return CrossTrack(
        talker, "RMB", x if d[2] != "L" else -x, d[0] == "A", _angle(kind, "bearing", d[10], required=False)
    )
