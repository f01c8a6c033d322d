"""Replay of the recorded ArduPilot SITL encounters: the product's acceptance test.

Ellipsoid 5 m / 2 m, p = 10 s: every conflict scenario raises a warning before
its measured closest approach, the safe ones raise none, and each encounter
raises once and clears once.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from daemon.cli import main

RECORDED = Path(__file__).resolve().parent.parent / "sitl_scenarios" / "recorded"
SCENARIOS = sorted(p.name for p in RECORDED.iterdir() if (p / "scenario.json").exists())  # SITL
FLAGS = ["--shape", "ellipsoid", "--horizontal-m", "5", "--vertical-m", "2",
         "--lookahead-s", "10"]


def replay_json(folder: Path, capsys, extra=()):
    argv = ["replay", f"drone1={folder / 'drone1.tlog'}", f"drone2={folder / 'drone2.tlog'}",
            "--json", *FLAGS, *extra]
    assert main(argv) == 0
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


@pytest.mark.parametrize("name", SCENARIOS)
def test_recorded_encounter_outcome(name, capsys):
    folder = RECORDED / name
    scenario = json.loads((folder / "scenario.json").read_text())
    events = replay_json(folder, capsys)
    summary = events[-1]
    assert summary["event"] == "summary"
    assert summary["positions"] > 2000 and summary["rejected"]["no_fix"] > 0
    # The alerts' changes of level (an "updated" warning is its advice changed).
    alerts = [e for e in events if e["event"] == "alert" and e.get("change") != "updated"]
    warnings = [e for e in alerts if e["level"] == "warning"]
    raised = [e for e in alerts if e["change"] == "raised"]
    clears = [e for e in events if e["event"] == "clear"]
    cpa_time = scenario["closest_approach"]["time_unix"]
    if scenario["expected"].startswith("conflict"):
        assert len(warnings) == 1, warnings
        lead = cpa_time - warnings[0]["time_unix_s"]
        print(f"{name}: warning {lead:.1f} s before the closest approach")
        assert lead > 0
        assert len(raised) == 1 and len(clears) == 1
        assert clears[0]["time_unix_s"] > cpa_time
        assert set(warnings[0]["drones"]) == {"drone1", "drone2"}
    else:
        assert warnings == []
        assert alerts == [] and clears == []


def test_warning_event_carries_what_an_operator_needs(capsys):
    events = replay_json(RECORDED / "a_head_on_same_alt", capsys)
    w = next(e for e in events if e["event"] == "alert" and e["level"] == "warning")
    for key in ("time_to_conflict_s", "horizontal_m", "vertical_m", "cpa_horizontal_m",
                "cpa_vertical_m", "time_unix_s"):
        assert isinstance(w[key], float), key
    assert 0 < w["time_to_conflict_s"] <= 10
    assert w["cpa_horizontal_m"] < 5
    # Head-on along the east-west line: drone2 is east of drone1, and vice versa.
    assert w["relative"]["drone1"]["bearing_deg"] == pytest.approx(90, abs=5)
    assert w["relative"]["drone2"]["bearing_deg"] == pytest.approx(270, abs=5)
    assert w["relative"]["drone1"]["clock"] == 12  # dead ahead


def test_replay_is_deterministic_byte_for_byte():
    folder = RECORDED / "d_hover_approach_stop_3m"
    cmd = [sys.executable, "-m", "daemon.cli", "replay", str(folder / "drone1.tlog"),
           str(folder / "drone2.tlog"), "--json"]
    first = subprocess.run(cmd, capture_output=True, check=True).stdout
    second = subprocess.run(cmd, capture_output=True, check=True).stdout
    assert first == second and b'"event": "alert"' in first


def test_cylinder_and_margins_from_a_config(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[margins]\nenabled = true\nz = 2.0\n")
    events = replay_json(RECORDED / "a_head_on_same_alt", capsys,
                         extra=["--config", str(cfg), "--shape", "cylinder"])
    assert any(e["event"] == "alert" and e["level"] == "warning" for e in events)
