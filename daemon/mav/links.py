"""MAVLink connections, each on its own threads: one per drone, or one shared.

A `Link` opens any pymavlink connection string, reads frames on a reader
thread and hands what each drone's autopilot says, decoded into the project's own
types (daemon.mav.decode), to the scan loop's inbox; a
writer thread sends what the daemon has to say (its HEARTBEAT at 1 Hz, alerts)
from a bounded queue. A link that fails is reopened with backoff; nothing a
link does can block the scan loop or another link.

A link usually carries one drone. A router endpoint or a shared radio carries
several: the [[drones]] entries that give the same url share one Link, told
apart by their sysid, and what the daemon sends for each drone's operator goes
out as that drone's identity.

UDP datagrams are parsed each on their own: a truncated or garbage datagram
cannot swallow the valid frames of the next one (pymavlink's stream parser
keeps a partial frame across reads).
"""

from __future__ import annotations

import logging
import queue
import select
import threading
import time
from collections import Counter, deque
from dataclasses import dataclass

from daemon.autopilots import profile_for
from daemon.mav.autopilot_reads import AutopilotReads
from daemon.mav.decode import decode
from daemon.mav.dialect import mavlink, mavutil
from daemon.mav.link_writer import LinkWriter
from daemon.mav.outbound import ICAO_BASE
from daemon.mav.signing import verify_signature_first
from daemon.mav.socket_drops import socket_drops
from daemon.mav.source import SourceFilter
from daemon.mav.urls import link_kind
from daemon.settings.schema import DroneConfig

log = logging.getLogger("uav_stca.links")

INTENT_MESSAGE_IDS = (mavlink.MAVLINK_MSG_ID_MISSION_CURRENT,  # daemon.tracking.intent reads these
                      mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT,
                      mavlink.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT)
BACKOFF_S = (0.5, 1.0, 2.0, 5.0, 10.0, 30.0)
READ_TIMEOUT_S = 0.2
LOCAL_FRAME = ("POSITION_TARGET_LOCAL_NED", "LOCAL_POSITION_NED")  # decoded from a PX4 only
DROPS_CHECK_S = 5.0  # how often a UDP link asks the kernel what it dropped
DROPS_WARN_S = 60.0  # at most one warning a minute about them
# The daemon's own traffic reports (ADSB_VEHICLE, its synthetic ICAO addresses) sent
# back by an autopilot: PX4 passes each on once; faster than this is a routing loop.
ECHO_STORM_PER_S = 20
ECHO_WARN_EVERY_S = 60.0


@dataclass(frozen=True)
class LinkStatus:
    """What the dashboard shows of a link. state: connecting, up or down.
    name: the drone's name, or the drones' names joined by "+" on a shared link."""

    name: str
    state: str
    messages: int
    last_message_s: float | None
    counts: dict
    drones: tuple[str, ...] = ()


