"""Helpers for tests over real loopback sockets."""

from __future__ import annotations

import socket
import threading
import time

from daemon.config import config_from_dict
from daemon.offline.player import free_udp_port  # noqa: F401 (tests import it from here)
from daemon.service.live import Service


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def head_on_pair(**sections):
    """(doc, alpha, bravo): two SyntheticVehicles 80 m apart at 10 m, closing head-on at
    5 m/s each (not started), and a service configuration listening to them on free UDP
    ports, scanning every 0.1 s; sections: more of its tables."""
    ports = [free_udp_port(), free_udp_port()]
    doc = {"drones": [{"name": "alpha", "url": f"udpin:127.0.0.1:{ports[0]}"},
                      {"name": "bravo", "url": f"udpin:127.0.0.1:{ports[1]}"}],
           "scan": {"interval_s": 0.1}, **sections}
    a = SyntheticVehicle(("127.0.0.1", ports[0]), (-40, 0, 10), (5, 0, 0), sysid=1)
    b = SyntheticVehicle(("127.0.0.1", ports[1]), (40, 0, 10), (-5, 0, 0), sysid=2)
    return doc, a, b


class ServiceThread:
    """A Service running in a thread of the test process (no signal handlers)."""

    def __init__(self, doc: dict):
        self.service = Service(config_from_dict(doc))
        self.results = []
        self.service.on_scan = lambda result, links: self.results.append(result)
        self.thread = threading.Thread(target=self.service.run, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.service.request_stop()
        self.thread.join(10)

    def events(self):
        return [e for r in list(self.results) for e in r.events]

    def wait_for(self, predicate, timeout_s=10.0):
        end = time.time() + timeout_s
        while time.time() < end:
            if predicate():
                return True
            time.sleep(0.05)
        return False


class SyntheticVehicle:
    """A vehicle on a UDP socket: HEARTBEAT at 1 Hz and GLOBAL_POSITION_INT at
    rate_hz along a straight line, in real time; records what comes back.

    position(t) -> (east, north, up) and velocity (m/s) for t seconds after start.
    boot(t) -> time_boot_s (default 100 + t) so tests can reboot the autopilot.
    send_if(t) -> False to drop frames (a dead radio).
    """

    def __init__(self, target, start_enu, vel_enu, sysid=1, rate_hz=10.0, boot=None,
                 send_if=None, extra=None, signer=None):
        from daemon.mav.dialect import mavlink
        from tests.mavlink_fixtures import gpi, heartbeat

        self.mavlink = mavlink
        self._gpi, self._heartbeat = gpi, heartbeat
        self.target = target
        self.start_enu, self.vel_enu = start_enu, vel_enu
        self.sysid, self.rate_hz = sysid, rate_hz
        self.boot = boot or (lambda t: 100.0 + t)
        self.send_if = send_if or (lambda t: True)
        self.extra = extra  # extra(t, sock) may send more frames
        self.encoder = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        if signer is not None:
            self.encoder.signing.secret_key = signer
            self.encoder.signing.sign_outgoing = True
            self.encoder.signing.timestamp = int((time.time() - 1_420_070_400) * 1e5)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.received = []
        self._stop = threading.Event()
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        if signer is not None:  # verify what comes back; keep unsigned frames to see them
            self._parser.signing.secret_key = signer
            self._parser.signing.allow_unsigned_callback = lambda _mav, _msgid: True
        self.thread = threading.Thread(target=self._run, daemon=True)

    def frame(self, msg) -> bytes:
        return msg.pack(self.encoder)

    def start(self):
        self.t0 = time.time()
        self.thread.start()
        return self

    def stop(self):
        self._stop.set()
        self.thread.join(5)
        self.sock.close()

    def _run(self):
        k = 0
        while not self._stop.is_set():
            t = k / self.rate_hz
            delay = self.t0 + t - time.time()
            if delay > 0:
                self._receive_for(delay)
            if self.send_if(t):
                if k % int(self.rate_hz) == 0:
                    self.sock.sendto(self.frame(self._heartbeat()), self.target)
                pos = [s + v * t for s, v in zip(self.start_enu, self.vel_enu)]
                msg = self._gpi(self.boot(t) * 1000, *pos, vel_enu=self.vel_enu)
                self.sock.sendto(self.frame(msg), self.target)
                if self.extra is not None:
                    self.extra(t, self.sock)
            k += 1

    def _receive_for(self, seconds):
        end = time.time() + seconds
        while time.time() < end:
            try:
                data = self.sock.recv(65535)
            except (TimeoutError, OSError):
                continue
            for msg in self._parser.parse_buffer(bytearray(data)) or []:
                if msg.get_type() != "BAD_DATA":
                    self.received.append((time.time(), msg))

    def texts(self):
        return [m.text for _, m in list(self.received) if m.get_type() == "STATUSTEXT"]
