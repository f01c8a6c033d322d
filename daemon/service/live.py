"""The live service: links in, scan loop, alerts out. `uav-stca run`.

Wiring, top to bottom: one Link per drone feeds (name, observation, arrival) into
an inbox; every t0 the ScanLoop (the same one replay uses) predicts every pair;
each scan's events go to stdout (--json), the log, the event file and, worded
per operator, back out on every involved drone's link.

Time: the scan loop runs on a steady clock (monotonic, expressed in unix
seconds from start), so a step of the host's wall clock cannot make tracks look
stale or fresh; events are stamped with the wall clock when they are emitted.
"""

from __future__ import annotations

import dataclasses
import logging
import queue
import signal
import threading
import time
from collections import Counter

from daemon.config import Config, load_config
from daemon.mav.dialect import mavlink
from daemon.mav.links import Link
from daemon.mav.operator_output import OperatorOutput
from daemon.mav.signing import signing_key
from daemon.scan import ScanLoop
from daemon.service.budget import ScanBudget
from daemon.service.events import summary_dict
from daemon.service.notify import Notifier
from daemon.service.sinks import CallbackSink, EventFile, JsonLines, LogLines, wants_paths
from daemon.site.report import zone_file_lines

log = logging.getLogger("uav_stca.service")

INBOX_SIZE = 100_000
MAX_DRAIN_S = 0.05  # the longest the loop reads the inbox before checking the clock
LINK_REJECTIONS = ("bad_frame", "bad_signature", "inbox_full")
LINK_IGNORED = ("other_source", "before_lock")
# With position_rate_hz set and an intent-aware model: the rate asked for the intent
# messages (daemon.tracking.intent; a claim is stale after 2 s), as a ground station asks for them.
INTENT_RATE_HZ = 2.0
BLIND_CHECK_SCANS = 40  # how often (scans) the service asks whether a drone is blind
BLIND_AFTER_POSITIONS = 50  # ... once this many positions came and none was accepted


class SteadyClock:
    """Unix-like seconds that never step: wall time at start + monotonic elapsed."""

    def __init__(self, wall=time.time, monotonic=time.monotonic):
        self._wall, self._mono = wall, monotonic
        self._wall0 = wall()
        self._mono0 = monotonic()

    def __call__(self) -> float:
        return self._wall0 + (self._mono() - self._mono0)

    def wall_offset(self) -> float:
        """How far the wall clock is from this clock now (s)."""
        return self._wall() - self()


def daemon_heartbeat():
    """The daemon's HEARTBEAT: an onboard controller with no autopilot, active."""
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
        mavlink.MAV_STATE_ACTIVE, 3)