class Link:
    """A connection carrying one drone, or several told apart by sysid. `inbox`
    receives (drone name, observation, arrival_s) tuples (daemon.tracking.observations) with
    arrival_s from
    `clock`; `send(msg, drone)` queues a message for that drone's operator.

    identity "vehicle" sends as the drone's own sysid (known once its autopilot
    is heard) with the daemon's compid, so ground stations that show only their
    vehicle's STATUSTEXT (QGroundControl) show it; "daemon" sends as
    daemon_sysid / daemon_compid and impersonates nothing.
    """

    def __init__(self, drones, inbox: queue.Queue, clock, *,
                 identity: str = "vehicle", daemon_sysid: int = 250, daemon_compid: int = 196,
                 heartbeat_msg=None,
                 position_rate_hz: float | None = None, intent_rate_hz: float = 0.0,
                 key: bytes | None = None, require_signed: bool = False):
        self.drones: tuple[DroneConfig, ...] = (
            (drones,) if isinstance(drones, DroneConfig) else tuple(drones))
        self.drone = self.drones[0]  # url and baud are the link's, the same for all
        self.name = "+".join(d.name for d in self.drones)
        self.inbox = inbox
        self.clock = clock
        sysids = {d.sysid for d in self.drones}
        self.sources = {d.name: SourceFilter(d.sysid, d.compid, d.name, siblings=sysids)
                        for d in self.drones}
        self.heartbeat_msg = heartbeat_msg
        # One rate per drone: its own position_rate_hz unless the caller gives one for all.
        self.position_rate_hz = {d.name: d.position_rate_hz if position_rate_hz is None
                                 else position_rate_hz for d in self.drones}
        # With a position rate asked for, the intent messages too (0: not), see rate_requests.
        self.intent_rate_hz = intent_rate_hz
        self.key = key
        self.require_signed = require_signed
        self.counts: Counter = Counter()
        self.messages = 0
        self.last_message_s: float | None = None
        self.drone_messages: Counter = Counter()
        self.drone_last_message_s: dict[str, float] = {}
        self.state = "connecting"
        self.identity = identity
        self._conn = None
        self._conn_lock = threading.Lock()
        self._stop = threading.Event()
        self.writer = LinkWriter(self.name, self.drones[0].name, self.sources, identity=identity,
                                 daemon_sysid=daemon_sysid, daemon_compid=daemon_compid,
                                 heartbeat_msg=heartbeat_msg, key=key, conn=self._current,
                                 counts=self.counts)
        self._threads = [
            threading.Thread(target=self._read_loop, name=f"link-{self.name}-rx", daemon=True),
            threading.Thread(target=self.writer.loop, args=(self._stop,),
                             name=f"link-{self.name}-tx", daemon=True),
        ]
        self._rate_requested: set[str] = set()
        self._daemon_sysid = daemon_sysid
        self._autopilot: dict[str, int] = {}  # each drone's HEARTBEAT autopilot (MAV_AUTOPILOT)
        # What is read of each drone's autopilot, per kind the drones and how often.
        self._reads = AutopilotReads(
            self.name, {"fence": {d.name: d.fence_poll_s for d in self.drones if d.fence},
                        "mission": {d.name: d.mission_poll_s for d in self.drones if d.mission}},
            self.sources, self._autopilot, daemon_sysid, self.send, self._put, self.counts)
        self._echoes = _Echoes(self.name, self.counts)

    @property
    def source(self) -> SourceFilter:
        """The first (on a one-drone link, the only) drone's source filter."""
        return self.sources[self.drones[0].name]

    # --- control -------------------------------------------------------------

    def start(self):
        for t in self._threads:
            t.start()

    def stop(self, timeout_s: float = 2.0):
        self._stop.set()
        for t in self._threads:
            t.join(timeout_s)
        self._close()

    def status(self) -> LinkStatus:
        return LinkStatus(self.name, self.state, self.messages, self.last_message_s,
                          dict(self.counts), tuple(self.sources))

    def drone_status(self, name: str) -> LinkStatus:
        """The link as one of its drones sees it: the link's state and counters, that
        drone's messages."""
        return LinkStatus(name, self.state, self.drone_messages[name],
                          self.drone_last_message_s.get(name), dict(self.counts), (name,))

    def send(self, msg, drone: str | None = None, as_daemon: bool = False) -> bool:
        """Queue a message for a drone's operator (daemon.mav.link_writer.LinkWriter.send:
        on a one-drone link, drone may be left out)."""
        return self.writer.send(msg, drone, as_daemon)

    def _current(self):
        """The connection, or None while the link is down (the writer's)."""
        with self._conn_lock:
            return self._conn

    # --- reading -------------------------------------------------------------

    def _close(self):
        with self._conn_lock:
            conn, self._conn = self._conn, None
        if conn is not None:
            try:
                conn.close()
            except OSError:
                pass

    def _read_loop(self):
        failures = 0
        while not self._stop.is_set():
            try:
                conn = _open(self.drone, self.key, self.require_signed)
            except Exception as exc:  # any failure to open: log, back off, retry
                self._down(f"cannot open {self.drone.url}: {exc}", failures)
                failures += 1
                continue
            with self._conn_lock:
                self._conn = conn
            self._rate_requested.clear()  # a new connection may be a rebooted autopilot
            self.state = "up"
            log.info("%s: link open (%s)", self.name, self.drone.url)
            failures = 0
            try:
                self._read_until_error(conn)
            except Exception as exc:  # the link died: reconnect
                self._close()
                self._down(f"link failed: {exc}", failures)
                failures += 1

    def _down(self, why: str, failures: int):
        self.state = "down"
        self.counts["link_failures"] += 1
        delay = BACKOFF_S[min(failures, len(BACKOFF_S) - 1)]
        log.warning("%s: %s; retrying in %.1f s", self.name, why, delay)
        self._stop.wait(delay)

    def _read_until_error(self, conn):
        kind = link_kind(self.drone.url)
        drops = _Drops(self.name, self.counts) if kind == "udp" else None
        while not self._stop.is_set():
            if drops is not None:
                drops.check(conn.port, time.monotonic())
            fd = conn.fd
            if fd is None:  # a serial port without a selectable descriptor
                time.sleep(0.01)
            elif not select.select([fd], [], [], READ_TIMEOUT_S)[0]:
                continue
            data = _read_chunk(conn, kind)
            if not data:
                continue
            arrival = self.clock()
            msgs = (parse_datagram(conn.mav, data) if kind == "udp"
                    else conn.mav.parse_buffer(bytearray(data)) or [])
            for msg in msgs:
                try:
                    self._handle(msg, arrival)
                except Exception:  # a bug on one message: count it, keep the link
                    self._internal_error(msg)

    def _internal_error(self, msg):
        """A message whose handling raised. Reconnecting would meet the same message
        (or its like) again and loop for ever: the link goes on, the error is counted
        and logged (the first, then every 100th)."""
        self.counts["internal_errors"] += 1
        n = self.counts["internal_errors"]
        if n == 1 or n % 100 == 0:
            log.exception("%s: handling a %s failed (%d so far); the link goes on",
                          self.name, _type_of(msg), n)

    def _handle(self, msg, arrival: float):
        kind = msg.get_type()
        if kind == "BAD_DATA":
            reason = str(getattr(msg, "reason", ""))
            self.counts["bad_signature" if "signature" in reason else "bad_frame"] += 1
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT") and self._command_to_a_drone(msg, arrival):
            return
        name = self._drone_of(msg, arrival)
        if name is None:
            return
        self.messages += 1
        self.last_message_s = arrival
        self.drone_messages[name] += 1
        self.drone_last_message_s[name] = arrival
        if kind == "HEARTBEAT":
            self._autopilot[name] = msg.autopilot  # which fence read suits it
        elif kind == "ADSB_VEHICLE" and ICAO_BASE <= msg.ICAO_address < ICAO_BASE + 256:
            self._echoes.heard(name, arrival)
        if (kind == "HEARTBEAT" and self.position_rate_hz[name] > 0
                and name not in self._rate_requested):
            self._rate_requested.add(name)
            for request in rate_requests(self.sources[name], self.position_rate_hz[name],
                                         self.intent_rate_hz):
                self.send(request, name)
        self._reads.on_message(name, msg, kind, arrival)
        if kind in LOCAL_FRAME and not profile_for(self._autopilot.get(name)).local_frame:
            return  # only an autopilot reporting its target locally is read there (as replay)
        obs = decode(msg)
        if obs is not None:  # else nothing the tracker reads
            self._put(name, obs, arrival)

    def _put(self, name: str, obs, arrival: float):
        """An observation of name's autopilot to the inbox (counted when full)."""
        try:
            self.inbox.put_nowait((name, obs, arrival))
        except queue.Full:
            self.counts["inbox_full"] += 1

    def _command_to_a_drone(self, msg, arrival: float) -> bool:
        """A ground station's take-off command to one of this link's autopilots (a link it
        shares, a router's): to that drone's inbox, as what its autopilot was told to do."""
        obs = decode(msg)
        if obs is None:
            return False
        for name, source in self.sources.items():
            if source.locked and source.sysid == obs.target_system:
                self._put(name, obs, arrival)
                return True
        return False

    def _drone_of(self, msg, arrival: float) -> str | None:
        """The drone whose autopilot sent msg, or None (counted as ignored)."""
        found = None
        for name, source in self.sources.items():
            if source.accepts(msg, arrival) and found is None:
                found = name
        if found is None:
            self.counts[self._ignore_reason(msg)] += 1
        return found

    def _ignore_reason(self, msg) -> str:
        if len(self.sources) == 1:
            return self.source.ignore_reason
        for source in self.sources.values():  # a shared link: every drone has its sysid
            if source.sysid == msg.get_srcSystem():
                return source.ignore_reason
        return "other_source"


