"""daemon.mav.tlog, the fast tlog reader: on real tlogs it frames every record and
decodes the wanted messages exactly as pymavlink does; on damaged ones it counts
what is bad and still finds every good record."""

import struct
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from daemon.mav import tlog
from daemon.mav.dialect import mavlink, mavutil
from daemon.mav.units import (
    accuracies_from_columns,
    accuracy_from_gps_raw_int,
    plot_from_global_position_int,
    plots_from_columns,
)
from tests.mavlink_fixtures import TlogWriter, gpi, heartbeat, packed

RECORDED = Path(__file__).resolve().parent.parent / "sitl_scenarios" / "recorded"
TLOGS = sorted(RECORDED.glob("*/drone1.tlog"))
T0 = 1_797_000_000.0
GPI = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT


def pymavlink_records(path):
    """(time, msgid, sysid, compid, message) of every frame, as pymavlink reads it."""
    mlog = mavutil.mavlogfile(str(path), robust_parsing=True)
    out = []
    while (msg := mlog.recv_msg()) is not None:
        if msg.get_type() != "BAD_DATA":
            out.append((msg._timestamp, msg.get_msgId(), msg.get_srcSystem(),
                        msg.get_srcComponent(), msg))
    mlog.close()
    return out


@pytest.mark.parametrize("path", TLOGS[:6], ids=lambda p: p.parent.name)
def test_every_record_and_every_wanted_message_as_pymavlink_reads_them(path):
    data = path.read_bytes()
    counts = Counter()
    ix = tlog.index(data, counts)
    theirs = pymavlink_records(path)
    assert counts == Counter()
    assert len(ix) == len(theirs)
    assert np.array_equal(ix.msgid, [r[1] for r in theirs])
    assert np.array_equal(ix.sysid, [r[2] for r in theirs])
    assert np.allclose(ix.time_s, [r[0] for r in theirs], rtol=0, atol=1e-6)
    # The numpy framing and the record-by-record walk agree.
    walked = tlog._index_walk(data, Counter())
    assert np.array_equal(walked[0] + 8, ix.start)
    for msgid, convert, one in ((GPI, plots_from_columns, plot_from_global_position_int),
                                (mavlink.MAVLINK_MSG_ID_GPS_RAW_INT, accuracies_from_columns,
                                 accuracy_from_gps_raw_int)):
        fields, good = tlog.decode(ix, np.flatnonzero(ix.msgid == msgid), msgid, counts)
        assert len(good) == sum(r[1] == msgid for r in theirs) and counts == Counter()
        assert convert(fields) == [one(r[4]) for r in theirs if r[1] == msgid]


def write_flight(path, damage=None):
    """20 s of HEARTBEAT + GLOBAL_POSITION_INT; damage(k, writer) may add bad records."""
    with TlogWriter(path) as w:
        for k in range(200):
            t = T0 + k * 0.1
            if k % 10 == 0:
                w.write(t, heartbeat())
            w.write(t + 0.01, gpi(1000 + k * 100, east_m=k * 0.5))
            if damage is not None:
                damage(k, w)
    return path


def good_plots(path):
    counts = Counter()
    ix = tlog.index(Path(path).read_bytes(), counts)
    fields, _ = tlog.decode(ix, np.flatnonzero(ix.msgid == GPI), GPI, counts)
    return fields["time_boot_ms"].tolist(), counts


def test_garbage_and_truncated_frames_are_counted_and_every_good_plot_still_found(tmp_path):
    def damage(k, w):
        if k == 50:
            w.raw(T0 + 5.02, bytes(range(40)))  # garbage
        if k == 120:
            w.raw(T0 + 12.02, b"\xfd\x09\x00\x00\x00\x01\x01" + b"\xff" * 5)  # truncated
    boots, counts = good_plots(write_flight(tmp_path / "a.tlog", damage))
    assert boots == [1000 + k * 100 for k in range(200)]
    assert counts["bad_frame"] == 2


