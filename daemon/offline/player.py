"""A tlog played back as a live MAVLink link (the demo's vehicles, and the tests').

`TlogPlayer` sends the autopilot's own frames of one recorded tlog (the ground
station's frames are left out) over UDP at the recorded pace, optionally faster,
from one socket, as an autopilot's telemetry port would; whatever comes back on
that socket (the daemon's HEARTBEATs, STATUSTEXT, ...) is recorded with its
arrival time, which is what an operator behind that autopilot would see.
"""

from __future__ import annotations

import os
import socket
import threading
import time
from dataclasses import dataclass

from daemon.mav.dialect import mavlink, mavutil
from daemon.mav.source import SourceFilter


@dataclass(frozen=True)
class Received:
    arrival_s: float  # time.time() on arrival
    msg: object


def free_udp_port() -> int:
    """A UDP port on loopback that nothing uses now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def autopilot_messages(path: str):
    """(tlog time, message) of the tlog's autopilot (its ground station's frames
    and anything else left out), in order."""
    source = SourceFilter(name=os.path.basename(path))
    mlog = mavutil.mavlogfile(path)
    try:
        while (msg := mlog.recv_msg()) is not None:
            if msg.get_type() != "BAD_DATA" and source.accepts(msg, msg._timestamp):
                yield msg._timestamp, msg
    finally:
        mlog.close()


def autopilot_frames(path: str, start_unix: float | None = None, end_unix: float | None = None):
    """(tlog time, raw frame bytes) of the tlog's autopilot, in order."""
    return [(t, bytes(msg.get_msgbuf())) for t, msg in autopilot_messages(path)
            if (start_unix is None or t >= start_unix) and (end_unix is None or t <= end_unix)]


class TlogPlayer:
    """Plays frames to target (host, port) from its own UDP socket."""

    def __init__(self, frames, target: tuple[str, int], speed: float = 1.0,
                 bind: tuple[str, int] = ("127.0.0.1", 0), tlog_origin: float | None = None):
        """tlog_origin: the tlog time sent at start (default the first frame's); give
        several players the same one to keep their recorded timing to each other."""
        self.frames = frames
        self.tlog_origin = tlog_origin if tlog_origin is not None else (
            frames[0][0] if frames else 0.0)
        self.target = target
        self.speed = speed
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind)
        self.sock.settimeout(0.05)
        self.received: list[Received] = []
        self.sent = 0
        self.started_wall: float | None = None
        self._stop = threading.Event()
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._threads = [threading.Thread(target=self._play, daemon=True),
                         threading.Thread(target=self._listen, daemon=True)]
        self.done = threading.Event()
        self.paused = threading.Event()  # set: frames are dropped (a dead radio)

    @property
    def address(self):
        return self.sock.getsockname()

    def wall_time_of(self, tlog_t: float) -> float:
        """When a frame recorded at tlog_t is (or was) sent, in wall time."""
        assert self.started_wall is not None, "not started"
        return self.started_wall + (tlog_t - self.tlog_origin) / self.speed

    def start(self, at_wall: float | None = None):
        self.started_wall = at_wall if at_wall is not None else time.time()
        for t in self._threads:
            t.start()
        return self

    def stop(self):
        self._stop.set()
        for t in self._threads:
            t.join(2)
        self.sock.close()

    def _play(self):
        for t, frame in self.frames:
            delay = self.wall_time_of(t) - time.time()
            if delay > 0 and self._stop.wait(delay):
                break
            if self._stop.is_set():
                break
            if not self.paused.is_set():
                self.sock.sendto(frame, self.target)
                self.sent += 1
        self.done.set()

    def _listen(self):
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65535)
            except (TimeoutError, OSError):
                continue
            now = time.time()
            for msg in self._parser.parse_buffer(bytearray(data)) or []:
                if msg.get_type() != "BAD_DATA":
                    self.received.append(Received(now, msg))

    def statustexts(self):
        return [r for r in self.received if r.msg.get_type() == "STATUSTEXT"]
