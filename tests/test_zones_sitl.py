"""Site zones flown on a real ArduCopter SITL in GUIDED, with the live daemon on SERIAL1:
a climb through the hangar's ceiling (keep-in), then out of the autopilot's own fence
(uploaded by the ground station, FENCE_ACTION report only, read by the daemon with
`fence = true`). Each exit is warned before it happens (the fence at least 5 s before
ArduPilot's FENCE_STATUS reports the breach), judged against the positions the ground
station received; the take-off at home is not below the safe height. (The zone scenarios
flown in AUTO, tests/test_sitl.py, fly the restricted area, the safe height away from home
and the safe passes.) Skipped, saying how to get it, where no
ArduCopter SITL is found."""

import time

import numpy as np
import pytest

from daemon.mav.dialect import mavlink, mavutil
from daemon.model import zones
from daemon.site.files import POLYGON_INCLUSION
from sitl_scenarios.ardupilot import Autopilot, free_instances
from tests.sitl_helpers import ARDUCOPTER, needs_sitl
from tests.test_fence_sitl import HOME, _at, _command, _param, _wait, upload

pytestmark = [needs_sitl, pytest.mark.sitl, pytest.mark.live]

SITE = {"origin_lat_deg": HOME.lat_deg, "origin_lon_deg": HOME.lon_deg,
        "origin_alt_m": HOME.alt_msl_m, "min_height_m": 2.0}
ZONES = [
    {"name": "paint bay", "kind": "restricted", "shape": "polygon",
     "vertices_m": [[30.0, -10.0], [45.0, -10.0], [45.0, 10.0], [30.0, 10.0]],
     "lower_m": 0.0, "upper_m": 20.0},
    {"name": "fuselage", "kind": "obstacle", "shape": "box", "center_m": [-10.0, 15.0, 2.5],
     "size_m": [30.0, 4.0, 5.0], "heading_deg": 90.0, "margin_m": 1.0},
    {"name": "hangar", "kind": "keep-in", "shape": "box", "center_m": [0.0, 0.0, 12.5],
     "size_m": [150.0, 100.0, 25.0], "margin_m": 1.0},  # an airliner's hangar: 25 m high
]
# (what the leg is, velocity east, north, up m/s, how long s)
# The restricted paint bay, the pass alongside the fuselage and the descent below the safe
# height are flown in AUTO by the zones_crossing scenario (tests/test_sitl.py): here, in
# GUIDED, what it does not fly.
LEGS = [
    ("a climb through the ceiling", (0.0, 0.0, 2.5), 12.0),
    ("east, out of the autopilot's own fence", (5.0, 0.0, 0.0), 16.0),
]
FENCE_M = [(-60, -40), (60, -40), (60, 60), (-60, 60)]  # the autopilot's inclusion fence