def test_a_bad_crc_on_a_plot_drops_that_plot_only(tmp_path):
    def damage(k, w):
        if k == 70:
            frame = bytearray(packed(gpi(99_999, east_m=1.0)))
            frame[12] ^= 0xFF  # a payload byte: the CRC no longer matches
            w.raw(T0 + 7.05, bytes(frame))
    boots, counts = good_plots(write_flight(tmp_path / "a.tlog", damage))
    assert 99_999 not in boots and len(boots) == 200
    assert counts["bad_frame"] == 1


def test_timestamps_going_back_or_leaping_a_day_are_counted_and_dropped(tmp_path):
    def damage(k, w):
        if k == 30:
            w.write(T0 - 50.0, gpi(77_000))  # before the last one
        if k == 60:
            w.write(T0 + 2 * 86_400.0, gpi(88_000))  # two days ahead
    boots, counts = good_plots(write_flight(tmp_path / "a.tlog", damage))
    assert 77_000 not in boots and 88_000 not in boots and len(boots) == 200
    assert counts["clock_backwards"] == 1 and counts["bad_timestamp"] == 1


def test_an_empty_or_tiny_file_has_no_records(tmp_path):
    for data in (b"", b"\x00" * 5):
        counts = Counter()
        assert len(tlog.index(data, counts)) == 0


CLEAN = None


def clean_tlog() -> bytes:
    global CLEAN
    if CLEAN is None:
        out = bytearray()
        for k in range(60):
            t = T0 + k * 0.1
            out += struct.pack(">Q", round(t * 1e6)) + packed(gpi(1000 + k * 100, east_m=k))
        CLEAN = bytes(out)
    return CLEAN


@given(st.lists(st.tuples(st.integers(0, 60 * 52), st.sampled_from(["flip", "cut", "insert"]),
                          st.binary(min_size=1, max_size=30)), min_size=1, max_size=4))
