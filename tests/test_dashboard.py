"""The dashboard rendered from fixed state, at 80x24 and 200x60.

Snapshots are plain text (rich Console(record=True)); regenerate them after an
intended change with UPDATE_SNAPSHOTS=1 and review the diff.
"""

import math
import os
from pathlib import Path

import pytest

from daemon.dashboard import DroneRow, PairRow, Snapshot, plan_view, render_text

SNAPSHOTS = Path(__file__).parent / "snapshots"
SIZES = [(80, 24), (200, 60)]


def drone(name, pos, vel, status="ok"):
    return DroneRow(name, "up", status, pos, vel, 0.1, 10.0, 812, 3, 0.4)


def sky(level):
    """Two drones closing head-on, 40 m apart; the pair at the given level."""
    drones = (drone("alpha", (-20.0, 0.0, 10.0), (4.0, 0.0, 0.0)),
              drone("bravo", (20.0, 1.0, 11.0), (-4.0, 0.0, 0.0)))
    ttc = {"none": None, "caution": 13.8, "warning": 4.4}[level]
    pair = PairRow(("alpha", "bravo"), level, 40.0, 1.0, ttc, 1.0, 1.0, 5.0)
    log = {"none": (),
           "caution": (("bold yellow", "01:22:01 CAUTION alpha/bravo in 13.8 s, CPA 1.0 m"),),
           "warning": (("cyan", "01:22:05 -> alpha's operator: CONFLICT bravo 4s 40m 12 o'clock"),
                       ("bold white on red", "01:22:05 WARNING alpha/bravo in 4.4 s, CPA 1.0 m"),
                       ("bold yellow", "01:22:01 CAUTION alpha/bravo in 13.8 s, CPA 1.0 m"))}
    if level == "none":  # a quiet sky: the same drones flying apart
        drones = (drone("alpha", (-20.0, 0.0, 10.0), (-4.0, 0.0, 0.0)),
                  drone("bravo", (20.0, 1.0, 11.0), (4.0, 0.0, 0.0)))
        pair = PairRow(("alpha", "bravo"), "none", 40.0, 1.0, None, 40.0, 1.0, 0.0)
    return Snapshot(1797124921.0, "uav-stca", 10.0, "ellipsoid", 5.0, 2.0, drones, (pair,),
                    log[level])


@pytest.mark.parametrize("width,height", SIZES)
@pytest.mark.parametrize("level", ["none", "caution", "warning"])
def test_dashboard_snapshot(level, width, height):
    text = render_text(sky(level), width, height)
    lines = text.rstrip("\n").split("\n")
    assert len(lines) == height
    assert max(len(line) for line in lines) <= width
    # What an operator must be able to read at either size:
    assert {"CAUTION": level == "caution", "WARNING": level == "warning",
            "clear sky": level == "none"} == {k: k in lines[0] for k in
                                              ("CAUTION", "WARNING", "clear sky")}
    body = "\n".join(lines)
    for must in ("alpha", "bravo", "alpha / bravo", level, "40.0"):
        assert must in body
    assert ("∘" in body) == (level != "none")  # the volume ring only around an alerted pair
    name = SNAPSHOTS / f"{level}_{width}x{height}.txt"
    if os.environ.get("UPDATE_SNAPSHOTS"):
        name.write_text(text)
    assert text == name.read_text(), f"{name} differs; UPDATE_SNAPSHOTS=1 to accept"


def test_plan_view_puts_east_right_and_north_up():
    drones = (drone("w", (-30.0, 0.0, 5.0), (0.0, 0.0, 0.0)),
              drone("n", (0.0, 30.0, 5.0), (0.0, 0.0, 0.0)),
              drone("e", (30.0, 0.0, 5.0), (0.0, 0.0, 0.0)))
    snap = Snapshot(0.0, "t", 10.0, "ellipsoid", 5.0, 2.0, drones, (), ())
    text, scale = plan_view(snap, 60, 20)
    rows = text.plain.split("\n")
    where = {}
    for r, row in enumerate(rows):
        for c, ch in enumerate(row):
            if ch == "●":
                where[row[c + 1]] = (r, c)
    assert where["w"][1] < where["n"][1] < where["e"][1]  # west left, east right
    assert where["n"][0] < where["w"][0] == where["e"][0]  # north up
    assert scale.endswith("m per 10 columns")


