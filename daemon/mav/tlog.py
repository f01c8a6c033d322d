"""Reading tlogs fast: every record framed, only the wanted messages decoded.

A tlog record is an 8-byte big-endian microsecond timestamp, then one MAVLink
frame (v2: 0xFD, payload length, flags, ..., 24-bit message id; v1: 0xFE,
length, ..., 8-bit id). Most of a ground station's tlog is telemetry the
tracker never reads (attitude, IMU, RC, ...): those frames are framed and
stepped over by their length, their sender ids read from the header (the
source filter counts them), never decoded.

`index` frames a whole file into columns (time, message id, sender, offset,
length). A clean file is framed in numpy at once: record starts are where a
timestamp like the first one is followed by a MAVLink magic byte, and the file
is clean when each record ends exactly where the next begins. Anything else
(garbage, a truncated frame) is walked one record at a time: a record whose
frame is not there is counted as bad_frame and the walk resumes at the next
position holding a record (a timestamp between 2000 and 2100, then a frame)
followed by another one. A file whose start is damaged (zeros a logger wrote ahead,
garbage) is read from its first such record on, the bytes before it counted as one
bad_frame (`Index.head_skipped_bytes` says how many). Timestamps are judged apart from
the framing: one far from those around it, one that goes backwards (by 1 ms or more:
smaller steps are a logger's threads writing out of turn, kept in file order) or leaps
more than a day ahead is counted (bad_timestamp, clock_backwards) and its record dropped.

`decode` unpacks the payloads of the records of one message id into numpy
fields, checking each frame's X.25 CRC (bad ones counted as bad_frame); the
layout and CRC_EXTRA come from pymavlink's message definitions.
"""

from __future__ import annotations

import bisect
import mmap
import re
import struct
from collections import Counter
from dataclasses import dataclass

import numpy as np

from daemon.mav.dialect import mavlink

MAGIC_V2, MAGIC_V1 = 0xFD, 0xFE
SIGNED = 0x01
SIGNATURE_LEN = 13
MAX_FORWARD_JUMP_S = 86_400.0  # a tlog timestamp leaping further ahead is corrupt
BACKSTEP_KEPT_S = 1e-3  # a timestamp this little before the last is kept, in file order
HEAD_SEARCH_BYTES = 1 << 20  # a tlog holds a record in its first megabyte (after zeros)
EARLIEST_S, LATEST_S = 946_684_800, 4_102_444_800  # 2000 .. 2100

_TIMESTAMP = struct.Struct(">Q")


def _max_payloads() -> np.ndarray:
    """The longest payload (bytes, extensions included) of each message id below 2**16
    that the dialect knows; 255 for the others. A frame claiming more is not one: a
    corrupted length byte would otherwise swallow the records that follow it."""
    table = np.full(1 << 16, 255, dtype=np.int64)
    for msgid, msgtype in mavlink.mavlink_map.items():
        if msgid < len(table):
            table[msgid] = msgtype.unpacker.size
    return table


MAX_PAYLOAD = _max_payloads()
_STRUCT_TO_NUMPY = {"B": "u1", "b": "i1", "H": "<u2", "h": "<i2", "I": "<u4", "i": "<i4",
                    "Q": "<u8", "q": "<i8", "f": "<f4", "d": "<f8", "c": "S1"}


@dataclass
class Index:
    """Every good record of a tlog, in file order, as equal-length arrays.

    time_s: tlog time (unix s); msgid; sysid, compid: the sender; start: offset of
    the frame (after the timestamp); length: the frame's length in bytes.
    """

    data: bytes | mmap.mmap
    time_s: np.ndarray
    msgid: np.ndarray
    sysid: np.ndarray
    compid: np.ndarray
    start: np.ndarray
    length: np.ndarray
    head_skipped_bytes: int = 0  # damage (or zeros) before the first record, skipped

    def __len__(self) -> int:
        return len(self.time_s)


