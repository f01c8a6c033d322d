"""A ground station's link, recorded: a relay between the ground-station software
(MAVSDK) and the vehicle side (an autopilot's TCP port, or a router's UDP
endpoint) that writes a tlog of everything on it, MAVProxy-style: both
directions, each frame behind an 8-byte big-endian microsecond timestamp of
when the ground station got (or sent) it.

The tlog is therefore what that drone's operator received, and the check of
"did the alert reach the operator" reads it. `cut()` / `restore()` make the
link dead for a while (a radio out of range) without touching either side.
"""

from __future__ import annotations

import logging
import select
import socket
import struct
import threading
import time
from pathlib import Path

from daemon.mav.dialect import mavlink

log = logging.getLogger("uav_stca.relay")
RECEIVE_BUFFER_BYTES = 4 << 20  # the kernel caps it at net.core.rmem_max


class _Tlog:
    """Frames from both directions into one tlog, with a lock."""

    def __init__(self, path: Path):
        self.file = open(path, "wb")
        self.lock = threading.Lock()
        self.parsers = {}
        self.frames = 0
        self.listeners: list = []  # called (direction, msg) for every message, on its thread

    def feed(self, direction: str, data: bytes):
        parser = self.parsers.get(direction)
        if parser is None:
            parser = self.parsers[direction] = mavlink.MAVLink(None)
            parser.robust_parsing = True
        stamp = struct.pack(">Q", int(time.time() * 1e6))
        for msg in parser.parse_buffer(bytearray(data)) or []:
            if msg.get_type() == "BAD_DATA":
                continue
            with self.lock:
                self.file.write(stamp + bytes(msg.get_msgbuf()))
                self.frames += 1
            for listener in self.listeners:
                listener(direction, msg)

    def close(self):
        with self.lock:
            self.file.close()


class _Relay:
    """A relay's thread (its _run, until stop) and its cut: while cut, nothing passes."""

    def __init__(self, name: str):
        self._cut = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def _run(self):
        raise NotImplementedError

    def start(self):
        self._thread.start()
        return self

    def cut(self):
        self._cut.set()

    def restore(self):
        self._cut.clear()

    def _join(self):
        self._stop.set()
        self._thread.join(3)


class TcpRelay(_Relay):
    """Listens on 127.0.0.1:port for the ground-station software and connects to the
    vehicle's TCP port (again and again: an autopilot that restarts comes back)."""

    def __init__(self, upstream: tuple[str, int], tlog_path: Path):
        super().__init__("tcp-relay")
        self.upstream = upstream
        self.tlog = _Tlog(tlog_path)
        self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.server.bind(("127.0.0.1", 0))
        self.server.listen(1)
        self.port = self.server.getsockname()[1]
        self.connects = 0

    def _connect_upstream(self):
        while not self._stop.is_set():
            try:
                s = socket.create_connection(self.upstream, timeout=1.0)
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self.connects += 1
                return s
            except OSError:
                self._stop.wait(0.5)
        return None

    def _run(self):
        client = None
        up = self._connect_upstream()
        while not self._stop.is_set() and up is not None:
            socks = [up, self.server] + ([client] if client else [])
            ready = select.select(socks, [], [], 0.2)[0]
            if self.server in ready:
                if client is not None:
                    client.close()
                client, _ = self.server.accept()
                client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if up in ready:
                data = self._recv(up)
                if data is None:  # the autopilot went away: wait for it to come back
                    up.close()
                    log.info("relay: upstream %s closed; reconnecting", self.upstream)
                    up = self._connect_upstream()
                    continue
                if not self._cut.is_set():
                    self.tlog.feed("in", data)
                    if client is not None:
                        self._send(client, data)
            if client is not None and client in ready:
                data = self._recv(client)
                if data is None:
                    client.close()
                    client = None
                elif not self._cut.is_set():
                    self.tlog.feed("out", data)
                    self._send(up, data)
        for s in (up, client, self.server):
            if s is not None:
                s.close()

    @staticmethod
    def _recv(sock) -> bytes | None:
        try:
            data = sock.recv(65536)
        except OSError:
            return None
        return data or None

    @staticmethod
    def _send(sock, data: bytes):
        try:
            sock.sendall(data)
        except OSError:
            pass

    def stop(self):
        self._join()
        self.tlog.close()


class UdpRelay(_Relay):
    """A router's UDP endpoint on one side (router sends to 127.0.0.1:port), the
    ground-station software on the other (it listens on gcs_port).

    With `upstream` (host, port) given instead, the vehicle side is fixed and waits to be
    talked to (PX4's GCS link; a router's server endpoint): the ground-station software
    sends first, to 127.0.0.1:port, and gets the vehicle side's answers back."""

    def __init__(self, gcs_port: int | None, tlog_path: Path, port: int = 0,
                 upstream: tuple[str, int] | None = None):
        super().__init__("udp-relay")
        self.gcs = ("127.0.0.1", gcs_port) if gcs_port is not None else None
        self.tlog = _Tlog(tlog_path)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # Room for seconds of an autopilot's stream: this thread shares the interpreter
        # with the daemon and the ground stations, and a datagram the kernel drops is
        # missing from what the operator received.
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        self.sock.bind(("127.0.0.1", port))
        self.port = self.sock.getsockname()[1]
        self.upstream = upstream
        self.fixed_upstream = upstream is not None

    def _run(self):
        while not self._stop.is_set():
            if not select.select([self.sock], [], [], 0.2)[0]:
                continue
            try:
                data, addr = self.sock.recvfrom(65536)
            except OSError:
                continue
            if self._cut.is_set():
                continue
            if self.fixed_upstream:
                from_gcs = addr != self.upstream
                if from_gcs:
                    self.gcs = addr
            else:
                from_gcs = addr == self.gcs
                if not from_gcs:
                    self.upstream = addr
            if from_gcs:
                self.tlog.feed("out", data)
                if self.upstream is not None:
                    self.sock.sendto(data, self.upstream)
            else:
                self.tlog.feed("in", data)
                if self.gcs is not None:
                    self.sock.sendto(data, self.gcs)

    def stop(self):
        self._join()
        self.sock.close()
        self.tlog.close()
