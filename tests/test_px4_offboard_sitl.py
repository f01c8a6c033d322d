"""A real PX4 flown in Offboard by a ground station streaming setpoints, as a companion
computer or an offboard script does: PX4 then reports its target only in its local frame
(POSITION_TARGET_LOCAL_NED, no global one), and the daemon's link on the API link places
it (LOCAL_POSITION_NED tied to GLOBAL_POSITION_INT) where the setpoint is. Skipped, saying
how to get it, where no PX4 SITL is found."""

import math
import queue
import time

import pymap3d
import pytest

from daemon.config import DroneConfig, config_from_dict
from daemon.mav.dialect import mavlink
from daemon.mav.links import Link
from daemon.scan import ScanLoop
from tests.sitl_helpers import needs_px4, needs_sitl
from tests.test_fence_sitl import HOME, _at, observations, px4_ground_station

pytestmark = [needs_sitl, needs_px4, pytest.mark.sitl]
SETPOINT_M = (0.0, 12.0, 6.0)  # ENU about home: 12 m north, 6 m up
POSITION_ONLY = 0x0DF8


def _setpoint(gcs):
    lat, lon = _at(*SETPOINT_M[:2])
    gcs.mav.set_position_target_global_int_send(
        0, 1, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, POSITION_ONLY, round(lat * 1e7),
        round(lon * 1e7), SETPOINT_M[2], 0, 0, 0, 0, 0, 0, 0, 0)


def _command_until_accepted(gcs, command, params, stream, timeout_s=30.0):
    """Send a COMMAND_LONG until PX4 accepts it, streaming the setpoint meanwhile."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        gcs.mav.command_long_send(1, 1, command, 0, *params)
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            stream()
            ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.1)
            if ack is not None and ack.command == command:
                if ack.result == mavlink.MAV_RESULT_ACCEPTED:
                    return
                break
    raise AssertionError(f"PX4 did not accept command {command}")


def test_a_px4_in_offboard_has_its_streamed_setpoint_placed_where_it_flies(tmp_path):
    from sitl_scenarios.px4 import Px4Autopilot
    from tests.sitl_helpers import PX4

    autopilot = Px4Autopilot(PX4, 1, HOME, tmp_path / "px4").start()
    link = None
    try:
        gcs = px4_ground_station(autopilot)
        inbox: queue.Queue = queue.Queue()
        link = Link(DroneConfig(name="alpha", url=f"udpin:127.0.0.1:{autopilot.api_remote_port}"),
                    inbox, time.monotonic)
        link.start()
        last = [0.0]

        def stream():  # 10 Hz, as PX4 needs before and during Offboard
            if time.monotonic() - last[0] >= 0.1:
                last[0] = time.monotonic()
                _setpoint(gcs)

        _command_until_accepted(gcs, mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                                [1, 0, 0, 0, 0, 0, 0], stream)
        _command_until_accepted(gcs, mavlink.MAV_CMD_DO_SET_MODE, [1, 6, 0, 0, 0, 0, 0],
                                stream)
        config = config_from_dict({
            "model": {"motion": "manoeuvre+intent"},
            "site": {"origin_lat_deg": HOME.lat_deg, "origin_lon_deg": HOME.lon_deg,
                     "origin_alt_m": HOME.alt_msl_m}})
        loop = ScanLoop(["alpha"], config)
        kinds: set = set()
        end = time.monotonic() + 25.0
        while time.monotonic() < end:  # fly there, the daemon listening
            stream()
            for obs in observations(inbox, 0.05):
                kinds.add(type(obs).__name__)
                loop.feed("alpha", obs, time.monotonic())
            if not inbox.empty():
                continue
        now = time.monotonic()
        state = next(s for s in loop.tracker.states(now) if s.name == "alpha")
        assert {"LocalTarget", "LocalPosition"} <= kinds, kinds
        assert state.claim is not None, (kinds, dict(link.counts))
        target = state.claim.target_m
        want = pymap3d.geodetic2enu(*_at(*SETPOINT_M[:2]), HOME.alt_msl_m, HOME.lat_deg,
                                    HOME.lon_deg, HOME.alt_msl_m)
        # Where it was told to go (PX4's own local target, placed by its local frame)...
        assert math.dist(target[:2], want[:2]) < 0.5, (target, want)
        # ...and where it went: within 2 m (PX4 ended 1.25 m off in ../shared/sitl/px4).
        assert math.dist(target[:2], state.pos_m[:2]) < 2.0, (target, state.pos_m)
        assert state.claim.stop  # a position setpoint without a velocity: a place to stop
    finally:
        if link is not None:
            link.stop()
        autopilot.stop()