def test_a_lost_drone_is_shown_lost_and_left_off_the_plan():
    drones = (drone("alpha", (0.0, 0.0, 5.0), (1.0, 0.0, 0.0)),
              drone("bravo", (20.0, 0.0, 5.0), (0.0, 0.0, 0.0), status="lost"))
    snap = Snapshot(0.0, "t", 10.0, "ellipsoid", 5.0, 2.0, drones, (), ())
    body = render_text(snap, 80, 24)
    assert "up/lost" in body
    text, _ = plan_view(snap, 40, 10)
    assert "bravo" not in text.plain and "alpha" in text.plain


def test_a_drone_just_below_its_home_shows_height_0_0_not_minus_0_0():
    # SITL reports a parked drone at relative_alt -27 mm: the table said "-0.0".
    drones = (drone("alpha", (-20.0, 0.0, -0.027), (0.0, 0.0, 0.0)),
              drone("bravo", (20.0, 1.0, -0.04), (0.0, 0.0, -0.01)))
    pair = PairRow(("alpha", "bravo"), "none", 40.0, 0.013, None, 40.0, 0.013, 0.0)
    snap = Snapshot(1797124921.0, "uav-stca", 10.0, "ellipsoid", 5.0, 2.0, drones, (pair,), ())
    text = render_text(snap, 200, 60)
    assert "-0.0" not in text and "0.0" in text


def test_the_plan_view_draws_a_circling_drones_predicted_curve():
    """A drone circling at 15 m (coordinated turn): the dots follow its circle, not the
    tangent; the scan hands the curve to the dashboard."""
    import math

    from daemon.config import Config, ModelConfig, SiteConfig
    from daemon.dashboard import DashboardState
    from daemon.mav.decode import decode
    from daemon.scan import ScanLoop
    from tests.mavlink_fixtures import ORIGIN, gpi

    cfg = Config(site=SiteConfig(*ORIGIN), model=ModelConfig(motion="coordinated-turn"))
    loop = ScanLoop(["alpha", "bravo"], cfg)
    r, v = 15.0, 4.0
    for k in range(40):
        t = k / 10
        a = v / r * t
        loop.feed("alpha", decode(gpi(1000 + 100 * k, r * math.cos(a), r * math.sin(a), 6.0,
                                     vel_enu=(-v * math.sin(a), v * math.cos(a), 0.0))), t)
        loop.feed("bravo", decode(gpi(1000 + 100 * k, 60.0, 0.0, 6.0)), t)
    state = DashboardState(cfg)
    snap = state.update(loop.scan(4.0))
    alpha = next(d for d in snap.drones if d.name == "alpha")
    assert len(alpha.path_m) == 21
    # Every predicted point lies within 2 m of the circle, which the tangent would
    # have left by 28 m at the end of the look-ahead.
    assert max(abs(math.hypot(x, y) - r) for x, y in alpha.path_m) < 2.0
    assert "·" in plan_view(snap, 60, 20)[0].plain


def test_the_dashboard_draws_the_site_zones_and_lists_a_zone_alert():
    """A drone flying at the parked aircraft: the plan view draws the aircraft's outline,
    in the warning's colour once it is warned; the table lists drone ▸ zone; the log
    says which zone."""
    from daemon.config import config_from_dict
    from daemon.dashboard import DashboardState
    from daemon.mav.decode import decode
    from daemon.scan import ScanLoop
    from tests.mavlink_fixtures import ORIGIN, gpi

    cfg = config_from_dict({
        "site": {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1],
                 "origin_alt_m": ORIGIN[2]},
        "zones": [{"name": "aircraft", "kind": "obstacle", "shape": "box",
                   "center_m": [0.0, 0.0, 2.0], "size_m": [30.0, 4.0, 4.0],
                   "heading_deg": 90.0}]})
    loop = ScanLoop(["alpha", "bravo"], cfg)
    state = DashboardState(cfg)
    snap = None
    for k in range(40):
        t = k / 10
        loop.feed("alpha", decode(gpi(1000 + 100 * k, 5.0, -20.0 + 3.0 * t, 2.0,
                                     vel_enu=(0.0, 3.0, 0.0))), t)
        loop.feed("bravo", decode(gpi(1000 + 100 * k, 40.0, 30.0, 6.0)), t)
        if k % 2:
            snap = state.update(loop.scan(t + 0.01))
    assert snap is not None and [z.zone for z in snap.zones] == ["aircraft"]
    assert snap.zones[0].level == "warning"
    plan = plan_view(snap, 60, 20)[0]
    assert "░" in plan.plain
    assert any("red" in str(span.style) for span in plan.spans)
    text = render_text(snap, 120, 40)
    assert "alpha ▸ aircraft" in text
    assert "WARNING alpha obstacle aircraft in " in text


