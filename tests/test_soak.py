"""A short soak through the real pipeline (bench/soak.py runs the hour): every
raised alert has its clear or is still active, and the event file holds every event."""

import importlib.util
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # simulated minutes of ten drones at 50 Hz

SOAK = Path(__file__).resolve().parent.parent / "bench" / "soak.py"


def load_soak():
    spec = importlib.util.spec_from_file_location("soak", SOAK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_two_simulated_minutes_of_ten_drones_at_50hz(tmp_path):
    events = tmp_path / "events.jsonl"
    r = load_soak().soak(2.0, 10, 50.0, events_path=str(events))
    assert r["positions"] == 2 * 60 * 50 * 10  # every plot reached the tracker
    assert r["rejected"] == {}
    assert r["alerts_raised"] > 10  # the patrols do meet
    assert r["unmatched"] == []  # each raised alert cleared, or active at the end
    assert r["alerts_raised"] == r["clears"] + len(r["active_at_end"])
    assert r["events_written"] == r["events"] == len(events.read_text().splitlines())
