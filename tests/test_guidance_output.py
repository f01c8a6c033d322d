"""Guidance as users see it: the warnings' `advisories` in the JSON events, the advice in
each operator's STATUSTEXT, and `[guidance] enabled = false` turning it off."""

import json
from pathlib import Path

from alerts.engine import AlertEvent, PairDetails
from alerts.geometry import Relative
from alerts.operator import TEXT_LIMIT, OperatorNotifier, advice_text
from daemon.cli import main
from daemon.config import OutputConfig

RECORDED = Path(__file__).resolve().parent.parent / "sitl_scenarios" / "recorded"
FIELDS = {"drone", "action", "height_m", "course_deg", "speed_mps", "reaction_s", "resolves",
          "reversal", "bands"}
ACTIONS = {"stop", "climb", "descend", "turn", "slow", "continue", "none"}


def replay_events(capsys, *extra):
    folder = RECORDED / "a_head_on_same_alt"
    assert main(["replay", f"drone1={folder / 'drone1.tlog'}",
                 f"drone2={folder / 'drone2.tlog'}", "--json", *extra]) == 0
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def test_every_warning_event_carries_an_advisory_for_each_drone(capsys):
    events = replay_events(capsys)
    warnings = [e for e in events if e["event"] == "alert" and e["level"] == "warning"]
    assert warnings and any(e["change"] == "escalated" for e in warnings)
    for e in warnings:
        assert [a["drone"] for a in e["advisories"]] == e["drones"]
        for a in e["advisories"]:
            assert FIELDS <= set(a) and a["action"] in ACTIONS
            assert a["reaction_s"] == 1.5
            assert (a["height_m"] is not None) == (a["action"] in ("climb", "descend"))
            for key, runs in a["bands"].items():
                assert key in ("course_deg", "speed_mps", "vertical_speed_mps", "height_m")
                assert all(lo <= hi and v in ("free", "conflict") for lo, hi, v in runs)
                assert all(a[1] == b[0] for a, b in zip(runs, runs[1:]))  # contiguous
    first = next(e for e in warnings if e["change"] == "escalated")
    # The head-on pair: one drone manoeuvres, the other is told it may continue.
    assert sorted(a["action"] != "continue" for a in first["advisories"]) == [False, True]
    assert all(a["resolves"] for a in first["advisories"])
    # Cautions carry none.
    assert all("advisories" not in e for e in events if e.get("level") == "caution")


def test_guidance_off_gives_no_advisories_and_no_updates(capsys, tmp_path):
    off = tmp_path / "off.toml"
    off.write_text("[guidance]\nenabled = false\n")
    events = replay_events(capsys, "--config", str(off))
    assert not any("advisories" in e for e in events)
    assert not any(e.get("change") == "updated" for e in events)
    assert any(e["event"] == "alert" and e["level"] == "warning" for e in events)


def details():
    rel = {"a": Relative(90.0, 12, 0.0, 30.0), "b": Relative(270.0, 12, 0.0, 30.0)}
    return PairDetails(3.0, 30.0, 0.0, 1.0, 0.0, 4.0, rel)


def advisory(drone, action, **target):
    return {"drone": drone, "action": action, "height_m": None, "course_deg": None,
            "speed_mps": None, "reaction_s": 1.5, "resolves": action != "none",
            "reversal": False, "bands": {}, **target}


def test_each_operator_reads_their_own_advice_with_the_warning():
    notifier = OperatorNotifier(OutputConfig(max_per_s=50), ["a", "b"])
    ev = AlertEvent("alert", 0.0, ("a", "b"), "warning", "escalated", None, details(),
                    advisories=(advisory("a", "climb", height_m=9.0),
                                advisory("b", "continue")))
    texts: dict[str, list[str]] = {}
    for n in notifier.notices(0.0, (ev,), {}):
        texts.setdefault(n.drone, []).append(n.text)
    # "CONFLICT b 3s 30m 12 o'clock level" leaves no room for a's climb: it follows on its
    # own; b's advice fits the 50 characters exactly.
    assert texts["a"][0].startswith("CONFLICT b ") and texts["a"][1:] == ["ADVISE CLIMB TO 9m"]
    assert texts["b"] == ["CONFLICT a 3s 30m 12 o'clock level ADVISE CONTINUE"]
    assert all(len(t) <= TEXT_LIMIT for ts in texts.values() for t in ts)