def _frame_at(data, start: int, strict: bool = True) -> tuple[int, int, int, int] | None:
    """(frame length, msgid, sysid, compid) of the frame at start, or None; strict: not
    if its payload is longer than the dialect knows the message's (MAX_PAYLOAD)."""
    size = len(data)
    if start + 2 > size:
        return None
    magic = data[start]
    if magic == MAGIC_V2:
        if start + 10 > size:
            return None
        length = 12 + data[start + 1] + (SIGNATURE_LEN if data[start + 2] & SIGNED else 0)
        msgid = data[start + 7] | data[start + 8] << 8 | data[start + 9] << 16
        sysid, compid = data[start + 5], data[start + 6]
    elif magic == MAGIC_V1:
        if start + 6 > size:
            return None
        length = 8 + data[start + 1]
        msgid, sysid, compid = data[start + 5], data[start + 3], data[start + 4]
    else:
        return None
    too_long = msgid < len(MAX_PAYLOAD) and data[start + 1] > MAX_PAYLOAD[msgid]
    if start + length > size or (strict and too_long):
        return None
    return length, msgid, sysid, compid


def _frame_columns(buf: np.ndarray, starts: np.ndarray):
    """(length, msgid, sysid, compid, plausible) arrays of the frames at starts (magic
    checked); plausible: the payload length fits the message id (MAX_PAYLOAD)."""
    b = [buf[np.minimum(starts + k, len(buf) - 1)].astype(np.int64) for k in range(10)]
    v2 = b[0] == MAGIC_V2
    length = np.where(v2, 12 + b[1] + SIGNATURE_LEN * (b[2] & SIGNED), 8 + b[1])
    msgid = np.where(v2, b[7] | b[8] << 8 | b[9] << 16, b[5])
    sysid = np.where(v2, b[5], b[3])
    compid = np.where(v2, b[6], b[4])
    plausible = b[1] <= np.where(msgid < len(MAX_PAYLOAD),
                                 MAX_PAYLOAD[np.minimum(msgid, len(MAX_PAYLOAD) - 1)], 255)
    return length, msgid, sysid, compid, plausible


def _index_clean(data, head: int = 0) -> tuple | None:
    """Frame a clean file from offset head on in numpy: (starts of records, frame
    columns), or None."""
    size = len(data)
    if size - head < 9:
        return None
    full = np.frombuffer(data, dtype=np.uint8)
    buf = full[head:]
    size -= head
    # The top 24 bits of a µs timestamp change every 12.7 days: a record may start where
    # they are the first record's and a magic byte follows the timestamp. (A log that
    # crosses such a change is walked.)
    starts = np.flatnonzero(buf[8:] >= MAGIC_V2)  # 0xFD or 0xFE (or 0xFF, weeded out)
    starts = starts[(buf[starts] == buf[0]) & (buf[starts + 1] == buf[1])
                    & (buf[starts + 2] == buf[2]) & (buf[starts + 8] != 0xFF)]
    if len(starts) == 0 or starts[0] != 0:
        return None
    length, msgid, sysid, compid, plausible = _frame_columns(buf, starts + 8)
    if not plausible.all():
        # A MAVLink 2 frame longer than this dialect knows its message (a newer dialect's
        # extension fields: PX4's MISSION_CURRENT) is one where a record follows it.
        ends = starts + 8 + length
        plausible |= (buf[starts + 8] == MAGIC_V2) & (np.isin(ends, starts) | (ends == size))
    if not plausible.all():  # payload bytes that look like a record start: not one
        starts, length, msgid, sysid, compid = (
            a[plausible] for a in (starts, length, msgid, sysid, compid))
        if len(starts) == 0 or starts[0] != 0:
            return None
    ends = starts + 8 + length
    if not np.array_equal(ends[:-1], starts[1:]):
        # Some candidates are payload bytes that look like a record start: follow the
        # chain of records from the first one; each must end where another begins.
        nxt = np.searchsorted(starts, ends)
        nxt[starts[np.minimum(nxt, len(starts) - 1)] != ends] = -1  # ends on no candidate
        nxt[ends == size] = len(starts)  # the last record
        chain, nxt_list, i = [], nxt.tolist(), 0
        while 0 <= i < len(starts):
            chain.append(i)
            i = nxt_list[i]
        if i != len(starts):
            return None  # the chain breaks: garbage or a truncated frame, walk it
        keep = np.array(chain, dtype=np.int64)
        starts, length, msgid, sysid, compid, ends = (
            a[keep] for a in (starts, length, msgid, sysid, compid, ends))
    if ends[-1] != size:
        return None
    return starts + head, length, msgid, sysid, compid


