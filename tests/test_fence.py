"""Reading an autopilot's own fence (daemon.mav.fence), read-only, against a scripted
autopilot: the whole fence and its parameters; and, from a hostile one (endless counts,
items out of order, silence, garbage), a read that ends, in bounded time and memory, with
the reason."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from daemon.config import config_from_dict
from daemon.mav import fence
from daemon.mav.dialect import mavlink
from daemon.site.files import CIRCLE_EXCLUSION, POLYGON_INCLUSION, fence_items_to_zones
from daemon.site.zones import fence_zones
from tests.mission_autopilot import Autopilot, run, wire

SQUARE = [(-35.3630, 149.1650), (-35.3630, 149.1660), (-35.3640, 149.1660),
          (-35.3640, 149.1650)]
PARAMS = {"FENCE_ENABLE": 1.0, "FENCE_TYPE": 7.0, "FENCE_ALT_MAX": 12.0, "FENCE_RADIUS": 80.0}


def items():
    out = [(POLYGON_INCLUSION, 4.0, lat, lon) for lat, lon in SQUARE]
    return out + [(CIRCLE_EXCLUSION, 5.0, -35.3635, 149.1655)]


def test_the_whole_fence_and_its_parameters_are_read_and_placed():
    read, seconds, _ = run(Autopilot(items(), PARAMS))
    assert read.done and not read.failed and read.enabled and seconds < 2
    config = config_from_dict({"site": {"origin_lat_deg": -35.3632, "origin_lon_deg": 149.1652,
                                        "origin_alt_m": 584.0}})
    zones, problems = fence_zones("alpha", fence_items_to_zones(read.items, "alpha", "test"),
                                  read.params, config, (0.0, 0.0, 0.0))
    assert problems == []
    by_name = {z.name: z for z in zones}
    assert by_name["alpha polygon 1"].kind == "keep-in" and by_name["alpha polygon 1"].drone \
        == "alpha"
    assert len(by_name["alpha polygon 1"].shape.vertices_m) == 4
    assert by_name["alpha circle 1"].kind == "restricted"
    circle = by_name["alpha fence circle"].shape
    assert circle.radius_m == 80.0 and circle.upper_m == 12.0


def test_the_reader_only_asks():
    autopilot = Autopilot(items(), PARAMS)
    run(autopilot)
    assert set(autopilot.sent) <= {"MISSION_REQUEST_LIST", "MISSION_REQUEST_INT",
                                   "MISSION_ACK", "PARAM_REQUEST_READ"}


def test_a_disabled_fence_reads_as_disabled():
    read, _, _ = run(Autopilot(items(), {**PARAMS, "FENCE_ENABLE": 0.0}))
    assert read.done and not read.enabled



def test_integer_parameters_read_as_each_autopilot_sends_them():
    """ArduPilot casts an integer parameter into PARAM_VALUE's float; PX4 puts its bytes
    there. Read ArduPilot's way, PX4's GF_ACTION 2 (hold at a breach) was the float
    2.8e-45, and an integer -1 a NaN, dropped as not a number (GF_MAX_HOR_DIST, a float on
    PX4, is an INT32 here to send -1's bytes)."""
    ints = {"FENCE_ENABLE": mavlink.MAV_PARAM_TYPE_INT8, "GF_ACTION": mavlink.MAV_PARAM_TYPE_INT32,
            "GF_MAX_HOR_DIST": mavlink.MAV_PARAM_TYPE_INT32}
    ardupilot = Autopilot(items(), PARAMS, int_params=ints)
    read, _, _ = run(ardupilot)
    assert read.done and read.params["FENCE_ENABLE"] == 1.0 and read.enabled
    px4 = Autopilot(items(), {"GF_ACTION": 2, "GF_MAX_HOR_DIST": -1, "GF_MAX_VER_DIST": 30.5},
                    int_params=ints, bytewise=True)
    read, _, _ = run(px4, make=fence.Px4FenceRead)
    assert read.done, read.reason
    assert read.params == {"GF_ACTION": 2.0, "GF_MAX_HOR_DIST": -1.0, "GF_MAX_VER_DIST": 30.5}

@pytest.mark.parametrize("mischief,needle", [
    ("endless", "MISSION_COUNT 65535: more than 256 fence items"),
    ("silence", "no answer for MISSION_COUNT after 3 requests"),
    ("garbage", "fence item 0: command 16 is not a fence item"),
    ("denied", "the autopilot refused the read (MISSION_ACK type"),
])
def test_a_hostile_autopilot_ends_the_read_with_the_reason(mischief, needle):
    read, seconds, sent = run(Autopilot(items(), PARAMS, mischief))
    assert read.failed and needle in read.reason
    assert seconds <= fence.DEADLINE_S + 1 and sent < 50


def test_items_out_of_order_are_asked_for_again():
    read, _, _ = run(Autopilot(items(), PARAMS, "out_of_order"))
    assert read.done, read.reason
    assert [i[2:] for i in read.items[:4]] == [pytest.approx(p) for p in SQUARE]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK",
                                           "PARAM_VALUE"]),
                          st.integers(0, 70000), st.integers(0, 70000),
                          st.floats(allow_nan=True, allow_infinity=True, width=32),
                          st.integers(-2**31, 2**31 - 1)), max_size=400))
def test_any_stream_of_answers_costs_bounded_memory_and_ends(answers):
    """Whatever arrives, in whatever order: at most MAX_ITEMS items held, and the read
    has ended by its deadline."""
    read = fence.FenceRead(1, 1)
    read.start(0.0)
    for k, (kind, a, b, f, x) in enumerate(answers):
        now = k * 0.05
        if kind == "MISSION_COUNT":
            msg = mavlink.MAVLink_mission_count_message(250, 196, a % 65536, b % 3)
        elif kind == "MISSION_ITEM_INT":
            msg = mavlink.MAVLink_mission_item_int_message(
                250, 196, a % 65536, 0, b % 65536, 0, 1, f, 0, 0, 0, x, x, 0, 1)
        elif kind == "MISSION_ACK":
            msg = mavlink.MAVLink_mission_ack_message(250, 196, a % 256, b % 3)
        else:
            msg = mavlink.MAVLink_param_value_message(b"FENCE_TYPE", f, 9, 4, 0)
        read.on_message(wire(msg), now)
        read.tick(now)
        assert len(read.items) <= fence.MAX_ITEMS
    read.tick(fence.DEADLINE_S + 1)
    assert read.done or read.failed


def test_a_fence_whose_polygon_runs_do_not_add_up_fails_the_read_with_the_reason():
    """Each item may be a fence item and the whole still no fence: a polygon that says 4
    vertices with 3 of them. Before, the read 'succeeded' and placing it raised in the
    scan loop; now the read fails, saying why, and the site's zones go on."""
    broken = [(POLYGON_INCLUSION, 4.0, lat, lon) for lat, lon in SQUARE[:3]]
    read, _, _ = run(Autopilot(broken, PARAMS))
    assert read.failed and "malformed fence" in read.reason and "a polygon of 4" in read.reason
