"""A real ArduCopter's own fence, read by the daemon's link on a second port: a ground
station on SERIAL0 uploads a fence (an inclusion polygon and an exclusion circle); the
daemon (`fence = true`) on SERIAL1 reads it, read-only, and its scan places the zones of
that drone; and the mission the ground station uploaded (`mission = true`), with its
WPNAV_* parameters. Skipped, saying how to get it, where no ArduCopter SITL is found."""

import math
import queue
import struct
import time

import pymap3d
import pytest

from daemon.config import DroneConfig, config_from_dict
from daemon.mav.dialect import mavlink, mavutil
from daemon.mav.links import Link
from daemon.scan import ScanLoop
from daemon.site.files import CIRCLE_EXCLUSION, POLYGON_INCLUSION
from daemon.tracking.intent import plan_stops
from daemon.tracking.observations import FenceReport, PlanReport
from sitl_scenarios.ardupilot import Autopilot, Home, free_instances
from tests.sitl_helpers import ARDUCOPTER, needs_px4, needs_sitl

pytestmark = [needs_sitl, pytest.mark.sitl]
HOME = Home(-35.3632621, 149.1652374, 584.0)
CORNERS_M = [(-60, -60), (60, -60), (60, 60), (-60, 60)]


def _at(east_m, north_m):
    lat, lon, _ = pymap3d.enu2geodetic(east_m, north_m, 0.0, HOME.lat_deg, HOME.lon_deg,
                                       HOME.alt_msl_m)
    return float(lat), float(lon)


def fence_items():
    items = [(POLYGON_INCLUSION, 4.0, *_at(e, n)) for e, n in CORNERS_M]
    return items + [(CIRCLE_EXCLUSION, 6.0, *_at(20, 0))]


def mission_items():
    """A ground station's mission: home, take-off to 5 m, a waypoint, one held 5 s, the last."""
    return [(16, 0.0, *_at(0, 0), 0.0), (22, 0.0, 0.0, 0.0, 5.0), (16, 0.0, *_at(10, 0), 5.0),
            (16, 5.0, *_at(10, 10), 5.0), (16, 0.0, *_at(0, 10), 5.0)]


def upload(gcs, items, timeout_s=20.0, mission_type=mavlink.MAV_MISSION_TYPE_FENCE):
    """The ground station's upload (mission protocol): fence items (command, param1, lat,
    lon), or with mission_type MISSION items (command, param1, lat, lon, height m)."""
    frame = (mavlink.MAV_FRAME_GLOBAL if mission_type == mavlink.MAV_MISSION_TYPE_FENCE
             else mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT)
    gcs.mav.mission_count_send(1, 1, len(items), mission_type)
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        msg = gcs.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                             blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            assert msg.type == mavlink.MAV_MISSION_ACCEPTED, msg
            return
        command, p1, lat, lon, *z = items[msg.seq]
        gcs.mav.mission_item_int_send(1, 1, msg.seq, frame, command, 0, 1, p1, 0, 0, 0,
                                      round(lat * 1e7), round(lon * 1e7), z[0] if z else 0,
                                      mission_type)
    raise AssertionError("the upload did not finish")


