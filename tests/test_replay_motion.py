"""Replay with the default (manoeuvre- and intent-aware) model is deterministic: the
same tlogs give the same events, byte for byte, run after run, and the manoeuvring
recordings give the outcome an operator should see (the turn-in warns, the planned
stop short of the other drone does not)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RECORDED = ROOT / "sitl_scenarios" / "recorded"
MANOEUVRING = ["turn_in", "stop_short_8m", "circling_opposite", "tail_climb", "head_on"]


def replay_default(name: str) -> str:
    folder = RECORDED / name
    argv = [sys.executable, "-m", "daemon.cli", "replay", "--json",
            f"drone1={folder / 'drone1.tlog'}", f"drone2={folder / 'drone2.tlog'}"]
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def warnings_raised(output: str) -> list[dict]:
    events = [json.loads(line) for line in output.splitlines()]
    return [e for e in events if e["event"] == "alert" and e["level"] == "warning"
            and e["change"] in ("raised", "escalated")]  # escalated: from a caution


@pytest.mark.parametrize("name", MANOEUVRING)
def test_default_model_replay_is_identical_run_after_run(name):
    first = replay_default(name)
    assert first == replay_default(name)
    assert json.loads(first.splitlines()[-1])["event"] == "summary"


def test_default_model_warns_on_the_turn_in():
    assert warnings_raised(replay_default("turn_in"))


def test_default_model_stays_quiet_when_a_drone_stops_short_by_plan():
    assert warnings_raised(replay_default("stop_short_8m")) == []


def test_replay_scans_at_a_phase_shifted_against_the_tlogs():
    from daemon.config import Config
    from daemon.offline.replay import DroneLog, replay

    folder = RECORDED / "head_on"
    drones = [DroneLog(n, str(folder / f"{n}.tlog")) for n in ("drone1", "drone2")]

    def scan_times(phase_s):
        times = []
        replay(drones, Config(), on_scan=lambda r: times.append(r.time_s), phase_s=phase_s)
        return times

    plain, shifted = scan_times(0.0), scan_times(0.1)
    assert len(shifted) in (len(plain), len(plain) - 1)
    assert shifted[:10] == pytest.approx([t + 0.1 for t in plain[:10]], abs=1e-6)
    with pytest.raises(ValueError, match=r"phase_s = 0.25: must be in \[0, the scan interval"):
        scan_times(0.25)


def first_warning_s(config, folder: Path, phase_s: float) -> float | None:
    """When the pair's warning is first up (raised, or escalated from a caution), in a
    replay whose scans fall phase_s after the tlogs' own grid."""
    from daemon.offline.replay import DroneLog, replay

    up = []
    replay([DroneLog(n, str(folder / f"{n}.tlog")) for n in ("drone1", "drone2")], config,
           on_event=lambda e: up.append(e.time_s) if e.event == "alert"
           and e.level == "warning" else None, phase_s=phase_s)
    return up[0] if up else None


@pytest.mark.parametrize("phase_s", [0.0, 0.05, 0.1, 0.15, 0.2])
def test_a_lone_turn_onto_the_other_drones_path_is_warned_no_later_than_constant_velocity(
        phase_s):
    """sim_turn_in: a sim vehicle (no intent) turned 90° onto the other drone's line,
    flown live where the daemon's scans fell 0.2 s after replay's: the default had
    predicted the turn going on for ever at the lagging window's rate, a circle beside
    the other drone, raised a caution and the warning only 1.7 s before the closest
    approach, 1.5 s after constant velocity's (issue 18). A turn the drone may end any
    moment now warns on its straight line too, and once ended is not carried on."""
    from daemon.config import Config, load_config

    folder = RECORDED / "sim_turn_in"
    cpa_s = json.loads((folder / "closest_approach.json").read_text())[
        "closest_approach"]["time_unix"]
    default = first_warning_s(Config(), folder, phase_s)
    straight = first_warning_s(load_config(ROOT / "tests" / "data" / "constant_velocity.toml"),
                               folder, phase_s)
    assert default is not None and straight is not None
    assert default <= straight + 0.25  # one scan of tolerance
    assert cpa_s - default >= 3.0  # the scenario's min_lead_s


@pytest.mark.parametrize("name", ["circling_concentric", "circling_opposite", "turn_in"])
def test_missions_not_seen_circles_of_waypoints_are_followed_round(name, monkeypatch):
    """Issue 18: the recorded `circling_concentric` (real ArduCopter SITL, 30° waypoint
    polygons 10 m and 18 m round one airframe, 7.8 m apart: safe) replayed as the daemon
    sees it live without reading the mission (`mission = false`, the default: no mission
    on its link) raised a warning and two cautions; going on round the polygon its last
    waypoints make (daemon.tracking.intent), nothing. The opposite circles and the turn-in
    still warn."""
    from daemon.config import Config
    from daemon.mav import mission_watch
    from daemon.offline.replay import DroneLog, replay

    monkeypatch.setattr(mission_watch, "plans_in_tlog", lambda ix, counts: [])
    folder = RECORDED / name
    events = []
    replay([DroneLog(n, str(folder / f"{n}.tlog")) for n in ("drone1", "drone2")], Config(),
           on_event=events.append)
    warned = [e for e in events if e.level == "warning" and e.change in ("raised", "escalated")]
    if name == "circling_concentric":
        assert events == []
    else:
        assert warned