def _record_at(data, pos: int, strict: bool = False):
    """The frame (length, msgid, sysid, compid) of a record at pos: a timestamp between
    2000 and 2100, then a whole frame. None if there is none. A MAVLink 2 frame longer
    than this dialect knows its message (a newer dialect's extension fields) is one if a
    record (or the end of the file) follows it; strict: not at all."""
    if pos + 9 > len(data):
        return None
    t = _TIMESTAMP.unpack_from(data, pos)[0] * 1e-6
    if not EARLIEST_S <= t <= LATEST_S:
        return None
    frame = _frame_at(data, pos + 8)
    if frame is None and not strict and data[pos + 8] == MAGIC_V2:
        frame = _frame_at(data, pos + 8, strict=False)
        end = pos + 8 + frame[0] if frame is not None else 0
        if frame is not None and end != len(data) and _record_at(data, end, True) is None:
            frame = None
    return frame


def _chained(data, pos: int):
    """_record_at, and another record (or the end of the file) right after it."""
    frame = _record_at(data, pos)
    if frame is None:
        return None
    end = pos + 8 + frame[0]
    return frame if end == len(data) or _record_at(data, end) is not None else None


def _index_walk(data, counts: Counter, head: int = 0) -> tuple:
    """Frame a file one record at a time, resynchronising after bad ones.

    A frame is skipped by its length, its CRC unchecked; so that a truncated frame
    (whose length runs into the next record) cannot swallow that record, a record not
    followed by another is taken only if no record starts inside it. Timestamps are
    judged afterwards (_good_times)."""
    pos, size = head, len(data)
    rows = []
    while pos + 9 <= size:
        frame = _record_at(data, pos)
        if frame is not None:
            end = pos + 8 + frame[0]
            if end < size and _record_at(data, end) is None and _resync(data, pos + 1) < end:
                frame = None  # a record starts within this frame: it is truncated
        if frame is None:
            counts["bad_frame"] += 1
            pos = _resync(data, pos + 1)
            continue
        rows.append((pos, *frame))
        pos = end
    if pos < size:  # a few bytes that cannot hold a record: a truncated tail
        counts["bad_frame"] += 1
    cols = np.array(rows, dtype=np.int64).reshape(-1, 5)
    return tuple(cols[:, k] for k in range(5))


def _resync(data, start: int, limit: int | None = None) -> int:
    """The next offset from start (up to limit) that holds a record followed by another
    one (or ending the file); the file's size (or limit) if none does."""
    size = len(data) if limit is None else min(limit, len(data))
    pos = start
    while pos + 9 <= size:
        found = [c for c in (data.find(b"\xfd", pos + 8), data.find(b"\xfe", pos + 8))
                 if c >= 0]
        if not found:
            return size
        pos = min(found) - 8
        if pos >= start and _chained(data, pos) is not None:
            return pos
        pos += 1
    return size


def _leading_zeros(data) -> int:
    """How many NUL bytes the data starts with (a logger's preallocated, unwritten space)."""
    buf = np.frombuffer(data, dtype=np.uint8) if len(data) else np.zeros(0, np.uint8)
    pos, chunk = 0, 1 << 20
    while pos < len(buf):
        nonzero = np.flatnonzero(buf[pos:pos + chunk])
        if len(nonzero):
            return pos + int(nonzero[0])
        pos += chunk
    return len(buf)


