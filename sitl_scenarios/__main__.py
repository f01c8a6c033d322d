"""python -m sitl_scenarios list | run NAME ... | replay-check NAME|all

  run NAME [--vehicles sim|ardupilot|px4] [--record DIR] [--check] [--sitl-binary PATH]
           [--rate-hz HZ]
      fly the scenario (sim: MAVSDK-simulated vehicles), record one tlog per drone and the
      measured closest approach in DIR; --check runs the live daemon on it and checks the
      scenario's expected outcome (exit 1 when not met)
  replay-check NAME|all
      replay the scenario's recorded tlogs through the daemon and check the expected outcome

Exit: 0 as expected, 1 an expected outcome not met, 2 bad input or no such SITL here.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from sitl_scenarios.scenario import ScenarioError, load_scenario, scenario_names


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sitl_scenarios", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-v", "--verbose", action="store_true")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the scenarios")
    run = sub.add_parser("run", help="fly a scenario and record it")
    run.add_argument("name")
    run.add_argument("--vehicles", choices=["sim", "ardupilot", "px4"], default="sim")
    run.add_argument("--record", metavar="DIR", default=None,
                     help="where the tlogs go (default: out/<name>)")
    run.add_argument("--check", action="store_true",
                     help="run the live daemon on the flight and check the expected outcome")
    run.add_argument("--sitl-binary", metavar="PATH")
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
                print(f"{name:24} {'warning' if s.expected.warning else 'no warning':10} "
                      f"{s.description}")
            return 0
        if args.command == "run":
            return _run(args)
        names = scenario_names() if args.name == "all" else [args.name]
        return max(_replay_check(name) for name in names)
    except ScenarioError as exc:
        print(f"sitl_scenarios: {exc}", file=sys.stderr)
        return 2


def _run(args) -> int:
    from sitl_scenarios.runner import NoSitl, run_scenario

    scenario = load_scenario(args.name)
    record = Path(args.record or f"out/{scenario.name}")
    try:
        result = run_scenario(scenario, record, args.vehicles, args.check, args.sitl_binary,
                              args.rate_hz)
    except NoSitl as exc:
        print(f"sitl_scenarios: {exc}", file=sys.stderr)
        return 2
    cpa = result["closest_approach"]
    if cpa is None:
        print(f"{scenario.name}: nothing recorded in {record}", file=sys.stderr)
        return 1
    print(f"{scenario.name}: recorded {', '.join(result['tlogs'])} in {record}; closest "
          f"approach {cpa['horizontal_m']:.2f} m / {cpa['vertical_m']:.2f} m")
    if "live" not in result:
        return 0
    return _report(scenario.name, "live", result["live"]["problems"],
                   result["live"]["warning_lead_s"])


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