def test_advice_that_fits_is_appended_to_the_warning():
    rel = {"a": Relative(90.0, None, 0.0, 8.0), "b": Relative(270.0, None, 0.0, 8.0)}
    near = PairDetails(0.0, 8.0, 0.0, 1.0, 0.0, 1.0, rel)
    notifier = OperatorNotifier(OutputConfig(max_per_s=50), ["a", "b"])
    ev = AlertEvent("alert", 0.0, ("a", "b"), "warning", "raised", None, near,
                    advisories=(advisory("a", "stop"),))
    told = [n for n in notifier.notices(0.0, (ev,), {}) if n.drone == "a"]
    assert len(told) == 1 and told[0].text.startswith("CONFLICT b NOW 8m")
    assert told[0].text.endswith(" ADVISE STOP") and len(told[0].text) <= TEXT_LIMIT


def test_advice_that_does_not_fit_goes_in_a_second_statustext():
    notifier = OperatorNotifier(OutputConfig(max_per_s=50), ["a", "b"])
    none = advisory("a", "none", fallback={"action": "slow", "height_m": None,
                                           "course_deg": None, "speed_mps": 1.0})
    ev = AlertEvent("alert", 0.0, ("a", "b"), "warning", "escalated", None, details(),
                    advisories=(none,))
    notices = [n for n in notifier.notices(0.0, (ev,), {}) if n.drone == "a"]
    assert [n.kind for n in notices] == ["alert", "advise"]
    assert notices[1].text == "NO RESOLUTION, BEST SLOW TO 1.0m/s"


def test_an_updated_advice_is_told_alone_and_does_not_stop_the_repeats():
    notifier = OperatorNotifier(OutputConfig(max_per_s=50, repeat_s=5.0), ["a", "b"])
    raised = AlertEvent("alert", 0.0, ("a", "b"), "warning", "escalated", None, details(),
                        advisories=(advisory("a", "stop"),))
    notifier.notices(0.0, (raised,), {})
    updated = AlertEvent("alert", 1.0, ("a", "b"), "warning", "updated", None, details(),
                         advisories=(advisory("a", "turn", course_deg=359.6),))
    told = notifier.notices(1.0, (updated,), {})
    assert [(n.drone, n.kind, n.text) for n in told] == [("a", "advise", "ADVISE TURN 000")]
    up = {raised.threat: ("warning", details())}
    again = notifier.notices(5.0, (), up)
    assert {n.drone for n in again if n.kind == "repeat"} == {"a", "b"}


def test_advice_words():
    assert advice_text(advisory("a", "stop")) == "ADVISE STOP"
    assert advice_text(advisory("a", "descend", height_m=4.6)) == "ADVISE DESCEND TO 5m"
    assert advice_text(advisory("a", "turn", course_deg=90.0)) == "ADVISE TURN 090"
    assert advice_text(advisory("a", "none")) == "NO RESOLUTION"
    # The height the operator's ground station shows: above the drone's home.
    assert advice_text(advisory("a", "climb", height_m=6.9, height_above_home_m=8.0)) == \
        "ADVISE CLIMB TO 8m"


def test_a_drone_whose_home_is_below_the_origin_is_told_heights_above_its_home(capsys):
    """Found on PX4 SITL in CI: PX4 sets its home again when it arms, below the site
    origin (its EKF origin: 0.9 m there, 0.42 m for drone1 in this recording), and the
    text said the climb's height above the origin: `CLIMB TO 7m`. The operator, whose
    ground station shows altitude above home, flew to 7 m there, 0.9 m short, and the
    drones met 1.9 m apart vertically. The advice's heights are whole metres above the
    drone's home and the text says them."""
    folder = RECORDED / "px4_circling_opposite"
    assert main(["replay", f"drone1={folder / 'drone1.tlog'}",
                 f"drone2={folder / 'drone2.tlog'}", "--json"]) == 0
    events = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    climbs = [a for e in events for a in e.get("advisories", ()) if a["action"] == "climb"]
    assert climbs and all(a["drone"] == "drone1" for a in climbs)
    for a in climbs:
        above = a["height_above_home_m"]
        assert above == round(above) and a["height_m"] - above < -0.4  # home 0.42 m under
        assert advice_text(a) == f"ADVISE CLIMB TO {above:.0f}m"
    assert all(a["height_above_home_m"] is None for e in events
               for a in e.get("advisories", ()) if a["action"] not in ("climb", "descend"))


# --- evaluate: the advice judged as if followed -----------------------------------------

