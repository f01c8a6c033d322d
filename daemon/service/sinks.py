"""Where the scans go: one output interface for the live service and replay.

A sink gets every scan's snapshot (`on_scan(result, links)`: links are the live service's
connection statuses, () in replay) and every event as it is emitted (`on_event(event)`,
stamped with the wall clock live), and is closed once at the end. `wants_paths` asks the
scan loop to put each drone's predicted path in the snapshot (a plan view draws them; a
headless service does not pay for them).

`Service(config, sinks=[...])` and `replay(..., sinks=[...])` take the same list. Here:
JSON lines, the log and the event file; the dashboard (daemon.dashboard.DashboardSink) and
the operators' MAVLink output (daemon.mav.operator_output.OperatorOutput) are sinks too.
"""

from __future__ import annotations

import logging

from daemon.service.eventlog import EventLog
from daemon.service.events import event_to_dict, event_to_text, to_json

log = logging.getLogger("uav_stca.service")


class Sink:
    """An output of the scans; every method is optional (does nothing here)."""

    wants_paths = False

    def on_scan(self, result, links=()) -> None:
        """Each scan's ScanResult (daemon.scan): live after the scan's events, in replay
        before them (a paced replay holds the scan back, then gives its events)."""

    def on_event(self, event) -> None:
        """Each AlertEvent (alerts.engine) as it is emitted."""

    def close(self) -> None:
        """The run is over (or the sink is replaced on a reload)."""


class CallbackSink(Sink):
    """Plain functions as a sink: on_scan(result, links), on_event(event)."""

    def __init__(self, on_scan=None, on_event=None, wants_paths: bool = True):
        self._scan, self._event = on_scan, on_event
        self.wants_paths = wants_paths

    def on_scan(self, result, links=()):
        if self._scan is not None:
            self._scan(result, links)

    def on_event(self, event):
        if self._event is not None:
            self._event(event)


class JsonLines(Sink):
    """Each event as one JSON object per line (docs/reference/events.md), flushed."""

    def __init__(self, stream):
        self.stream = stream

    def on_event(self, event):
        print(to_json(event_to_dict(event)), file=self.stream, flush=True)


class LogLines(Sink):
    """Each event as a readable log line: alerts and lost tracks at WARNING."""

    def on_event(self, event):
        level = logging.WARNING if event.event in ("alert", "track_lost") else logging.INFO
        log.log(level, "%s", event_to_text(event), extra={"stca_event": True})


class EventFile(Sink):
    """Each event appended to [service] events_file (daemon.service.eventlog)."""

    def __init__(self, path: str | None):
        self.log = EventLog(path)

    def on_event(self, event):
        self.log.write(event_to_dict(event))

    def close(self):
        self.log.close()


def wants_paths(sinks) -> bool:
    return any(s.wants_paths for s in sinks)