def first_record(data) -> int | None:
    """The offset of the first record (a timestamp, then a whole frame, then another
    record or the end of the file) within the first megabyte after any leading zeros;
    None if there is none there: not a tlog."""
    if _chained(data, 0) is not None:
        return 0
    zeros = max(_leading_zeros(data) - 8, 0)  # a timestamp begins with zero bytes too
    limit = zeros + HEAD_SEARCH_BYTES
    pos = _resync(data, zeros, limit)
    return pos if pos < min(limit, len(data)) else None


def _timestamps(data, starts: np.ndarray) -> np.ndarray:
    buf = np.frombuffer(data, dtype=np.uint8)
    raw = buf[starts[:, None] + np.arange(8)].copy().view(">u8").ravel()
    return raw.astype(np.float64) * 1e-6


def _longest_in_order(times: list[float]) -> list[bool]:
    """Which records make up the longest run of non-decreasing timestamps (not
    necessarily adjacent): the time line most records agree on. O(n log n)."""
    tails: list[float] = []  # smallest last time of a run of each length
    tail_at: list[int] = []
    before = [-1] * len(times)
    for k, t in enumerate(times):
        n = bisect.bisect_right(tails, t)
        if n == len(tails):
            tails.append(t)
            tail_at.append(k)
        else:
            tails[n], tail_at[n] = t, k
        before[k] = tail_at[n - 1] if n else -1
    keep = [False] * len(times)
    k = tail_at[-1] if tail_at else -1
    while k >= 0:
        keep[k] = True
        k = before[k]
    return keep


def _good_times(time_s: np.ndarray, counts: Counter) -> np.ndarray:
    """Mask of records whose timestamp is believable (checked record by record only
    where the fast check fails); time_s is changed in place where a record's timestamp is
    less than BACKSTEP_KEPT_S before the one kept before it (it becomes that one's, so
    that the file's order is kept). In three steps:

    1. a timestamp more than a day from the median of the eight records around it is
       corrupt (a flipped bit), whichever way it went: bad_timestamp;
    2. of the rest, records off the time line that most agree on (the longest run in
       order) are dropped: clock_backwards if older than the record kept before them,
       bad_timestamp if newer;
    3. a record more than a day ahead of the last one kept is bad_timestamp.
    """
    steps = np.diff(time_s)
    if not len(steps) or (steps.min() > -BACKSTEP_KEPT_S and steps.max() <= MAX_FORWARD_JUMP_S):
        if len(steps) and steps.min() < 0:
            np.maximum.accumulate(time_s, out=time_s)
        return np.ones(len(time_s), dtype=bool)
    padded = np.concatenate([np.full(4, np.nan), time_s, np.full(4, np.nan)])
    around = np.lib.stride_tricks.sliding_window_view(padded, 9)[:, [0, 1, 2, 3, 5, 6, 7, 8]]
    believable = ~(np.abs(time_s - np.nanmedian(around, axis=1)) > MAX_FORWARD_JUMP_S)
    counts["bad_timestamp"] += int((~believable).sum())
    rows = np.flatnonzero(believable).tolist()
    times = time_s[rows].tolist()
    for n in range(1, len(times)):  # a small step back: in file order, at the same time
        if times[n - 1] - BACKSTEP_KEPT_S < times[n] < times[n - 1]:
            times[n] = times[n - 1]
    time_s[rows] = times
    keep = np.zeros(len(time_s), dtype=bool)
    last = None
    for k, t, in_order in zip(rows, times, _longest_in_order(times)):
        if not in_order:
            counts["bad_timestamp" if last is not None and t > last else "clock_backwards"] += 1
        elif last is not None and t - last > MAX_FORWARD_JUMP_S:
            counts["bad_timestamp"] += 1
        else:
            keep[k] = True
            last = t
    return keep