def test_any_damage_is_survived_and_records_far_from_it_are_found(edits):
    """Random byte flips, cuts and insertions: the reader never raises, what it returns
    are real frames, and every record at least one record away from the damage is
    found (a damaged region may cost the records it touches and their neighbours)."""
    data = bytearray(clean_tlog())
    record = len(data) // 60
    touched = set()
    for pos, kind, blob in sorted(edits, reverse=True):  # from the end: offsets stay valid
        pos = min(pos, len(data))
        if kind == "flip":
            for k, b in enumerate(blob[:4]):
                if pos + k < len(data):
                    data[pos + k] ^= b or 1
        elif kind == "cut":
            del data[pos:pos + len(blob)]
        else:
            data[pos:pos] = blob
        # Edits may chain (a cut reaching into bytes an earlier edit moved): count every
        # record within reach of all the edits' bytes as touched.
        touched.update(range(pos // record, (pos + 4 * 30 + 8) // record + 1))
    counts = Counter()
    ix = tlog.index(bytes(data), counts)
    fields, _ = tlog.decode(ix, np.flatnonzero(ix.msgid == GPI), GPI, counts)
    found = set(fields["time_boot_ms"].tolist())
    for k in range(60):
        # Cuts and insertions shift what follows: only records before all damage keep
        # their offset, but a record is found wherever it is, unless damage reached it.
        if all(abs(k - j) > 1 for j in touched):
            assert 1000 + k * 100 in found, (k, sorted(touched), counts)
    assert found <= {1000 + k * 100 for k in range(60)}  # nothing made up


def _longer_than_known(msg, extra: bytes, seq=0, sysid=2, compid=1) -> bytes:
    """msg as a MAVLink 2 frame from a newer dialect: its payload with `extra` extension
    bytes this dialect does not know, the CRC right (it covers the whole payload)."""
    payload = msg.pack(mavlink.MAVLink(None, sysid, compid))[10:-2].ljust(
        type(msg).unpacker.size, b"\0") + extra
    header = bytes([0xFD, len(payload), 0, 0, seq, sysid, compid]) + \
        msg.id.to_bytes(3, "little")
    crc = mavutil.mavlink.x25crc(header[1:] + payload)
    crc.accumulate(bytes([type(msg).crc_extra]))
    return header + payload + crc.crc.to_bytes(2, "little")


@pytest.mark.parametrize("garbage", [False, True])  # the fast path, and the walk
def test_a_newer_dialects_longer_frame_is_a_record_and_decodes_its_known_fields(garbage):
    """PX4's MISSION_CURRENT carries extension fields this pymavlink does not know: every
    one of them was counted as bad_frame (and the mission progress lost in replay)."""
    current = mavlink.MAVLink_mission_current_message(3, 4, 0, 0)
    out = bytearray()
    for k in range(20):
        t = T0 + k * 0.1
        frame = _longer_than_known(current, b"\x07\x01\x02\x03\x04\x05\x06", seq=k) \
            if k % 2 else packed(gpi(1000 + k * 100, east_m=k))
        out += struct.pack(">Q", round(t * 1e6)) + frame
        if garbage and k == 10:
            out += b"\x00\x13garbage"
    counts: Counter = Counter()
    ix = tlog.index(bytes(out), counts)
    rows = np.flatnonzero(ix.msgid == 42)
    fields, good = tlog.decode(ix, rows, 42, counts)
    assert len(good) == 10 and fields["seq"].tolist() == [3] * 10
    assert fields["total"].tolist() == [4] * 10
    assert counts["bad_frame"] == (1 if garbage else 0)


@pytest.mark.parametrize("head", [b"\x00" * 2_900_000, bytes(range(256)) * 40,
                                  b"\x00" * 3000 + b"\xfd\x1c\x00garbage" * 50])
def test_a_damaged_or_zeroed_start_is_skipped_to_the_first_record(tmp_path, head):
    """One public log starts with 2.9 MB of zeros; another with garbage: each was 'not a
    tlog' although pymavlink reads them, while the same damage mid-file was survived."""
    path = write_flight(tmp_path / "a.tlog")
    path.write_bytes(head + path.read_bytes())
    counts = Counter()
    ix = tlog.index(path.read_bytes(), counts)
    fields, _ = tlog.decode(ix, np.flatnonzero(ix.msgid == GPI), GPI, counts)
    assert fields["time_boot_ms"].tolist() == [1000 + k * 100 for k in range(200)]
    assert counts == Counter(bad_frame=1) and ix.head_skipped_bytes == len(head)


def test_a_file_with_no_record_in_its_first_megabyte_has_none():
    data = bytes(range(1, 256)) * 5000 + clean_tlog()  # 1.27 MB of garbage first
    assert tlog.first_record(data) is None
    assert tlog.first_record(b"\x00" * 2_000_000 + clean_tlog()) == 2_000_000


def test_timestamps_a_few_microseconds_out_of_order_are_kept_in_file_order(tmp_path):
    """A ground station's writer threads put records 3 µs out of order: each was counted
    as clock_backwards and dropped, heartbeats among them."""
    with TlogWriter(tmp_path / "a.tlog") as w:
        for k in range(50):
            t = T0 + k * 0.1
            w.write(t, gpi(1000 + k * 100, east_m=k))
            w.write(t - 3e-6 if k % 5 == 0 else t + 0.001, heartbeat())
        w.write(T0 + 3.0, gpi(9_999_100))  # a real step back (2 s before the last)
        w.write(T0 + 3.001, gpi(9_999_200))
    counts = Counter()
    ix = tlog.index((tmp_path / "a.tlog").read_bytes(), counts)
    assert (ix.msgid == 0).sum() == 50  # every heartbeat kept
    assert np.all(np.diff(ix.time_s) >= 0)  # in file order, on a time line that never goes back
    assert counts == Counter(clock_backwards=2)
