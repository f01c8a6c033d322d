"""Bounded fuzzing of link input (hypothesis): whatever a datagram holds, parsing
it never raises, and it never costs the valid frame in the next datagram."""

from hypothesis import given, settings
from hypothesis import strategies as st

from daemon.mav.dialect import mavlink
from daemon.mav.links import parse_datagram
from tests.hostile import Hostile, gpi

VALID = bytes(gpi(boot_ms=123456).pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1)))


def parser():
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    return mav


def mutated(frame: bytes, data) -> bytes:
    """A valid frame truncated, extended, or with bytes changed."""
    how = data.draw(st.sampled_from(["truncate", "flip", "extend", "prefix"]))
    if how == "truncate":
        return frame[: data.draw(st.integers(0, len(frame) - 1))]
    if how == "flip":
        out = bytearray(frame)
        for k in data.draw(st.lists(st.integers(0, len(frame) - 1), min_size=1, max_size=5)):
            out[k] = data.draw(st.integers(0, 255))
        return bytes(out)
    extra = data.draw(st.binary(max_size=64))
    return frame + extra if how == "extend" else extra + frame[:-1]


@settings(max_examples=400)
@given(st.data())
def test_any_datagram_parses_without_raising_and_spares_the_next(data):
    garbage = data.draw(st.one_of(st.binary(max_size=300), st.builds(lambda: None)))
    if garbage is None:
        garbage = mutated(VALID, data)
    mav = parser()
    parse_datagram(mav, garbage)
    good = [m for m in parse_datagram(mav, VALID) if m.get_type() != "BAD_DATA"]
    assert [m.get_type() for m in good] == ["GLOBAL_POSITION_INT"]
    assert good[0].time_boot_ms == 123456


@settings(max_examples=200)
@given(st.integers(0, 2**31))
def test_every_hostile_kind_parses_without_raising(seed):
    hostile = Hostile(seed=seed)
    mav = parser()
    for _ in range(8):
        kind, datagram = hostile.next()
        for msg in parse_datagram(mav, datagram):
            msg.get_type()


def test_the_hostile_frames_are_mavlink_1_and_2_alike():
    """Both versions are fuzzed: the valid frames the hostile kinds bend start with 0xFE
    about half the time (before, pymavlink's encoder settings alone gave MAVLink 2 only)."""
    hostile = Hostile(seed=5)
    markers = [hostile._valid()[0] for _ in range(200)]
    assert 60 < markers.count(0xFE) < 140 and markers.count(0xFE) + markers.count(0xFD) == 200
