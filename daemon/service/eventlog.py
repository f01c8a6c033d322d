"""The event file: one JSON object per line, appended, flushed and synced per
event so that a crash loses at most the event being written. A failing disk is
reported and counted; alerting goes on."""

from __future__ import annotations

import logging
import os
from typing import BinaryIO

from daemon.service.events import to_json

log = logging.getLogger("uav_stca.eventlog")


class EventLog:
    def __init__(self, path: str | None):
        self.path = path
        self.failures = 0
        self.written = 0
        self._f: BinaryIO | None = None

    def write(self, event: dict) -> bool:
        if self.path is None:
            return False
        line = (to_json(event) + "\n").encode()
        try:
            if self._f is None:
                self._f = open(self.path, "ab")
            self._f.write(line)
            self._f.flush()
            os.fsync(self._f.fileno())
            self.written += 1
            return True
        except OSError as exc:
            self.failures += 1
            if self.failures == 1 or self.failures % 100 == 0:
                log.error("event file %s: cannot write (%s); %d events lost so far, "
                          "alerting continues", self.path, exc.strerror or exc, self.failures)
            self._close_quietly()
            return False

    def _close_quietly(self):
        f, self._f = self._f, None
        if f is not None:
            try:
                f.close()
            except OSError:
                pass

    def close(self):
        self._close_quietly()
