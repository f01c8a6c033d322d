"""python -m sitl_scenarios list | run NAME ... | replay-check NAME|all

  run NAME|PATH [--vehicles sim|ardupilot|px4] [--record DIR] [--check]
           [--topology second-port|router|mavproxy] [--identity vehicle|daemon]
           [--sitl-binary PATH] [--router-binary PATH] [--rate-hz HZ]
           [--fault kill|cut:DRONE:AT_S:DOWN_S[:start]] [--daemon-config FILE]
           [--result FILE]
      fly the scenario (sim: MAVSDK-simulated vehicles; ardupilot: real ArduCopter SITL,
      one per drone, flown by a MAVSDK ground station each), record one tlog per drone as
      its ground station received it and the measured closest approach in DIR; --check
      runs the live daemon on it, wired as --topology on real SITL, and checks the
      scenario's expected outcome and that each operator's ground station received the
      alert (exit 1 when not met). --fault (real SITL): kill that drone's autopilot and
      restart it, or cut the daemon's link to it, AT_S after the first warning (or after
      the missions start) for DOWN_S; --daemon-config merges a TOML file's sections into
      the daemon's configuration (e.g. [output] collision = true); --result writes the
      whole result as JSON
  replay-check NAME|all
      replay the scenario's recorded tlogs through the daemon and check the expected outcome

Exit: 0 as expected, 1 an expected outcome not met, 2 bad input or no such SITL here.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
from pathlib import Path

from sitl_scenarios.scenario import ScenarioError, load_scenario, scenario_names
from sitl_scenarios.sitl_flight import OPERATORS, TOPOLOGIES


def _exit_on_sigterm(*_):
    raise SystemExit(143)  # unwinds: every autopilot, router and daemon is stopped


def main(argv=None) -> int:
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    parser = argparse.ArgumentParser(prog="python -m sitl_scenarios", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-v", "--verbose", action="store_true")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the scenarios")
    run = sub.add_parser("run", help="fly a scenario and record it")
    run.add_argument("name", help="a scenario name, or the path of a scenario .toml")
    run.add_argument("--vehicles", choices=["sim", "ardupilot", "px4", "mixed"], default="sim",
                     help="sim: MAVSDK-simulated vehicles; ardupilot / px4: real SITL; mixed: "
                     "the first drone ArduPilot, the others PX4")
    run.add_argument("--topology", choices=list(TOPOLOGIES),
                     help="how the daemon is wired to real SITL (default second-port)")
    run.add_argument("--identity", choices=["vehicle", "daemon"], default="vehicle",
                     help="the daemon's [output] identity (real SITL)")
    run.add_argument("--record", metavar="DIR", default=None,
                     help="where the tlogs go (default: out/<name>)")
    run.add_argument("--check", action="store_true",
                     help="run the live daemon on the flight and check the expected outcome")
    run.add_argument("--sitl-binary", metavar="PATH",
                     help="ArduCopter SITL (default: $ARDUPILOT_SITL, ../shared/sitl/, PATH)")
    run.add_argument("--px4-dir", metavar="DIR",
                     help="the PX4 SITL bundle for --vehicles px4 / mixed (default: "
                     "$PX4_SITL_DIR, ../shared/sitl/px4)")
    run.add_argument("--router-binary", metavar="PATH",
                     help="mavlink-routerd for --topology router (default: $MAVLINK_ROUTERD, "
                     "../shared/sitl/, PATH)")
    run.add_argument("--fault", action="append", default=[], metavar="KIND:DRONE:AT_S:DOWN_S",
                     help="real SITL: kill (and restart) a drone's autopilot, or cut the "
                     "daemon's link to it, AT_S after the first warning (append :start to "
                     "count from the missions' start) for DOWN_S")
    run.add_argument("--operators", choices=list(OPERATORS), default="ignore",
                     help="real SITL: the operators fly their missions whatever they are told "
                     "(ignore), or follow the daemon's advice (follow: stop, climb or descend "
                     "to a height, turn, slow; back to the mission at the clear)")
    run.add_argument("--daemon-config", metavar="FILE",
                     help="real SITL: TOML sections merged into the daemon's configuration")
    run.add_argument("--result", metavar="FILE", help="write the result (events, delivery, "
                     "closest approach) as JSON")
    run.add_argument("--rate-hz", type=float, metavar="HZ",
                     help="GLOBAL_POSITION_INT rate of the sim vehicles (default: the "
                     "scenario's, else 10)")
    rc = sub.add_parser("replay-check", help="check a scenario from its recorded tlogs")
    rc.add_argument("name", help="a scenario name, or all")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        if args.command == "list":
            for name in scenario_names():
                s = load_scenario(name)
                outcome = ("zones" if len(s.drones) < 2 else
                           "warning" if s.expected.warning else "no warning")
                print(f"{name:24} {outcome:10} {s.description}")
            return 0
        if args.command == "run":
            return _run(args)
        names = scenario_names() if args.name == "all" else [args.name]
        return max(_replay_check(name) for name in names)
    except ScenarioError as exc:
        print(f"sitl_scenarios: {exc}", file=sys.stderr)
        return 2


def _run(args) -> int:
    from sitl_scenarios.runner import NoSitl, SkipScenario, run_scenario

    scenario = load_scenario(args.name)
    record = Path(args.record or f"out/{scenario.name}")
    real = args.vehicles in ("ardupilot", "px4", "mixed")
    if args.topology and not real:
        print("sitl_scenarios: --topology needs real SITL (--vehicles ardupilot, px4 or "
              "mixed)", file=sys.stderr)
        return 2
    options = {}
    if real:
        options = {"identity": args.identity, "faults": tuple(map(_fault, args.fault)),
                   "daemon_doc_extra": _daemon_config(args.daemon_config),
                   "px4_dir": args.px4_dir, "operators": args.operators}
    elif args.fault or args.operators != "ignore":
        print("sitl_scenarios: --fault and --operators follow need real SITL",
              file=sys.stderr)
        return 2
    try:
        result = run_scenario(scenario, record, args.vehicles, args.check, args.sitl_binary,
                              args.rate_hz, args.topology, args.router_binary, **options)
    except NoSitl as exc:
        print(f"sitl_scenarios: {exc}", file=sys.stderr)
        return 2
    except SkipScenario as exc:
        print(f"sitl_scenarios: skipped: {exc}")
        return 0
    if args.result:
        Path(args.result).write_text(json.dumps(result, indent=1) + "\n")
    cpa = result["closest_approach"]
    if cpa is None and len(scenario.drones) >= 2:
        print(f"{scenario.name}: nothing recorded in {record}", file=sys.stderr)
        return 1
    print(f"{scenario.name}: recorded {', '.join(result['tlogs'])} in {record}" + (
        "" if cpa is None else f"; closest approach {cpa['horizontal_m']:.2f} m / "
        f"{cpa['vertical_m']:.2f} m ({cpa['truth'].replace('_', ' ')})"))
    for row in result.get("live", {}).get("zones", []):
        lead = row["warning_lead_s"]
        print(f"  {row['drones'][0]} / {row['zone']}: {row['verdict']}"
              + (f", warned {lead:.1f} s before the entry" if lead is not None else ""))
    for what, got in result.get("delivery", {}).get("zones", {}).items():
        print(f"  {what}: the ground station got {got['text']!r}"
              + (f" {got['lead_s']:.1f} s before the entry" if got["lead_s"] is not None else ""))
    for name, got in result.get("delivery", {}).get("ground_stations", {}).items():
        lead = got["conflict_lead_s"]
        print(f"  {name}'s ground station: {got['conflict_text'] or 'no CONFLICT'}"
              + (f" ({lead:.1f} s before the closest approach)" if lead is not None else "")
              + (f", then {got['clear_text']!r}" if got["clear_text"] else ""))
    if "live" not in result:
        return 0
    how = "live" if args.vehicles == "sim" else f"live, {args.vehicles}, {result['topology']}"
    return _report(scenario.name, how, result["live"]["problems"],
                   result["live"]["warning_lead_s"])


def _daemon_config(path: str | None) -> dict:
    if path is None:
        return {}
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    try:
        doc = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(f"--daemon-config {path}: {exc}") from exc
    if "drones" in doc:
        raise ScenarioError(f"--daemon-config {path}: [[drones]] come from the topology")
    return doc


def _fault(text: str):
    from sitl_scenarios.sitl_flight import Fault

    parts = text.split(":")
    try:
        kind, drone, at_s, down_s = parts[:4]
        after = parts[4] if len(parts) > 4 else "warning"
        if kind not in ("kill", "cut") or after not in ("warning", "start") or len(parts) > 5:
            raise ValueError
        return Fault(kind, drone, float(at_s), float(down_s), after)
    except ValueError as exc:
        raise ScenarioError(
            f"--fault {text!r}: expected kill|cut:DRONE:AT_S:DOWN_S[:start]") from exc


def _replay_check(name: str) -> int:
    from sitl_scenarios.replay_check import replay_check

    scenario = load_scenario(name)
    problems, lead = replay_check(scenario)
    return _report(name, "replay", problems, lead)


def _report(name, how, problems, lead) -> int:
    lead_text = f", warning {lead:.1f} s before the closest approach" if lead is not None else ""
    if problems:
        print(f"{name} ({how}): NOT as expected: {'; '.join(problems)}{lead_text}")
        return 1
    print(f"{name} ({how}): as expected{lead_text}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