def index(data, counts: Counter) -> Index:
    """Every good record of the tlog bytes (or mmap) `data`; bad ones counted in counts.
    A damaged start (or zeros) before the first record is skipped and counted as one
    bad_frame; a file with no record in its first megabyte after any zeros has none."""
    head = first_record(data) if len(data) >= 9 else None
    if head is None:
        head = len(data)
    elif head > 0:
        counts["bad_frame"] += 1
    cols = _index_clean(data, head)
    if cols is None:
        cols = _index_walk(data, counts, head)
    starts, length, msgid, sysid, compid = cols
    time_s = _timestamps(data, starts) if len(starts) else np.empty(0)
    keep = _good_times(time_s, counts)
    return Index(data, time_s[keep], msgid[keep], sysid[keep], compid[keep],
                 (starts + 8)[keep], length[keep], head if len(starts) else 0)


# --- decoding -------------------------------------------------------------------


def _dtype(msgtype) -> np.dtype:
    """The numpy layout of a message's payload on the wire (pymavlink's struct format)."""
    fmt = msgtype.unpacker.format
    fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
    names = list(msgtype.ordered_fieldnames)
    fields: list[tuple] = []
    k = 0
    for count, code in re.findall(r"(\d*)([a-zA-Z])", fmt.lstrip("<")):
        n = int(count) if count else 1
        if code == "s":
            fields.append((names[k], f"S{n}"))
            k += 1
            continue
        per_field = msgtype.array_lengths[k] if msgtype.array_lengths[k] else 1
        base = _STRUCT_TO_NUMPY[code]
        for _ in range(n // per_field):
            fields.append((names[k], base, (per_field,)) if per_field > 1
                          else (names[k], base))
            k += 1
    return np.dtype(fields)


def _x25(rows: np.ndarray, lengths: np.ndarray, extra: int) -> np.ndarray:
    """X.25 CRC (MAVLink's) of each row's first `length` bytes, then the CRC_EXTRA byte."""
    crc = np.full(len(rows), 0xFFFF, dtype=np.uint32)

    def step(crc, byte):
        tmp = (byte ^ (crc & 0xFF)) & 0xFF
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        return ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF

    for j in range(rows.shape[1]):
        crc = np.where(j < lengths, step(crc, rows[:, j].astype(np.uint32)), crc)
    return step(crc, np.uint32(extra))


def decode(ix: Index, rows: np.ndarray, msgid: int, counts: Counter):
    """(fields, good rows): the payloads of the records `rows` (all of id msgid) as a
    numpy structured array, for the frames whose CRC is right (others counted)."""
    msgtype = mavlink.mavlink_map[msgid]
    dtype = _dtype(msgtype)
    if len(rows) == 0:
        return np.zeros(0, dtype=dtype), rows
    buf = np.frombuffer(ix.data, dtype=np.uint8)
    start, length = ix.start[rows], ix.length[rows]
    v2 = buf[start] == MAGIC_V2
    header = np.where(v2, 10, 6)
    payload_len = buf[start + 1].astype(np.int64)
    # CRC over the header after the magic and the payload.
    span = np.arange(int((header + payload_len).max()) - 1)
    crc_bytes = buf[np.minimum(start[:, None] + 1 + span, len(buf) - 1)]
    crc = _x25(crc_bytes, header - 1 + payload_len, msgtype.crc_extra)
    at = start + header + payload_len
    sent = buf[at].astype(np.uint32) | buf[at + 1].astype(np.uint32) << 8
    good = (crc == sent) & (length >= header + payload_len + 2)
    if not good.all():
        counts["bad_frame"] += int((~good).sum())
    start, header, payload_len, rows = start[good], header[good], payload_len[good], rows[good]
    # MAVLink 2 drops trailing zero bytes of the payload: pad them back.
    width = np.arange(dtype.itemsize)
    raw = buf[np.minimum(start[:, None] + header[:, None] + width, len(buf) - 1)]
    raw = np.where(width < payload_len[:, None], raw, 0).astype(np.uint8)
    return np.ascontiguousarray(raw).view(dtype).reshape(-1), rows