def _open(drone: DroneConfig, key: bytes | None, require_signed: bool):
    """A pymavlink connection to the drone's url, robust parsing, and with a key its
    signatures checked (unsigned frames refused where require_signed)."""
    conn = mavutil.mavlink_connection(drone.url, baud=drone.baud, source_system=255,
                                      source_component=0, robust_parsing=True,
                                      autoreconnect=False, retries=0)
    conn.mav.robust_parsing = True
    if key is not None:
        conn.mav.signing.secret_key = key
        conn.mav.signing.sign_outgoing = False
        allow = not require_signed
        conn.mav.signing.allow_unsigned_callback = lambda _mav, _msgid: allow
        verify_signature_first(conn.mav)
    return conn


def rate_requests(source: SourceFilter, position_rate_hz: float, intent_rate_hz: float):
    """SET_MESSAGE_INTERVAL for GLOBAL_POSITION_INT and, with intent_rate_hz, for the
    intent messages (an ArduPilot port streams nothing it was not asked for): the only
    command the daemon ever sends, and only when configured. It changes telemetry rates,
    nothing else."""
    rates = [(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, position_rate_hz)]
    if intent_rate_hz > 0:
        rates += [(msgid, intent_rate_hz) for msgid in INTENT_MESSAGE_IDS]
    return [mavlink.MAVLink_command_long_message(
        source.sysid, source.compid, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msgid,
        1e6 / rate_hz, 0, 0, 0, 0, 0) for msgid, rate_hz in rates]


