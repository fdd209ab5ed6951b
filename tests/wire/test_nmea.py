"""The NMEA 0183 codec: checksums against pynmea2 and a published sentence, every writer read back by
pynmea2 (checksum checked) and by our reader, the sign conventions, and every reject reason."""

import math

import pynmea2
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adpilot.errors import ConfigError
from adpilot.wire import nmea

# Published examples (NMEA 0183 references; the checksums are the documents', not computed here).
PUBLISHED = [
    "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A",
    "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47",
    "$GPAPB,A,A,0.10,R,N,V,V,011,M,DEST,011,M,011,M*3C",
]


def writers():
    """One sentence of every writer, with values that exercise signs, wrap-around and rounding."""
    r = math.radians
    return {
        "HDT": nmea.hdt("HE", r(359.996), 2),
        "HDM": nmea.hdm("HC", r(10.0), r(-3.0)),
        "HDG": nmea.hdg("HC", r(123.4), r(2.5)),
        "ROT": nmea.rot("TI", r(-1.25)),
        "RSA": nmea.rsa("RC", r(-12.3)),
        "ROR": nmea.ror("AP", r(7.25)),
        "RMC": nmea.rmc("GP", 45296.789, -33.8688, 151.2093, 4.5, r(271.0), r(12.0)),
        "VTG": nmea.vtg("GP", r(45.0), 3.2, r(-4.0)),
        "VHW": nmea.vhw("VW", r(90.0), 5.0, r(1.0)),
        "APB": nmea.apb("GP", r(30.0), xte_m=-150.0),
        "HSC": nmea.hsc("GP", r(200.0), r(-2.0)),
        "RMB": nmea.rmb("GP", 40.0, 60.5, -0.25, 3000.0, r(15.0)),
        "XTE": nmea.xte("GP", 250.0),
    }


def test_checksum_matches_the_published_sentences_and_pynmea2():
    for s in PUBLISHED:
        body, cs = s[1:].split("*")
        assert nmea.checksum(body) == cs
        assert pynmea2.NMEASentence.checksum(body) == int(cs, 16)


@settings(max_examples=200, deadline=None)
@given(
    st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=126, blacklist_characters="$*!\\^~"), max_size=70)
)
def test_checksum_is_pynmea2s_on_any_body(body):
    assert int(nmea.checksum(body), 16) == pynmea2.NMEASentence.checksum(body)


def test_published_sentences_are_read():
    rmc = nmea.parse(PUBLISHED[0])
    assert rmc.lat_deg == pytest.approx(48 + 7.038 / 60) and rmc.lon_deg == pytest.approx(11 + 31.0 / 60)
    assert rmc.speed_mps == pytest.approx(22.4 * 1852 / 3600) and math.degrees(rmc.course_rad) == pytest.approx(84.4)
    assert math.degrees(rmc.variation_rad) == pytest.approx(-3.1)
    with pytest.raises(nmea.SentenceError, match="GGA is not read"):  # valid, but not an autopilot's
        nmea.parse(PUBLISHED[1])
    apb = nmea.parse(PUBLISHED[2])
    assert math.degrees(apb.heading_rad) == pytest.approx(11.0) and not apb.true and apb.valid


@pytest.mark.parametrize("kind", sorted(writers()))
def test_every_written_sentence_is_valid_nmea_and_reads_back(kind):
    s = writers()[kind]
    assert len(s) + 2 <= nmea.MAX_SENTENCE_CHARS
    assert s.startswith("$") and s[-3] == "*"
    msg = pynmea2.parse(s, check=True)  # (ROR: the type adpilot.wire.nmea adds to pynmea2)
    assert msg.sentence_type == kind
    nmea.parse(s)  # and ours


def test_ror_is_read_by_pynmea2_with_its_checksum_checked():
    s = nmea.ror("AP", math.radians(-7.5))
    m = pynmea2.parse(s, check=True)
    assert float(m.ror_starboard) == -7.5 and m.ror_starboard_status == "A" and m.ror_source == "B"
    with pytest.raises(pynmea2.ChecksumError):
        pynmea2.parse(s[:-2] + "00", check=True)


def test_values_survive_the_round_trip_within_their_resolution():
    r, d = math.radians, math.degrees
    assert d(nmea.parse(nmea.hdt("HE", r(359.996), 2)).heading_rad) == 0.0  # 360.00 is written as 0.00
    assert d(nmea.parse(nmea.hdt("HE", r(-10.0))).heading_rad) == pytest.approx(350.0)
    rot = nmea.parse(nmea.rot("TI", r(-1.25)))
    assert d(rot.rate_radps) == pytest.approx(-1.25, abs=0.01 / 60) and rot.valid
    assert float(pynmea2.parse(nmea.rot("TI", r(-1.25))).rate_of_turn) == pytest.approx(-75.0)  # °/min
    assert d(nmea.parse(nmea.rsa("RC", r(-12.3))).starboard_rad) == pytest.approx(-12.3)
    ror = nmea.parse(nmea.ror("AP", r(7.25)))
    assert d(ror.order_rad) == pytest.approx(7.25) and ror.valid and ror.source == "B"
    rmc = nmea.parse(writers()["RMC"])
    assert rmc.lat_deg == pytest.approx(-33.8688, abs=1e-6) and rmc.lon_deg == pytest.approx(151.2093, abs=1e-6)
    assert rmc.speed_mps == pytest.approx(4.5, abs=0.005 * 0.5144) and d(rmc.variation_rad) == pytest.approx(12.0)
    assert pynmea2.parse(writers()["RMC"]).timestamp.isoformat().startswith("12:34:56.78")
    hdg = nmea.parse(writers()["HDG"])
    assert d(hdg.heading_rad + hdg.variation_rad) == pytest.approx(123.4, abs=0.06)
    apb = nmea.parse(writers()["APB"])
    assert d(apb.heading_rad) == pytest.approx(30.0) and apb.true and apb.valid
    assert float(pynmea2.parse(writers()["APB"]).cross_track_err_mag) == pytest.approx(150 / 1852, abs=1e-3)
    hsc = nmea.parse(writers()["HSC"])
    assert d(hsc.heading_rad) == pytest.approx(200.0) and hsc.true
    xte = nmea.parse(writers()["XTE"])
    assert xte.xte_m == pytest.approx(250.0, abs=1.0)
    rmb = nmea.parse(writers()["RMB"])
    assert d(rmb.bearing_rad) == pytest.approx(15.0) and rmb.xte_m == pytest.approx(40.0, abs=1.0)


