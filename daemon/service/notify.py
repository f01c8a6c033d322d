"""systemd's notify protocol (sd_notify) over $NOTIFY_SOCKET: READY, WATCHDOG,
RELOADING, STOPPING. A no-op outside systemd. A datagram per call, so a
missing or dead socket never blocks the daemon."""

from __future__ import annotations

import os
import socket
import time


class Notifier:
    def __init__(self, environ=os.environ):
        address = environ.get("NOTIFY_SOCKET", "")
        if address.startswith("@"):  # abstract namespace
            address = "\0" + address[1:]
        self.address = address or None
        usec = environ.get("WATCHDOG_USEC", "")
        pid = environ.get("WATCHDOG_PID", "")
        mine = not pid or pid == str(os.getpid())
        self.watchdog_interval_s = int(usec) / 2e6 if usec.isdigit() and mine else None
        self._next_ping = 0.0

    def send(self, state: str) -> bool:
        if self.address is None:
            return False
        try:
            with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as s:
                s.setblocking(False)
                s.sendto(state.encode(), self.address)
            return True
        except OSError:
            return False

    def ready(self):
        self.send("READY=1")

    def reloading(self):
        # RELOADING=1 wants MONOTONIC_USEC since systemd 253 (Type=notify-reload).
        self.send(f"RELOADING=1\nMONOTONIC_USEC={time.monotonic_ns() // 1000}")

    def stopping(self):
        self.send("STOPPING=1")

    def status(self, text: str):
        self.send(f"STATUS={text}")

    def watchdog(self, now_mono_s: float):
        """Ping at half the watchdog interval; called from the scan loop, so a
        hung loop stops the pings and systemd restarts the service."""
        if self.watchdog_interval_s is not None and now_mono_s >= self._next_ping:
            self.send("WATCHDOG=1")
            self._next_ping = now_mono_s + self.watchdog_interval_s
