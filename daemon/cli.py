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
    rp.add_argument("--report", metavar="FILE",
                    help="write an encounter report: FILE.html (self-contained), .svg or .png")
    rp.add_argument("--realtime", action="store_true",
                    help="replay at the recorded pace, with the dashboard on a terminal")
    rp.add_argument("--no-dashboard", action="store_true",
                    help="with --realtime: no dashboard, event lines only")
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

    demo = sub.add_parser("demo", help="the live daemon on two simulated drones (no hardware)",
                          description="Two simulated drones play a recorded ArduPilot SITL "
                          "head-on encounter as live MAVLink over loopback UDP into the live "
                          "daemon: an alert is raised and cleared within about 40 s.")
    demo.add_argument("--duration", type=float, metavar="S",
                      help="stop after S seconds (default: when the encounter is over)")
    demo.add_argument("--json", action="store_true",
                      help="print every event as a JSON line on stdout (the replay schema)")
    demo.add_argument("--no-dashboard", action="store_true",
                      help="no terminal dashboard, event lines only")

    cc = sub.add_parser("check-config", help="validate a configuration file")
    cc.add_argument("file")
    return parser


def _setup_logging(verbose: int, command: str | None):
    from daemon.logsetup import setup_logging

    # The live service says what it does (links up, tracks lost) at INFO by default.
    base = logging.INFO if command in ("run", "demo") else logging.WARNING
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

    from daemon.report import ReportCollector, ReportError, write_report

    if args.report and not args.report.lower().endswith((".html", ".svg", ".png")):
        print(f"uav-stca replay: --report {args.report}: must end in .html, .svg or .png",
              file=sys.stderr)
        return EXIT_BAD_INPUT

    def emit(event):
        line = to_json(event_to_dict(event)) if args.json else event_to_text(event)
        print(line, flush=True)

    sinks = []
    collector = ReportCollector(config.scan.interval_s) if args.report else None
    if collector is not None:
        sinks.append(collector)
    display = _DashboardFor(args, "uav-stca replay") if args.realtime else None
    if display is not None and display.wanted:
        sinks.append(display.attach_state(config))
    if args.realtime:
        sinks.append(_Pacer())
    try:
        with display or _nothing(), (_nothing() if args.realtime else _progress(drones)) as bar:
            summary = replay(drones, config, on_event=emit, on_progress=bar,
                             on_scan=_fan_out(sinks))
    except TlogError as exc:
        print(f"uav-stca replay: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if collector is not None:
        try:
            write_report(args.report, collector, config, "uav-stca encounter report: "
                         + ", ".join(f"{d.name} ({os.path.basename(d.path)})" for d in drones))
        except (ReportError, OSError) as exc:
            print(f"uav-stca replay: report not written: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.json:
        print(to_json(summary), flush=True)
    else:
        rejected = ", ".join(f"{k} {v}" for k, v in summary["rejected"].items()) or "none"
        print(f"summary: {summary['messages']} messages, {summary['positions']} positions, "
              f"{summary['alerts']} alerts; rejected: {rejected}")
    return EXIT_OK


def _fan_out(sinks):
    if not sinks:
        return None

    def on_scan(result):
        for sink in sinks:
            sink(result)
    return on_scan


class _nothing:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


class _Pacer:
    """Holds each scan back to the recorded pace (replay --realtime)."""

    def __init__(self):
        import time

        self.sleep, self.clock = time.sleep, time.monotonic
        self.origin = None

    def __call__(self, result):
        if self.origin is None:
            self.origin = (result.time_s, self.clock())
        delay = self.origin[1] + (result.time_s - self.origin[0]) - self.clock()
        if delay > 0:
            self.sleep(delay)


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
    from daemon.events import to_json

    service = Service(config, args.config, json_out=_Stdout() if args.json else None)
    service.install_signal_handlers()
    display = _DashboardFor(args, "uav-stca")
    with display:
        display.attach(service)
        code = service.run(duration_s=args.duration)
    if args.json:  # the replay schema's last line: what was seen, rejected, ignored
        print(to_json(service.summary()), flush=True)
    return code


def cmd_demo(args) -> int:
    from daemon.demo import run_demo
    from daemon.events import to_json
    from daemon.service import Service

    def make(config):
        service = Service(config, json_out=_Stdout() if args.json else None)
        service.install_signal_handlers()
        holder.append(service)
        return service

    holder = []
    dashboard = _DashboardFor(args, "uav-stca demo: two simulated drones, head-on")
    with dashboard:
        code = run_demo(lambda config: dashboard.attach(make(config)), args.duration)
    summary = holder[0].summary()
    if args.json:
        print(to_json(summary), flush=True)
    else:
        print(f"demo: {summary['positions']} positions, {summary['alerts']} alerts raised, "
              f"{len(summary['active_at_end'])} still active at the end")
    return code


class _Stdout:
    """Whatever sys.stdout is at the time of writing (the dashboard redirects it)."""

    def write(self, text):
        return sys.stdout.write(text)

    def flush(self):
        sys.stdout.flush()


def _dashboard_wanted(args) -> bool:
    # JSON lines and a full-screen display cannot share a terminal: --json turns it off.
    return not args.no_dashboard and not args.json and sys.stdout.isatty()


class _DashboardFor:
    """The dashboard around a service, when wanted; log lines go into it meanwhile."""

    def __init__(self, args, title: str):
        self.wanted = _dashboard_wanted(args)
        self.title = title
        self.dashboard = None

    def attach(self, service):
        """Show the dashboard for a live Service (when wanted)."""
        if self.wanted:
            update = self.attach_state(service.config)
            service.on_scan = lambda result, links: update(result, links)
        return service

    def attach_state(self, config):
        """Start the dashboard; returns the per-scan update(result, links=())."""
        from daemon.dashboard import Dashboard, DashboardLogHandler, DashboardState

        state = DashboardState(config, self.title)
        root = logging.getLogger()
        self.saved = root.handlers[:]
        root.handlers = [DashboardLogHandler(state)]
        self.dashboard = Dashboard(state).__enter__()
        return state.update

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.dashboard is not None:
            self.dashboard.__exit__(*exc)
            logging.getLogger().handlers = self.saved
        return False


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
    if args.command == "demo":
        return cmd_demo(args)
    parser.print_help()
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
