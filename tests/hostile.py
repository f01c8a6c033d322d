"""Hostile and malformed MAVLink for fuzzing a link: one datagram per call.

Kinds: random bytes; truncated, bit-flipped and bad-CRC copies of valid MAVLink 1
and 2 frames; valid frames with absurd field values (lat 91 deg, alt -1e6 m,
INT32 extremes, 300 m/s) from the drone's own sysid; valid frames from
strangers (a vehicle 1 m from the other drone, heartbeating at 10 Hz); badly
signed frames. A Flood sends them from its own socket at a rate.
"""

from __future__ import annotations

import random
import socket
import threading
import time
from collections import Counter

from daemon.mav.dialect import mavlink

INT32_MAX, INT32_MIN = 2**31 - 1, -(2**31)


def _encoder(sysid=1, compid=1, v1=False, key=None):
    enc = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if v1:
        enc.WIRE_PROTOCOL_VERSION = "1.0"
        enc.protocol_marker = 0xFE
        enc.mavlink20 = lambda: False
    if key is not None:
        enc.signing.secret_key = key
        enc.signing.sign_outgoing = True
        enc.signing.timestamp = int((time.time() - 1_420_070_400) * 1e5)
    return enc


def gpi(lat=-353632000, lon=1491652000, alt=590000, rel=6000, vx=0, vy=0, vz=0, boot_ms=1000):
    return mavlink.MAVLink_global_position_int_message(boot_ms, lat, lon, alt, rel, vx, vy, vz,
                                                       65535)


def heartbeat():
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR,
                                             mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4, 3)


class Hostile:
    """Makes hostile datagrams for a drone whose autopilot is (sysid, compid)."""

    def __init__(self, sysid=1, compid=1, near=(-353632000, 1491652000, 590000), seed=0):
        self.rng = random.Random(seed)
        self.sysid, self.compid = sysid, compid
        self.near = near  # lat, lon (1e-7 deg), alt (mm): where a stranger hovers
        self.own = _encoder(sysid, compid)
        self.own_v1 = _encoder(sysid, compid, v1=True)
        self.stranger = _encoder(99, 1)
        self.bad_signer = _encoder(sysid, compid, key=bytes(range(32)))
        self.kinds = [self.random_bytes, self.truncated, self.bit_flipped, self.bad_crc,
                      self.absurd_values, self.stranger_near, self.stranger_heartbeat,
                      self.badly_signed]

    def next(self) -> tuple[str, bytes]:
        kind = self.rng.choice(self.kinds)
        return kind.__name__, kind()

    def _valid(self, v1=None) -> bytes:
        v1 = self.rng.random() < 0.5 if v1 is None else v1
        enc = self.own_v1 if v1 else self.own
        msg = self.rng.choice([gpi(*self.near[:2], self.near[2]), heartbeat()])
        # pymavlink encodes MAVLink 1 only when told so per frame (the encoder's settings
        # alone still gave MAVLink 2: the fuzzing had no MAVLink 1 frames).
        return bytes(msg.pack(enc, force_mavlink1=v1))

    def random_bytes(self) -> bytes:
        head = self.rng.choice([b"", b"\xfd", b"\xfe"])
        return head + self.rng.randbytes(self.rng.randint(1, 280))

    def truncated(self) -> bytes:
        frame = self._valid()
        return frame[: self.rng.randint(1, len(frame) - 1)]

    def bit_flipped(self) -> bytes:
        frame = bytearray(self._valid())
        for _ in range(self.rng.randint(1, 4)):
            k = self.rng.randrange(1, len(frame))
            frame[k] ^= 1 << self.rng.randrange(8)
        return bytes(frame)

    def bad_crc(self) -> bytes:
        frame = bytearray(self._valid())
        frame[-1] ^= 0xFF
        return bytes(frame)

    def absurd_values(self) -> bytes:
        lat, lon, alt = self.near
        msg = self.rng.choice([
            gpi(lat=910000000, lon=lon, alt=alt),                   # lat 91 deg
            gpi(lat=lat, lon=1810000000, alt=alt),                  # lon 181 deg
            gpi(lat=lat, lon=lon, alt=-1_000_000_000),              # alt -1e6 m
            gpi(lat=INT32_MAX, lon=INT32_MIN, alt=INT32_MAX, rel=INT32_MIN),
            gpi(lat=INT32_MIN, lon=INT32_MAX, alt=INT32_MIN, rel=INT32_MAX),
            gpi(lat=lat, lon=lon, alt=alt, vx=30000, vy=-30000),    # 424 m/s
            gpi(lat=0, lon=0, alt=0),                               # no fix
        ])
        return bytes(msg.pack(self.own))

    def stranger_near(self) -> bytes:
        lat, lon, alt = self.near
        return bytes(gpi(lat + 9, lon, alt, boot_ms=int(time.time() * 1000) % 2**31)
                     .pack(self.stranger))

    def stranger_heartbeat(self) -> bytes:
        return bytes(heartbeat().pack(self.stranger))

    def badly_signed(self) -> bytes:
        return bytes(gpi(*self.near[:2], self.near[2]).pack(self.bad_signer))


class Flood:
    """Sends Hostile datagrams to target at rate_hz from its own socket."""

    def __init__(self, target, hostile: Hostile, rate_hz: float = 500.0):
        self.target, self.hostile, self.rate_hz = target, hostile, rate_hz
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sent: Counter = Counter()
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def start(self):
        self.thread.start()
        return self

    def stop(self):
        self._stop.set()
        self.thread.join(5)
        self.sock.close()

    def _run(self):
        start, k = time.time(), 0
        while not self._stop.is_set():
            delay = start + k / self.rate_hz - time.time()
            if delay > 0:
                time.sleep(delay)
            kind, data = self.hostile.next()
            try:
                self.sock.sendto(data, self.target)
                self.sent[kind] += 1
            except OSError:
                pass
            k += 1