def test_zone_encounters_flown_on_real_sitl_are_warned_before_entry(tmp_path):  # noqa: C901
    from daemon.config import config_from_dict
    from daemon.site.zones import site_zones
    from tests.live_helpers import ServiceThread

    autopilot = Autopilot(ARDUCOPTER, free_instances(1)[0], 1, HOME, tmp_path / "ap").start()
    try:
        gcs = mavutil.mavlink_connection(f"tcp:127.0.0.1:{autopilot.serial0_port}",
                                         source_system=255, source_component=190)
        assert gcs.wait_heartbeat(timeout=30) is not None
        upload(gcs, [(POLYGON_INCLUSION, 4.0, *_at(e, n)) for e, n in FENCE_M])
        for name, value in (("FENCE_TYPE", 4), ("FENCE_ACTION", 0), ("AVOID_ENABLE", 0),
                            ("FENCE_ENABLE", 1)):
            _param(gcs, name, value)
        gcs.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_ALL, 10, 1)
        _command(gcs, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 162, 2e5)  # FENCE_STATUS, 5 Hz
        doc = {"site": SITE, "zones": ZONES, "scan": {"interval_s": 0.25},
               "drones": [{"name": "alpha", "url": f"tcp:127.0.0.1:{autopilot.serial1_port}",
                           "position_rate_hz": 10, "fence": True}]}
        placed = {z.name: z for z in site_zones(config_from_dict(doc))}
        flown = []  # (host time, ENU position) as the ground station received them
        breaches: list[float] = []  # host times FENCE_STATUS said breached
        with ServiceThread(doc) as st:
            _wait(gcs, "GLOBAL_POSITION_INT", lambda m: m.lat != 0, 90)
            gcs.mav.set_mode_send(1, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)  # GUIDED
            end = time.monotonic() + 90
            while not _command(gcs, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1):
                assert time.monotonic() < end, "the copter would not arm"
                time.sleep(1)
                gcs.mav.set_mode_send(1, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)
            takeoff_s = time.time()
            assert _command(gcs, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 6)
            _wait(gcs, "GLOBAL_POSITION_INT", lambda m: m.relative_alt > 5500, 40)
            takeoff_events = [e for e in st.events() if e.zone is not None]
            _fly(gcs, 0.0, 0.0, 0.0, 4.0, flown, breaches)  # hover: take-off's alerts clear
            fence_read = st.service.loop.fence_status.get("alpha", "")
            starts = {}
            for leg, (ve, vn, vu), seconds in LEGS:
                starts[leg] = time.time()
                _fly(gcs, ve, vn, vu, seconds, flown, breaches)
            events = [e for e in st.events() if e.zone is not None]
        # Taking off at home is not sinking below the safe height. (The default model does
        # warn of the hangar's ceiling during the take-off climb: it carries the climb's
        # acceleration on; predicting along the autopilot's plan is the next issue's.)
        assert [e for e in takeoff_events if e.event == "alert" and e.zone_kind == "low"] == []
        t = np.array([f[0] for f in flown])
        pos = np.array([f[1] for f in flown])
        for name, kind, leg in (("hangar", "keep-in", LEGS[0][0]),):
            zone = placed[name]
            d = zones.signed_distance_m(zone.shape, pos)
            entered = ((d > 0) if kind == "keep-in" else (d < 0)) & (t >= starts[leg])
            assert entered.any(), f"the flight never reached {name}"
            entry = t[np.argmax(entered)]
            warnings = [e.time_s for e in events if e.zone == name and e.event == "alert"
                        and e.level == "warning" and e.time_s >= starts[leg]]
            assert warnings, f"{name}: entered at +{entry - takeoff_s:.1f} s, never warned"
            assert warnings[0] < entry, f"{name}: warned {warnings[0] - entry:.1f} s late"
            print(f"{name}: warned {entry - warnings[0]:.1f} s before entry")
        # The autopilot's own fence: read, and its breach warned at least 5 s before.
        assert fence_read.startswith("1 zones"), fence_read
        last = LEGS[-1][0]
        breach = [b for b in breaches if b >= starts[last]]
        assert breach, "ArduPilot never reported the breach"
        fence_warnings = [e.time_s for e in events if e.zone == "alpha polygon 1"
                          and e.event == "alert" and e.level == "warning"
                          and e.time_s >= starts[last]]
        assert fence_warnings, "the daemon never warned of the autopilot's fence"
        lead = breach[0] - fence_warnings[0]
        print(f"the autopilot's fence: warned {lead:.1f} s before ArduPilot's breach")
        assert lead >= 5.0
        # The fuselage, far from both legs, was quiet.
        assert not [e for e in events if e.zone == "fuselage" and e.event == "alert"
                    and e.level == "warning"]
    finally:
        autopilot.stop()


def _fly(gcs, ve: float, vn: float, vu: float, seconds: float, flown: list, breaches: list):
    """Velocity setpoints (NED) for this long, recording the positions received and when
    FENCE_STATUS says breached."""
    end = time.monotonic() + seconds
    last = 0.0
    while time.monotonic() < end:
        if time.monotonic() - last > 0.3:
            gcs.mav.set_position_target_global_int_send(
                0, 1, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b110111000111, 0, 0, 0,
                vn, ve, -vu, 0, 0, 0, 0, 0)
            last = time.monotonic()
        msg = gcs.recv_match(type=["GLOBAL_POSITION_INT", "FENCE_STATUS"], blocking=True,
                             timeout=0.1)
        if msg is not None and msg.get_type() == "FENCE_STATUS":
            if msg.breach_status:
                breaches.append(time.time())
        elif msg is not None:
            import pymap3d

            e, n, _ = pymap3d.geodetic2enu(msg.lat / 1e7, msg.lon / 1e7, HOME.alt_msl_m,
                                           HOME.lat_deg, HOME.lon_deg, HOME.alt_msl_m)
            flown.append((time.time(), (float(e), float(n), msg.relative_alt / 1e3)))
