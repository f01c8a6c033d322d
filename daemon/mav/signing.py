"""MAVLink 2 signing at the edge: the key from the configuration, the daemon's own
signing clock, and a signature check that a forged frame cannot turn against the link.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
import time


def signing_key(text: str) -> bytes:
    """A 32-byte MAVLink 2 secret key: 64 hex digits as they are, else the
    SHA-256 of the passphrase (as MAVProxy's `signing setup` does)."""
    try:
        raw = bytes.fromhex(text)
        if len(raw) == 32:
            return raw
    except ValueError:
        pass
    return hashlib.sha256(text.encode()).digest()


SIGNATURE_TIMESTAMP = struct.Struct("<IH")  # 48-bit little-endian, 10 µs units
NEW_STREAM_SLACK = 6000 * 1000  # a new stream may be one minute behind our timestamp


def verify_signature_first(mav):
    """Check a frame's signature before its timestamp.

    pymavlink (2.4.x) records a stream's timestamp before it checks the signature,
    so one badly signed frame with a future timestamp makes every genuine frame of
    that stream "old" and the link goes deaf: a denial of service by anyone who
    can send to it. Here the timestamp is recorded only for a valid signature.
    """
    signing = mav.signing

    def check_signature(msgbuf, src_system, src_component) -> bool:
        digest = hashlib.sha256(signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(msgbuf[-6:])):
            return False
        low, high = SIGNATURE_TIMESTAMP.unpack(bytes(msgbuf[-12:-6]))
        timestamp = low + (high << 32)
        stream = (msgbuf[-13], src_system, src_component)
        last = signing.stream_timestamps.get(stream)
        if last is not None and timestamp <= last:
            return False  # a replay
        if last is None and timestamp + NEW_STREAM_SLACK < signing.timestamp:
            return False  # a new stream from the past: a replay
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        return True

    mav.check_signature = check_signature


def signing_timestamp() -> int:
    """MAVLink 2 signing time: 10 µs units since 2015-01-01."""
    return int((time.time() - 1_420_070_400) * 100_000)