import numpy as np  # noqa: E402

from daemon.config import config_from_dict  # noqa: E402
from daemon.model import em  # noqa: E402
from daemon.offline import evaluate as ev  # noqa: E402
from daemon.offline.followed import followed_track  # noqa: E402
from daemon.offline.truth import Track  # noqa: E402


def straight(x0, vx, z=10.0, seconds=30.0):
    t = np.arange(0.0, seconds, 0.1)
    pos = np.stack([x0 + vx * t, np.zeros_like(t), np.full_like(t, z)], axis=1)
    return Track(1000.0 + t, pos, 1000.0 + t, pos[:, 2].copy())


def head_on_event(action, **target):
    return {"event": "alert", "level": "warning", "change": "escalated", "drones": ["a", "b"],
            "time_unix_s": 1002.0, "advisories": [
                {**advisory("a", action, **target), "from_m": [-26.0, 0.0, 10.0]},
                advisory("b", "continue")]}


def test_a_climb_followed_is_flown_from_the_advice_plus_the_reaction():
    a = straight(-30.0, 2.0)
    climbed = followed_track(a, head_on_event("climb", height_m=15.0)["advisories"][0],
                             1002.0)
    at = dict(zip(np.round(climbed.time_s - 1000.0, 1), climbed.pos_m))
    assert at[3.0][2] == a.pos_m[30][2]  # 1 s after the advice: still reacting
    assert abs(at[29.9][2] - 15.0) < 1e-6  # then at the height, and held
    assert abs(at[29.9][0] - at[20.0][0]) < 1e-9  # horizontally stopped


def test_evaluate_judges_the_first_warnings_advice_followed():
    tracks = {"a": straight(-30.0, 2.0), "b": straight(30.0, -2.0)}
    volume = em.Ellipsoid(5.0, 2.0)
    config = config_from_dict({})
    up = ev._followed([head_on_event("climb", height_m=15.0)], ("a", "b"), tracks, volume,
                      config)
    assert up[0] == (("a", "climb"), ("b", "continue")) and up[1] is True and up[2] > 1.0
    stop = ev._followed([head_on_event("stop")], ("a", "b"), tracks, volume, config)
    assert stop[1] is False  # b flies on into a's hover
    assert not up[3] and not stop[3]  # nothing else to lead into


def test_a_pair_is_resolvable_when_some_single_manoeuvre_keeps_it_apart():
    """The stop does not resolve the head-on (b flies on into the hover), but some single
    candidate does (a climb): resolvable. Advised when the drones already overlap, with
    1.5 s to react, nothing does."""
    tracks = {"a": straight(-30.0, 2.0), "b": straight(30.0, -2.0)}
    volume, config = em.Ellipsoid(5.0, 2.0), config_from_dict({})
    stop = ev._followed([head_on_event("stop")], ("a", "b"), tracks, volume, config)
    assert stop[1] is False and stop[4] is True
    late = {**head_on_event("stop"), "time_unix_s": 1014.9}  # 0.4 m apart, closing 4 m/s
    assert ev._followed([late], ("a", "b"), tracks, volume, config)[4] is False


def test_advice_followed_into_a_zone_is_misguided():
    tracks = {"a": straight(-30.0, 2.0), "b": straight(30.0, -2.0)}
    config = config_from_dict({"zones": [{"name": "roof", "kind": "obstacle", "shape": "box",
                                          "center_m": [-25.0, 0.0, 16.0],
                                          "size_m": [20.0, 20.0, 4.0]}]})
    judged = ev._followed([head_on_event("climb", height_m=15.0)], ("a", "b"), tracks,
                          em.Ellipsoid(5.0, 2.0), config)
    assert judged[1] is True and judged[3] is True  # resolves the pair, into the roof


def test_nothing_resolving_is_followed_as_the_best_manoeuvre_it_names():
    """`NO RESOLUTION, BEST CLIMB TO 15m`: an operator who follows climbs, and so does
    evaluate's judge; without a best manoeuvre named, the recorded path is flown."""
    a = straight(-30.0, 2.0)
    best = {"action": "climb", "height_m": 15.0, "height_above_home_m": 15.0,
            "course_deg": None, "speed_mps": None}
    none = {**advisory("a", "none", fallback=best), "from_m": [-26.0, 0.0, 10.0]}
    climbed = followed_track(a, none, 1002.0)
    plain = followed_track(a, head_on_event("climb", height_m=15.0)["advisories"][0], 1002.0)
    assert np.allclose(climbed.pos_m, plain.pos_m)
    assert followed_track(a, advisory("a", "none"), 1002.0) is a


