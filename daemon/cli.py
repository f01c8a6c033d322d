"""The `uav-stca` command line: thin, all work is in the modules it calls."""

from __future__ import annotations

import argparse
import logging
import os
import sys

from daemon import __version__
from daemon.config import Config, ConfigError, load_config, with_overrides

EXIT_OK, EXIT_BAD_INPUT = 0, 2
DEFAULT_CONFIG = "/etc/uav-stca/uav-stca.toml"


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad flag costs one line on stderr and exit 2."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="uav-stca",
        description="Short-term conflict alert for drones: predicts conflicts between every "
        "pair of drones from their MAVLink telemetry and warns the operators.",
    )
    parser.add_argument("--version", action="version", version=f"uav-stca {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more log lines on stderr (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    rp = sub.add_parser("replay", help="replay MAVLink tlogs, one per drone, and print alerts",
                        description="Replay tlogs (one per drone link) through the tracker, "
                        "scan loop and alert engine, as fast as the machine allows.")
    rp.add_argument("drones", nargs="+", metavar="NAME=FILE.tlog",
                    help="a drone's tlog; a bare FILE names the drone after the file's stem")
    rp.add_argument("--config", metavar="FILE", help="TOML configuration (default: built-in)")
    rp.add_argument("--json", action="store_true", help="one JSON object per event on stdout")
    model = rp.add_argument_group("model (override the configuration)")
    model.add_argument("--shape", choices=["ellipsoid", "cylinder"])
    model.add_argument("--horizontal-m", type=float, metavar="M",
                       help="horizontal semi-axis a / cylinder radius HM (m)")
    model.add_argument("--vertical-m", type=float, metavar="M",
                       help="vertical semi-axis c / cylinder half-height VM (m)")
    model.add_argument("--lookahead-s", type=float, metavar="S",
                       help="warning look-ahead p (s)")
    model.add_argument("--scan-interval-s", type=float, metavar="S", help="scan interval t0 (s)")

    run = sub.add_parser("run", help="the live service: listen to every drone, alert operators",
                         description="Open one MAVLink link per configured drone, predict "
                         "every pair every scan interval and send alerts back to the operators.")
    run.add_argument("--config", metavar="FILE", default=DEFAULT_CONFIG,
                     help=f"TOML configuration (default: {DEFAULT_CONFIG})")
    run.add_argument("--json", action="store_true",
                     help="print every event as a JSON line on stdout (the replay schema)")
    run.add_argument("--no-dashboard", action="store_true",
                     help="no terminal dashboard, log lines only")
    run.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")

    cc = sub.add_parser("check-config", help="validate a configuration file")
    cc.add_argument("file")
    return parser


def _setup_logging(verbose: int, command: str | None):
    from daemon.logsetup import setup_logging

    # The live service says what it does (links up, tracks lost) at INFO by default.
    base = logging.INFO if command == "run" else logging.WARNING
    setup_logging(max(logging.DEBUG, base - 10 * verbose))


def _model_overrides(args) -> dict:
    flags = {("model", "shape"): args.shape, ("model", "horizontal_m"): args.horizontal_m,
             ("model", "vertical_m"): args.vertical_m, ("model", "lookahead_s"): args.lookahead_s,
             ("scan", "interval_s"): args.scan_interval_s}
    return {k: v for k, v in flags.items() if v is not None}


def _config_for_replay(args) -> Config:
    config = load_config(args.config) if args.config else Config()
    overrides = _model_overrides(args)
    p = overrides.get(("model", "lookahead_s"))
    if p is not None and p > config.alerts.caution_lookahead_s:
        # A warning look-ahead past the caution one: caution then looks as far.
        overrides[("alerts", "caution_lookahead_s")] = p
    return with_overrides(config, overrides) if overrides else config


def cmd_replay(args) -> int:
    from daemon.events import event_to_dict, event_to_text, to_json
    from daemon.replay import TlogError, parse_drone_args, replay

    try:
        config = _config_for_replay(args)
        drones = parse_drone_args(args.drones)
    except (ConfigError, TlogError) as exc:
        print(f"uav-stca replay: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT

    def emit(event):
        line = to_json(event_to_dict(event)) if args.json else event_to_text(event)
        print(line, flush=True)

    try:
        with _progress(drones) as on_progress:
            summary = replay(drones, config, on_event=emit, on_progress=on_progress)
    except TlogError as exc:
        print(f"uav-stca replay: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.json:
        print(to_json(summary), flush=True)
    else:
        rejected = ", ".join(f"{k} {v}" for k, v in summary["rejected"].items()) or "none"
        print(f"summary: {summary['messages']} messages, {summary['positions']} positions, "
              f"{summary['alerts']} alerts; rejected: {rejected}")
    return EXIT_OK


class _progress:
    """A rich progress bar on stderr when it is a terminal; a no-op otherwise."""

    def __init__(self, drones):
        self.total = sum(os.path.getsize(d.path) for d in drones if os.path.exists(d.path))
        self.bar = None

    def __enter__(self):
        if not sys.stderr.isatty():
            return None
        from rich.console import Console
        from rich.progress import Progress

        self.bar = Progress(console=Console(stderr=True), transient=True)
        self.bar.start()
        task = self.bar.add_task("replay", total=self.total)
        return lambda done: self.bar.update(task, completed=done)

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.stop()
        return False


def cmd_run(args) -> int:
    from daemon.service import Service

    try:
        config = load_config(args.config)
    except ConfigError as exc:
        print(f"uav-stca run: {exc}", file=sys.stderr)
        if args.config == DEFAULT_CONFIG:
            print("uav-stca run: give --config FILE (example: configs/uav-stca.example.toml)",
                  file=sys.stderr)
        return EXIT_BAD_INPUT
    missing = [d.name for d in config.drones if not d.url]
    if not config.drones or missing:
        why = f"drones without url: {', '.join(missing)}" if missing else "no [[drones]]"
        print(f"uav-stca run: {args.config}: {why}", file=sys.stderr)
        return EXIT_BAD_INPUT
    service = Service(config, args.config, json_out=sys.stdout if args.json else None)
    service.install_signal_handlers()
    return service.run(duration_s=args.duration)


def cmd_check_config(args) -> int:
    try:
        config = load_config(args.file)
    except ConfigError as exc:
        for problem in exc.problems:
            print(f"{args.file}: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"{args.file}: ok ({len(config.drones)} drones, {config.model.shape} "
          f"{config.model.horizontal_m:g} m / {config.model.vertical_m:g} m, "
          f"p = {config.model.lookahead_s:g} s, t0 = {config.scan.interval_s:g} s)")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _setup_logging(args.verbose, args.command)
    if args.command == "replay":
        return cmd_replay(args)
    if args.command == "check-config":
        return cmd_check_config(args)
    if args.command == "run":
        return cmd_run(args)
    parser.print_help()
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
