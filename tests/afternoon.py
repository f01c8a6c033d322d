"""An afternoon of a site's flying, made from one recorded encounter: the tlog
repeated, each copy shifted after the previous one (each copy boots afresh, as
after a reboot between flights). Used by the replay golden test and
bench/bench_replay.py."""

from __future__ import annotations

import struct
from pathlib import Path

GAP_S = 30.0  # between two flights


def records(path: Path) -> list[tuple[int, bytes]]:
    """(timestamp µs, frame bytes) of a clean tlog (8-byte big-endian µs, then the frame)."""
    data = path.read_bytes()
    pos, out = 0, []
    while pos + 9 <= len(data):
        (t,) = struct.unpack_from(">Q", data, pos)
        magic = data[pos + 8]
        if magic == 0xFD:
            length = 12 + data[pos + 9] + (13 if data[pos + 10] & 1 else 0)
        elif magic == 0xFE:
            length = 8 + data[pos + 9]
        else:
            raise ValueError(f"{path}: not a clean tlog at byte {pos}")
        out.append((t, data[pos + 8:pos + 8 + length]))
        pos += 8 + length
    return out


def afternoon(source: Path, target: Path, copies: int) -> Path:
    """source repeated `copies` times into target, each copy after the previous one."""
    recs = records(source)
    span_us = recs[-1][0] - recs[0][0] + int(GAP_S * 1e6)
    with open(target, "wb") as f:
        for k in range(copies):
            shift = k * span_us
            for t, frame in recs:
                f.write(struct.pack(">Q", t + shift) + frame)
    return target