def test_the_dashboard_says_what_became_of_each_autopilots_fence():
    from daemon.config import Config
    from daemon.dashboard import DashboardState
    from daemon.scan import ScanLoop
    from daemon.tracking.observations import FenceReport

    loop = ScanLoop(["alpha", "bravo"], Config())
    loop.feed("alpha", FenceReport((), (), "MAVLink 1 link: reading a fence needs MAVLink 2"),
              0.0)
    snap = DashboardState(Config()).update(loop.scan(1.0))
    assert any("alpha's fence: not used: MAVLink 1 link" in line for _, line in snap.log)


def test_the_dashboard_says_what_became_of_each_autopilots_mission_once():
    from daemon.config import Config
    from daemon.dashboard import DashboardState
    from daemon.scan import ScanLoop
    from daemon.tracking.observations import PlanReport

    loop = ScanLoop(["alpha", "bravo"], Config())
    home = (0, 16, 0, 0.0, 0.0, 0.0, 0.0, -35.0, 149.0, 0.0)
    wp = (1, 16, 3, 0.0, 0.0, 0.0, 0.0, -35.0001, 149.0, 6.0)
    loop.feed("alpha", PlanReport((home, wp), (), None), 0.0)
    loop.feed("bravo", PlanReport((), (), "no answer for MISSION_COUNT after 3 requests"), 0.0)
    state = DashboardState(Config())
    state.update(loop.scan(1.0))
    snap = state.update(loop.scan(1.25))
    lines = [line for _, line in snap.log if "'s mission:" in line]
    assert sorted(lines) == ["alpha's mission: 2 items, stops at 1",
                             "bravo's mission: not used: no answer for MISSION_COUNT after 3 "
                             "requests"]


def test_the_dashboard_lists_each_drones_advice_and_draws_the_advised_manoeuvre():
    """Replayed head-on (issue 38): under the warning the dashboard lists each drone's
    advice in the operator's words with its conflict-free bands, draws the advised climb
    ('+'), and drops the advice once the pair is clear."""
    from daemon.config import Config
    from daemon.dashboard import DashboardState
    from daemon.offline.replay import DroneLog, replay

    recorded = Path(__file__).resolve().parent.parent / "sitl_scenarios" / "recorded"
    state, snaps = DashboardState(Config()), []
    state.on_scan = lambda result, links=(): snaps.append(state.update(result, links))
    replay([DroneLog(n, str(recorded / "head_on" / f"{n}.tlog")) for n in ("drone1", "drone2")],
           Config(), sinks=[state])
    advised = [s for s in snaps if s.advice]
    assert advised and not snaps[-1].advice  # up under the warning, gone after the clear
    first = {a.drone: a for a in advised[0].advice}
    assert first["drone1"].text.startswith("ADVISE CLIMB TO ") and first["drone1"].resolves
    assert first["drone2"].text == "ADVISE CONTINUE" and not first["drone2"].path_m
    assert "course" in first["drone1"].free and "height" in first["drone1"].free
    assert len(first["drone1"].path_m) == 21
    text = render_text(advised[0], 120, 40)
    assert "ADVISE CLIMB TO" in text and "ADVISE CONTINUE" in text and "free bands" in text
    def run_m(snap):  # how far the longest advised manoeuvre reaches
        return max((math.dist(a.path_m[0], a.path_m[-1]) for a in snap.advice if a.path_m),
                   default=0.0)

    longest = max(advised, key=run_m)
    assert run_m(longest) > 5.0
    plan, _ = plan_view(longest, 120, 20)
    assert "+" in plan.plain  # beyond the drone's label