class Service:
    """sinks (daemon.service.sinks): outputs of every scan and event besides the service's
    own (the log, [service] events_file, the operators' MAVLink output); json_out: a
    stream for JSON lines; on_scan(result, links): a function as a sink."""

    def __init__(self, config: Config, config_path: str | None = None, json_out=None,
                 on_scan=None, sinks=()):
        self.config_path = config_path
        self.sinks = list(sinks)
        if json_out is not None:
            self.sinks.insert(0, JsonLines(json_out))
        if on_scan is not None:
            self.sinks.append(CallbackSink(on_scan))
        self.plans: dict[str, str] = {}  # each drone's mission read, as of the last scan
        self.clock = SteadyClock()
        self.notify = Notifier()
        self.inbox: queue.Queue = queue.Queue(maxsize=INBOX_SIZE)
        self._stop = threading.Event()
        self._reload = threading.Event()
        self._links: dict[str, Link] = {}  # each drone's link (a shared one, once per drone)
        self.internal_errors = 0
        self.scan_timer = time.perf_counter  # what a scan costs (s): its budget's clock
        self._last_links: list = []  # the links' statuses when they stopped
        self._last_drones: list[dict] = []
        self._said_blind: set[str] = set()
        self._configure(config)

    # --- setup ---------------------------------------------------------------

    def _configure(self, config: Config):
        self.config = config
        # Predicted paths are drawn only where a sink wants them (a dashboard's plan view).
        self.loop = ScanLoop([d.name for d in config.drones], config,
                             draw_paths=wants_paths(self.sinks))
        self._tracked = set(self.loop.names)
        self.budget = ScanBudget(config.scan.interval_s, config.scan.budget_share)
        self._own_sinks(config)
        for line in zone_file_lines(config):
            log.log(logging.WARNING if "skipped" in line else logging.INFO, "%s", line)

    def _own_sinks(self, config: Config):
        """The service's own outputs, (re)made for a configuration: the log, the event
        file, the operators' MAVLink output."""
        self.eventfile = EventFile(config.service.events_file)
        self.operators = OperatorOutput(config.output, self.loop.names,
                                        config.site.min_height_m or None, self.loop.zone_labels,
                                        self.links)
        self._outputs = [LogLines(), self.eventfile, *self.sinks, self.operators]

    @property
    def links(self) -> dict[str, Link]:
        return self._links

    @links.setter
    def links(self, links: dict[str, Link]):
        """Kept in the same dict: the operators' output holds it."""
        self._links.clear()
        self._links.update(links)

    @property
    def eventlog(self):
        """The event file's writer (its path, written and failures counts)."""
        return self.eventfile.log

    def add_sink(self, sink):
        """Another output, from the next scan on (a dashboard attached to a built Service):
        a sink that wants predicted paths gets them from then on."""
        self.sinks.append(sink)
        self._outputs.insert(-1, sink)
        if sink.wants_paths:
            self.loop.draw_paths = True

    @property
    def on_scan(self):
        return None

    @on_scan.setter
    def on_scan(self, function):
        """service.on_scan = f(result, links): as add_sink(CallbackSink(f))."""
        self.add_sink(CallbackSink(function))

    def _start_links(self):
        out = self.config.output
        for drones in link_groups(self.config.drones):
            first = drones[0]  # a shared url: one connection, the same link settings
            key = signing_key(first.signing_key) if first.signing_key else None
            link = Link(drones, self.inbox, self.clock, identity=out.identity,
                        daemon_sysid=out.sysid, daemon_compid=out.compid,
                        heartbeat_msg=daemon_heartbeat(), key=key,
                        require_signed=first.require_signed,
                        intent_rate_hz=INTENT_RATE_HZ if self.loop.uses_intent else 0.0)
            for drone in drones:
                self.links[drone.name] = link
            link.start()

    def _stop_links(self):
        for link in self.unique_links():
            link.stop()
        self.links = {}

    def unique_links(self) -> list[Link]:
        """Each connection once (drones sharing a url share a Link)."""
        return list({id(link): link for link in self.links.values()}.values())

    # --- control -------------------------------------------------------------

    def request_stop(self, *_):
        self._stop.set()

    def wait_stop(self, timeout_s: float | None = None) -> bool:
        """Block until a stop is requested (True) or timeout_s passes (False)."""
        return self._stop.wait(timeout_s)

    def summary(self) -> dict:
        """The replay schema's summary, for what this run has seen so far."""
        links = self.link_statuses() or self._last_links
        rejected, ignored = Counter(self.loop.rejected), Counter[str]()
        for status in links:
            for key, n in status.counts.items():
                if key in LINK_REJECTIONS and n:
                    rejected[key] += n
                elif key in LINK_IGNORED and n:
                    ignored[key] += n
        summary = summary_dict(sum(s.messages for s in links), self.loop.positions, rejected,
                               ignored, self.loop.alerts, self.loop.active_alerts())
        summary["positions_accepted"] = self.loop.tracker.accepted
        summary["drones"] = self._drone_rows() if self.links else self._last_drones
        summary["links"] = {s.name: dict(sorted(s.counts.items())) for s in links}
        if self.budget.times_degraded:
            summary["degraded_scans"] = self.budget.degraded_scans
        if self.eventlog.path is not None:
            summary["event_file"] = {"written": self.eventlog.written,
                                     "failures": self.eventlog.failures}
        return summary

    def _drone_rows(self) -> list[dict]:
        """Each drone as replay's summary gives it: its autopilot, its positions."""
        rows = []
        for d in self.config.drones:
            link = self.links.get(d.name)
            source = link.sources.get(d.name) if link is not None else None
            rows.append({"name": d.name,
                         "sysid": source.sysid if source is not None else d.sysid,
                         "compid": source.compid if source is not None else d.compid,
                         "positions_received": self.loop.positions_by[d.name],
                         "positions_accepted": self.loop.tracker.tracks[d.name].plots,
                         "tracked_s": round(self.loop.tracked_scans[d.name]
                                            * self.config.scan.interval_s, 3)})
        return rows

    def _say_blind(self, rows: list[dict], least: int = 1):
        """A drone whose autopilot sent positions (least of them at least) of which none was
        accepted, named once with what it heard and why (daemon.tracking.tracker's
        reasons): while running, and at the end."""
        for row in rows:
            if row["name"] in self._said_blind:
                continue
            if row["positions_received"] >= least and not row["positions_accepted"]:
                self._said_blind.add(row["name"])
                track = self.loop.tracker.tracks[row["name"]]
                if track.pending:
                    why = f"{len(track.pending)} held for a site origin that never came"
                else:
                    reason, n = max(track.rejected_by.items(), key=lambda kv: kv[1])
                    why = f"{n} rejected as {reason}"
                log.warning("%s: nothing tracked: %d positions from sysid %s compid %s, none "
                            "accepted: %s", row["name"], row["positions_received"], row["sysid"],
                            row["compid"], why)

    def request_reload(self, *_):
        self._reload.set()

    def install_signal_handlers(self):
        signal.signal(signal.SIGTERM, self.request_stop)
        signal.signal(signal.SIGINT, self.request_stop)
        signal.signal(signal.SIGHUP, self.request_reload)

    # --- the loop ------------------------------------------------------------

    def run(self, duration_s: float | None = None) -> int:
        """Run until SIGTERM / SIGINT (or for duration_s); returns the exit code."""
        self._start_links()
        self.notify.ready()
        log.info("running: %d drones, %s %g m / %g m, p = %g s, t0 = %g s",
                 len(self.config.drones), self.config.model.shape,
                 self.config.model.horizontal_m, self.config.model.vertical_m,
                 self.config.model.lookahead_s, self.config.scan.interval_s)
        end = None if duration_s is None else time.monotonic() + duration_s
        next_scan = time.monotonic() + self.config.scan.interval_s
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                if end is not None and now >= end:
                    break
                if self._reload.is_set():
                    self._do_reload()
                    next_scan = time.monotonic() + self.config.scan.interval_s
                self._drain(min(next_scan, now + MAX_DRAIN_S))
                now = time.monotonic()
                if now >= next_scan:
                    self._scan()
                    next_scan += self.config.scan.interval_s
                    if next_scan < now:  # fell behind (a suspended host): skip, don't burst
                        log.warning("scan loop %.2f s behind; skipping missed scans",
                                    now - next_scan)
                        next_scan = now + self.config.scan.interval_s
                self.notify.watchdog(now)
        finally:
            self.notify.stopping()
            self._last_links = self.link_statuses()
            self._last_drones = self._drone_rows()  # while the links say whom they heard
            self._stop_links()
            for sink in self._outputs:
                sink.close()
            summary = self.summary()
            self._say_blind(self._last_drones)
            rejected = ", ".join(f"{k} {v}" for k, v in summary["rejected"].items()) or "none"
            ignored = ", ".join(f"{k} {v}" for k, v in summary["ignored"].items()) or "none"
            log.info("stopped: %d messages, %d positions, %d alerts; rejected: %s; ignored: %s",
                     summary["messages"], summary["positions"], summary["alerts"], rejected,
                     ignored)
        return 0

    def _drain(self, until_mono: float):
        while True:
            timeout = until_mono - time.monotonic()
            if timeout <= 0:
                return
            try:
                name, obs, arrival = self.inbox.get(timeout=timeout)
            except queue.Empty:
                return
            if name in self._tracked:
                try:
                    self.loop.feed(name, obs, arrival)
                except Exception:  # a bug on one observation must not stop the service
                    self._internal_error(f"feeding {type(obs).__name__}")

    def _scan(self):
        probing = self.budget.probing()
        self.loop.degraded = self.budget.degraded and not probing
        started = self.scan_timer()
        try:
            result = self.loop.scan(self.clock())
        except Exception:  # a bug must not stop the alerting of the next scan
            self._internal_error("scan")
            return
        finally:
            self.budget.after_scan(self.scan_timer() - started, probing)
        wall = self.clock.wall_offset()
        for event in result.events:
            stamped = dataclasses.replace(event, time_s=event.time_s + wall)
            for sink in self._outputs:
                self._guarded(sink.on_event, stamped)
        self.plans = dict(result.plans)
        if self.loop.scans % BLIND_CHECK_SCANS == 0:
            self._say_blind(self._drone_rows(), BLIND_AFTER_POSITIONS)
        links = self.link_statuses()
        for sink in self._outputs:
            self._guarded(sink.on_scan, result, links)

    def _guarded(self, call, *args):
        """One output failing must not keep the others (the operators) from theirs."""
        try:
            call(*args)
        except Exception:
            self._internal_error(f"output {type(getattr(call, '__self__', call)).__name__}")

    def _internal_error(self, what: str):
        self.internal_errors += 1
        if self.internal_errors == 1 or self.internal_errors % 100 == 0:
            log.exception("%s failed (%d internal errors so far); the loop goes on", what,
                          self.internal_errors)

    def _do_reload(self):
        self._reload.clear()
        self.notify.reloading()
        try:
            config = load_config(self.config_path) if self.config_path else self.config
        except Exception as exc:
            log.error("reload failed, keeping the running configuration: %s", exc)
            self.notify.ready()
            return
        if config.drones == self.config.drones:
            # Same links: keep them and the tracks, take the new model and alerting.
            self.config = config
            self.loop.reconfigure(config)
            self.budget = ScanBudget(config.scan.interval_s, config.scan.budget_share)
            self.eventfile.close()
            self._own_sinks(config)
        else:
            log.warning("reload: the drones changed; reopening every link, tracks restart")
            self._stop_links()
            self.eventfile.close()
            self._configure(config)
            self._start_links()
        log.warning("configuration reloaded from %s", self.config_path)
        self.notify.ready()

    def heard(self, name: str) -> bool:
        """Whether the drone named has a track yet."""
        return self.loop.heard(name)

    def link_statuses(self):
        """One status per connection (a shared link once, naming its drones)."""
        return [link.status() for link in self.unique_links()]


def link_groups(drones) -> list[tuple]:
    """The drones in configuration order, grouped by url: one group per connection."""
    groups: dict[str, list] = {}
    for drone in drones:
        groups.setdefault(drone.url, []).append(drone)
    return [tuple(g) for g in groups.values()]