def observations(inbox: queue.Queue, timeout_s: float):
    """What a link puts in its inbox, as it comes, for timeout_s."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            _, obs, _ = inbox.get(timeout=1)
        except queue.Empty:
            continue
        yield obs


def first_reports(inbox: queue.Queue, kinds: tuple, timeout_s: float = 40.0) -> dict:
    """The first observation of each of `kinds` a link put in its inbox, by kind (those
    that came within timeout_s)."""
    got: dict = {}
    for obs in observations(inbox, timeout_s):
        if isinstance(obs, kinds):
            got.setdefault(type(obs), obs)
            if len(got) == len(kinds):
                break
    return got


def whole_reads(inbox: queue.Queue, kinds: tuple, timeout_s: float, good=None) -> dict:
    """Per kind of `kinds` (FenceReport, PlanReport), the reports a link put in its inbox,
    in order, up to the first good one (default: a read without a reason), until each
    kind has one or timeout_s."""
    good = good or (lambda r: r.reason is None)
    got: dict = {kind: [] for kind in kinds}
    for obs in observations(inbox, timeout_s):
        if isinstance(obs, kinds) and not (got[type(obs)] and good(got[type(obs)][-1])):
            got[type(obs)].append(obs)
            if all(r and good(r[-1]) for r in got.values()):
                break
    return got


def px4_ground_station(autopilot):
    """A ground station on a PX4 SITL's GCS link, heard by it (PX4 talks to a ground
    station only once it has heard one)."""
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{autopilot.gcs_port}",
                                     source_system=255, source_component=190)
    gcs.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    assert gcs.wait_heartbeat(timeout=30) is not None
    return gcs


def test_the_daemon_reads_a_real_autopilots_fence_read_only(tmp_path):
    autopilot = Autopilot(ARDUCOPTER, free_instances(1)[0], 1, HOME, tmp_path / "ap").start()
    link = None
    try:
        gcs = mavutil.mavlink_connection(f"tcp:127.0.0.1:{autopilot.serial0_port}",
                                         source_system=255, source_component=190)
        assert gcs.wait_heartbeat(timeout=30) is not None
        upload(gcs, fence_items())
        upload(gcs, mission_items(), mission_type=mavlink.MAV_MISSION_TYPE_MISSION)
        for name, value in (("FENCE_ACTION", 0), ("FENCE_ENABLE", 1)):  # report only, on
            gcs.mav.param_set_send(1, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_INT8)
            assert gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=5) is not None
        inbox: queue.Queue = queue.Queue()
        drone = DroneConfig(name="alpha", url=f"tcp:127.0.0.1:{autopilot.serial1_port}",
                            fence=True, mission=True)
        link = Link(drone, inbox, time.monotonic)
        link.start()
        got = first_reports(inbox, (FenceReport, PlanReport))
        report, mission = got.get(FenceReport), got.get(PlanReport)
        assert report is not None, f"no fence read; link counts {dict(link.counts)}"
        # The mission too (mission = true), at the same time, and its WPNAV_* parameters:
        # the held waypoint (seq 3) and the last (seq 4) are its stops.
        assert mission is not None and mission.reason is None, mission
        assert [item[1] for item in mission.items] == [16, 22, 16, 16, 16]
        assert mission.items[3][3] == 5.0 and plan_stops(mission.items) == {3, 4}
        assert dict(mission.params)["WPNAV_SPEED"] > 0
        assert link.counts["mission_reads"] == 1
        assert report.reason is None, report.reason
        commands = [item[0] for item in report.tables]
        assert commands == [POLYGON_INCLUSION] * 4 + [CIRCLE_EXCLUSION]
        assert all(math.isclose(a, b, abs_tol=1e-6)
                   for got, want in zip(report.tables, fence_items()) for a, b in zip(got, want))
        params = dict(report.params)
        assert params["FENCE_ENABLE"] == 1.0 and "FENCE_TYPE" in params
        assert link.counts["fence_reads"] == 1
        # Read-only: the ground station still reads back the fence it uploaded.
        gcs.mav.mission_request_list_send(1, 1, mavlink.MAV_MISSION_TYPE_FENCE)
        count = gcs.recv_match(type="MISSION_COUNT", blocking=True, timeout=5)
        assert count is not None and count.count == len(fence_items())
        # The scan places them as alpha's own zones.
        config = config_from_dict({"site": {"origin_lat_deg": HOME.lat_deg,
                                            "origin_lon_deg": HOME.lon_deg,
                                            "origin_alt_m": HOME.alt_msl_m}})
        loop = ScanLoop(["alpha", "bravo"], config)
        loop.feed("alpha", report, 0.0)
        placed = {z.name: z for z in loop.zones}
        assert placed["alpha polygon 1"].kind == "keep-in" and placed["alpha polygon 1"].drone \
            == "alpha"
        assert placed["alpha circle 1"].kind == "restricted"
        assert math.isclose(placed["alpha circle 1"].shape.center_m[0], 20.0, abs_tol=0.05)
    finally:
        if link is not None:
            link.stop()
        autopilot.stop()


def _param(gcs, name: str, value: float, kind: int = mavlink.MAV_PARAM_TYPE_REAL32):
    gcs.mav.param_set_send(1, 1, name.encode(), value, kind)
    end = time.monotonic() + 5
    while time.monotonic() < end:
        msg = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=1)
        if msg is not None and msg.param_id.rstrip("\x00") == name:
            return
    raise AssertionError(f"{name} not set")


def _command(gcs, command: int, *params, timeout_s: float = 3.0) -> bool:
    gcs.mav.command_long_send(1, 1, command, 0, *(list(params) + [0] * (7 - len(params))))
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if ack is not None and ack.command == command:
            return ack.result == mavlink.MAV_RESULT_ACCEPTED
    return False


def _wait(gcs, kind: str, test, timeout_s: float):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        msg = gcs.recv_match(type=kind, blocking=True, timeout=0.5)
        if msg is not None and test(msg):
            return msg
    raise AssertionError(f"no {kind} as waited for within {timeout_s} s")


@needs_px4
def test_the_daemon_reads_a_real_px4s_fence_read_only(tmp_path):
    """PX4 SITL: a ground station on its GCS link uploads the same fence and a mission, and
    sets GF_ACTION (an INT32, sent bytewise); the daemon's link on the API link reads both,
    read-only, with PX4's GF_* parameters instead of FENCE_* (PX4 has no FENCE_ENABLE: a
    fence uploaded is on), GF_ACTION as set; the ground station reads back its fence.

    These reads once failed most of the time and were blamed on PX4 ("requests left
    unanswered"): the link's writer spun, starving its reader, which read half of PX4's
    API link and lost or delayed the answers; and the ground station's read-back found its
    answer behind a full socket of telemetry it had not read."""
    from sitl_scenarios.px4 import Px4Autopilot
    from tests.sitl_helpers import PX4

    autopilot = Px4Autopilot(PX4, 1, HOME, tmp_path / "px4").start()
    link = None
    try:
        gcs = px4_ground_station(autopilot)
        upload(gcs, fence_items())
        takeoff = (22, 0.0, *_at(0, 0), 5.0)  # PX4 has no home item: from where it stands
        upload(gcs, [takeoff] + mission_items()[2:],
               mission_type=mavlink.MAV_MISSION_TYPE_MISSION)
        warn = struct.unpack("<f", struct.pack("<i", 1))[0]  # GF_ACTION 1 (warn), bytewise
        _param(gcs, "GF_ACTION", warn, mavlink.MAV_PARAM_TYPE_INT32)
        inbox: queue.Queue = queue.Queue()
        drone = DroneConfig(name="alpha", url=f"udpin:127.0.0.1:{autopilot.api_remote_port}",
                            fence=True, mission=True, fence_poll_s=5.0, mission_poll_s=5.0)
        link = Link(drone, inbox, time.monotonic)
        link.start()
        # A read that fails says why and is tried again at the next poll, as on a lossy
        # radio; on loopback the first should be whole, and the third at the latest must be.
        reads = whole_reads(inbox, (FenceReport, PlanReport), 60.0)
        assert all(len(r) <= 3 and not any(x.reason is None for x in r[:-1])
                   for r in reads.values()), {k.__name__: [x.reason for x in r]
                                              for k, r in reads.items()}
        report, mission = reads[FenceReport][-1], reads[PlanReport][-1]
        assert report.reason is None, report.reason
        assert [item[0] for item in report.tables] == [POLYGON_INCLUSION] * 4 + [CIRCLE_EXCLUSION]
        assert all(math.isclose(a, b, abs_tol=1e-6)
                   for got, want in zip(report.tables, fence_items()) for a, b in zip(got, want))
        assert dict(report.params)["GF_ACTION"] == 1.0
        # The mission as well, one read after the other (one transfer at a time).
        assert mission is not None and mission.reason is None, mission
        assert [item[1] for item in mission.items] == [22, 16, 16, 16]
        # Read-only: the ground station still reads back the fence it uploaded (once it
        # has emptied its socket of the telemetry it did not read meanwhile).
        _drain(gcs)
        gcs.mav.mission_request_list_send(1, 1, mavlink.MAV_MISSION_TYPE_FENCE)
        count = gcs.recv_match(type="MISSION_COUNT", blocking=True, timeout=5)
        assert count is not None and count.count == len(fence_items())
    finally:
        if link is not None:
            link.stop()
        autopilot.stop()


def _drain(conn):
    """Drop what waits unread in a pymavlink UDP connection's socket."""
    conn.port.setblocking(False)
    try:
        while True:
            conn.port.recv(65536)
    except BlockingIOError:
        pass
    finally:
        conn.port.setblocking(True)


@needs_px4
def test_the_daemon_reads_a_real_px4s_mission_with_its_mpc_parameters(tmp_path):
    """PX4 SITL: a ground station uploads a mission and sets MPC_XY_CRUISE; the daemon's
    link on the API link reads the mission (no home item on PX4) and PX4's own speed
    parameters (MPC_*, m/s), not ArduCopter's WPNAV_*; the intent's planned speed is
    MPC_XY_CRUISE as set."""
    from daemon.mav.plan import PX4_PARAMS
    from daemon.tracking.intent import IntentState
    from sitl_scenarios.px4 import Px4Autopilot
    from tests.sitl_helpers import PX4

    autopilot = Px4Autopilot(PX4, 1, HOME, tmp_path / "px4").start()
    link = None
    try:
        gcs = px4_ground_station(autopilot)
        _param(gcs, "MPC_XY_CRUISE", 3.5)
        takeoff = (22, 0.0, *_at(0, 0), 5.0)  # PX4 has no home item: from where it stands
        upload(gcs, [takeoff] + mission_items()[2:],
               mission_type=mavlink.MAV_MISSION_TYPE_MISSION)
        inbox: queue.Queue = queue.Queue()
        drone = DroneConfig(name="alpha", url=f"udpin:127.0.0.1:{autopilot.api_remote_port}",
                            mission=True, mission_poll_s=2.0)
        link = Link(drone, inbox, time.monotonic)
        link.start()
        # (Polled every 2 s: these reads once failed most of the time, see the fence test.)
        def whole(r):
            return r.reason is None and "MPC_XY_CRUISE" in dict(r.params)

        reports = whole_reads(inbox, (PlanReport,), 60.0, whole)[PlanReport]
        assert reports and whole(reports[-1]), [(r.reason, dict(r.params)) for r in reports]
        assert len(reports) <= 3, [(r.reason, dict(r.params)) for r in reports]
        assert all(set(dict(r.params)) <= set(PX4_PARAMS) for r in reports)  # PX4's only
        mission = reports[-1]
        assert [item[1] for item in mission.items] == [22, 16, 16, 16]
        assert dict(mission.params)["MPC_XY_CRUISE"] == pytest.approx(3.5)
        state = IntentState()
        state.on_plan(mission.items, mission.params)
        state.on_mission_current(1, len(mission.items))
        assert state.planned_speed_mps() == pytest.approx(3.5)
    finally:
        if link is not None:
            link.stop()
        autopilot.stop()