def zone_event(action, **target):
    return {"event": "alert", "level": "warning", "change": "escalated", "drones": ["a"],
            "zone": "paint bay", "time_unix_s": 1002.0,
            "advisories": [{**advisory("a", action, **target), "from_m": [-26.0, 0.0, 10.0]}]}


def test_evaluate_judges_a_zones_advice_followed():
    """a flies east at 2 m/s into a restricted box 10 m ahead: told to stop, it keeps out
    (resolved); told to continue, it does not; told to climb, over the box into the
    obstacle above it: misguided. A zone row carries what a pair's row does."""
    tracks = {"a": straight(-30.0, 2.0)}
    config = config_from_dict({"zones": [
        {"name": "paint bay", "kind": "restricted", "shape": "box",
         "center_m": [0.0, 0.0, 10.0], "size_m": [20.0, 20.0, 12.0]},
        {"name": "roof", "kind": "obstacle", "shape": "box", "center_m": [-22.0, 0.0, 20.0],
         "size_m": [8.0, 8.0, 4.0]}]})
    zone = next(z for z in ev.site_zones(config) if z.name == "paint bay")
    volume = em.Ellipsoid(5.0, 2.0)
    stop = ev._followed([zone_event("stop")], ("a",), tracks, volume, config, zone)
    assert stop[0] == (("a", "stop"),) and stop[1] is True and stop[2] > 0 and not stop[3]
    go_on = ev._followed([zone_event("continue")], ("a",), tracks, volume, config, zone)
    assert go_on[1] is False and go_on[4] is True  # a stop would have: resolvable
    up = ev._followed([zone_event("climb", height_m=19.0)], ("a",), tracks, volume,
                           config, zone)
    assert up[3] is True  # over the paint bay, into the roof
    assert ev._followed([], ("a",), tracks, volume, config, zone)[1] is None


def test_evaluate_rows_and_summary_carry_the_advice(tmp_path):
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-m", "daemon.cli", "evaluate", "--json",
                          str(RECORDED / "a_head_on_same_alt")], capture_output=True, text=True)
    rows = [json.loads(line) for line in run.stdout.splitlines()]
    row, summary = rows[0], rows[-1]
    assert row["advisory"] and {d for d, _ in row["advisory"]} == {"drone1", "drone2"}
    assert row["resolved_if_followed"] is True
    assert row["followed_min_clearance_normalized"] > 1.0 > row["flown_cpa_normalized"]
    assert summary["advised"] == 1 and summary["resolved_if_followed_share"] == 1.0
    assert summary["verdicts"]["misguided"] == 0


def first_advice(capsys, recording: str, *extra):
    """The first warning's advisories, by drone, replaying a recording."""
    folder = RECORDED / recording
    assert main(["replay", f"drone1={folder / 'drone1.tlog'}",
                 f"drone2={folder / 'drone2.tlog'}", "--json", *extra]) == 0
    events = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    first = next(e for e in events if e.get("advisories"))
    return {a["drone"]: a for a in first["advisories"]}


def test_advice_keeps_a_buffer_beyond_the_volume(capsys, tmp_path):
    """Found on SITL: overtaking at 6 m, drone1 was advised to climb to 8 m, exactly the
    volume's 2 m above drone2, and flown so it was 1.89 m above: inside. With [guidance]
    buffer_m (default 0.5 m) a climb keeps the volume's 2 m and the buffer above the
    other drone. (There the overtaking drone is now told to stop, which disturbs less:
    the head-on recording, with climbs asked for, shows the rule.)"""
    def climb_above_other(buffer_m):
        config = tmp_path / f"climb_{buffer_m}.toml"
        config.write_text(f'[guidance]\nprefer = ["climb"]\nbuffer_m = {buffer_m}\n')
        advisories = first_advice(capsys, "head_on", "--config", str(config))
        (climb,) = [a for a in advisories.values() if a["action"] == "climb"]
        (other,) = [a for a in advisories.values() if a is not climb]
        assert other["action"] == "continue"
        return climb["height_m"] - other["from_m"][2]

    assert climb_above_other(0.5) >= 2.0 + 0.5
    assert climb_above_other(2.0) >= 2.0 + 2.0 > climb_above_other(0.5)
    assert climb_above_other(0.0) <= climb_above_other(0.5)
