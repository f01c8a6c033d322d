"""Check a scenario's expected outcome from its recorded tlogs (replay)."""

from __future__ import annotations

import json

from daemon.config import config_from_dict
from daemon.offline.replay import DroneLog, replay
from daemon.service.events import event_to_dict
from sitl_scenarios.measure import check_outcome, closest_approach, warning_lead_s, zone_outcome
from sitl_scenarios.scenario import HERE, Scenario, ScenarioError, daemon_doc


def recorded_folder(scenario: Scenario):
    if not scenario.recorded:
        raise ScenarioError(f"{scenario.name}: no recorded tlogs (set recorded = \"folder\")")
    folder = HERE / "recorded" / scenario.recorded
    if not folder.is_dir():
        raise ScenarioError(f"{scenario.name}: {folder} does not exist (the recordings are in "
                            "the source tree, not in an installed wheel: run from a checkout)")
    return folder


def replay_check(scenario: Scenario) -> tuple[list[str], float | None]:
    """Replay the recorded tlogs with the scenario's volume (and zones); (problems,
    the pair's warning lead)."""
    folder = recorded_folder(scenario)
    names = [d.name for d in scenario.drones]
    problems: list[str] = []
    lead = None
    if len(names) >= 2:
        config = config_from_dict(daemon_doc(scenario))
        events: list[dict] = []
        replay([DroneLog(n, str(folder / f"{n}.tlog")) for n in names], config,
               on_event=lambda e: events.append(event_to_dict(e)))
        truth = folder / "scenario.json"
        if truth.exists():  # a SITL recording: the closest approach measured at recording
            cpa = json.loads(truth.read_text())["closest_approach"]
        else:
            cpa = closest_approach(str(folder / f"{names[0]}.tlog"),
                                   str(folder / f"{names[1]}.tlog"))
        pair = (names[0], names[1])
        problems, lead = check_outcome(scenario.expected, events, cpa, pair), \
            warning_lead_s(events, cpa, pair)
    if scenario.has_zones:
        problems += zone_outcome(scenario, folder)[0]
    return problems, lead