def test_rate_and_rudder_signs_follow_nmea():
    # ROT: negative = bow to port; a positive yaw rate (heading increasing) is a turn to starboard
    assert nmea.rot("TI", -0.01).split(",")[1].startswith("-")
    # the paper's ship turns to port with a positive δ (rudder_sign −1): on the wire that is negative
    assert nmea.to_wire_rudder(math.radians(10), -1.0) == pytest.approx(math.radians(-10))
    assert nmea.from_wire_rudder(nmea.to_wire_rudder(0.2, -1.0), -1.0) == pytest.approx(0.2)
    assert nmea.to_wire_rudder(0.2, 1.0) == 0.2


def test_no_negative_zero_and_nan_is_an_empty_field():
    assert nmea.ror("AP", -1e-9).split(",")[1] == "0.00"
    assert nmea.rsa("RC", math.nan).split(",")[1:3] == ["", "V"]


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        ("", "empty"),
        ("   \r\n", "empty"),
        ("GPHDT,1.0,T*00", "not-nmea"),
        ("$HEHDT,10.0,T", "no-checksum"),
        ("$HEHDT,10.0,T*00", "bad-checksum"),
        ("$" + "A" * 100, "too-long"),
        ("$hehdt,10.0,T*" + nmea.checksum("hehdt,10.0,T"), "not-nmea"),
        (nmea.sentence("HE", "GGA", ["1"]), "unsupported"),
        (nmea.sentence("HE", "HDT", ["abc", "T"]), "bad-field"),
        (nmea.sentence("HE", "HDT", ["nan", "T"]), "bad-field"),
        (nmea.sentence("HE", "HDT", ["", "T"]), "bad-field"),
        (nmea.sentence("HE", "HDT", ["1e300", "T"]), "bad-field"),
        (nmea.sentence("TI", "ROT", ["99999999", "A"]), "bad-field"),
        (nmea.sentence("AP", "ROR", ["120.0", "A"]), "bad-field"),
        (nmea.sentence("AP", "ROR", ["5.0"]), "bad-field"),
        (nmea.sentence("GP", "RMC", ["x"] * 12), "bad-field"),
    ],
)
def test_every_bad_line_is_rejected_with_its_reason(line, reason):
    with pytest.raises(nmea.SentenceError) as e:
        nmea.parse(line)
    assert e.value.reason == reason
    assert reason in nmea.REJECT_REASONS


def test_bytes_and_unknown_talkers():
    good = nmea.hdt("HE", 1.0)
    assert nmea.parse(good.encode() + b"\r\n").heading_rad == pytest.approx(1.0, abs=1e-3)
    with pytest.raises(nmea.SentenceError) as e:
        nmea.parse(b"$HEHDT,\xff*00")
    assert e.value.reason == "not-nmea"
    with pytest.raises(nmea.SentenceError) as e:
        nmea.parse(good, talkers=frozenset({"II"}))
    assert e.value.reason == "talker"


def test_writers_refuse_what_nmea_cannot_carry():
    with pytest.raises(ConfigError, match="talker"):
        nmea.hdt("hex", 1.0)
    with pytest.raises(ValueError, match="reserved"):
        nmea.sentence("HE", "TXT", ["a*b"])
    with pytest.raises(ValueError, match="more than 82"):
        nmea.sentence("HE", "TXT", ["x" * 90])
    with pytest.raises(ValueError, match="source"):
        nmea.ror("AP", 0.0, source="Q")


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=120))
def test_the_reader_never_raises_anything_but_a_sentence_error(data):
    try:
        nmea.parse(data)
    except nmea.SentenceError as exc:
        assert exc.reason in nmea.REJECT_REASONS


@settings(max_examples=200, deadline=None)
@given(st.floats(-720, 720), st.floats(-50, 50), st.floats(-40, 40))
def test_any_heading_rate_and_rudder_fit_a_sentence_and_read_back(h, r, d):
    rad = math.radians
    hh = nmea.parse(nmea.hdt("HE", rad(h), 2)).heading_rad
    assert abs(math.remainder(math.degrees(hh) - h, 360.0)) <= 0.005 + 1e-9
    rr = nmea.parse(nmea.rot("TI", rad(r))).rate_radps
    assert math.degrees(rr) == pytest.approx(r, abs=0.005 / 60 + 1e-12)
    assert math.degrees(nmea.parse(nmea.ror("AP", rad(d))).order_rad) == pytest.approx(d, abs=0.005 + 1e-9)