class _Echoes:
    """The daemon's own ADSB_VEHICLE reports sent back by an autopilot (counted). Many a
    second: a loop, most likely PX4s behind one router passing each other's traffic reports
    on, which grows until links overflow: warned, once a minute at most."""

    def __init__(self, link_name: str, counts: Counter):
        self.link_name, self.counts = link_name, counts
        self._times: deque = deque()  # arrival times of the last second's echoes
        self._warned_s = -float("inf")

    def heard(self, name: str, arrival: float):
        self.counts["adsb_echo"] += 1
        echoes = self._times
        echoes.append(arrival)
        while arrival - echoes[0] > 1.0:
            echoes.popleft()
        if len(echoes) > ECHO_STORM_PER_S and arrival - self._warned_s >= ECHO_WARN_EVERY_S:
            self._warned_s = arrival
            self.counts["adsb_echo_storm"] += 1
            log.warning("%s: %s's autopilot sends the daemon's own ADSB_VEHICLE reports back, "
                        "%d in the last second: a routing loop (PX4 passes traffic reports "
                        "on: block ADSB_VEHICLE (246) into the autopilots at the router, see "
                        "docs/guide/wiring.md, or set [output] adsb_vehicle = false)",
                        self.link_name, name, len(echoes))


class _Drops:
    """The datagrams the kernel dropped for one UDP connection, asked every DROPS_CHECK_S:
    each new one counted (socket_drops), a warning at most every DROPS_WARN_S."""

    def __init__(self, name: str, counts: Counter):
        self.name, self.counts = name, counts
        self.seen = 0  # the socket's total when last asked
        self.next_s = 0.0
        self.warned_s = -DROPS_WARN_S

    def check(self, sock, now_s: float):
        if now_s < self.next_s:
            return
        self.next_s = now_s + DROPS_CHECK_S
        total = socket_drops(sock)
        if total is None:
            return
        new, self.seen = total - self.seen, total
        if new <= 0:
            return
        self.counts["socket_drops"] += new
        if now_s - self.warned_s >= DROPS_WARN_S:
            self.warned_s = now_s
            log.warning("%s: %d datagrams lost in the socket (%d so far): the daemon did "
                        "not read them in time (a reader falling behind, or a receive "
                        "buffer too small for this link's rate)", self.name, new,
                        self.counts["socket_drops"])




def _type_of(msg) -> str:
    try:
        return msg.get_type()
    except Exception:
        return "message"




def _read_chunk(conn, kind: str) -> bytes:
    """One read: a whole datagram for UDP, up to 4 KiB of a stream otherwise.

    TCP is read from the socket directly: pymavlink's mavtcp prints to stdout
    on EOF, which would corrupt the daemon's JSON output, and its tcpin spins
    on a peer that closed.
    """
    if kind == "udp":
        return conn.recv()
    if kind == "tcpin" and conn.port is None:
        conn.recv(0)  # accepts a waiting client, if any
        return b""
    try:
        data = conn.port.recv(4096) if kind in ("tcp", "tcpin") else conn.recv(4096)
    except BlockingIOError:
        return b""
    if kind == "tcp" and not data:
        raise ConnectionError("closed by the other end")
    if kind == "tcpin" and not data:  # the client left: listen for the next
        conn.port.close()
        conn.port = None
        conn.fd = conn.listen.fileno()
    return data


def parse_datagram(mav, data: bytes) -> list:
    """The messages of one UDP datagram (BAD_DATA for what is not a frame). A
    datagram holds whole frames, so a partial frame at its end is garbage and is
    dropped: it must not swallow the start of the next datagram."""
    try:
        return mav.parse_buffer(bytearray(data)) or []
    finally:
        _reset_parser(mav)


def _reset_parser(mav):
    """Forget any partial frame at a datagram's end (see module docstring)."""
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = mavlink.HEADER_LEN_V1 + 2
    mav.have_prefix_error = False
