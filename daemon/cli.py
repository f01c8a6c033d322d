"""The `uav-stca` command line: thin, all work is in the modules it calls."""

from __future__ import annotations

import argparse
import logging
import os
import sys

import daemon


def _check_package(package) -> None:
    """Exit 2 with one clear line when `daemon` is another distribution's package: the
    name is generic, and python-daemon installed into the same environment overwrites
    daemon/__init__.py, after which nothing of uav-stca's would import right."""
    if not getattr(package, "__uav_stca__", False):
        where = getattr(package, "__file__", None) or "?"
        print(f"uav-stca: the installed package 'daemon' ({where}) is not uav-stca's "
              "(python-daemon installed over it?); install uav-stca into a virtual "
              "environment of its own, as README.md says", file=sys.stderr)
        raise SystemExit(2)


_check_package(daemon)

from daemon import __version__  # noqa: E402
from daemon.config import (  # noqa: E402
    Config,
    ConfigError,
    keep_orders,
    load_config,
    with_overrides,
)
from daemon.service.sinks import JsonLines, Sink  # noqa: E402

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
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
    rp.add_argument("--align", choices=["first-fix"],
                    help="first-fix: shift each later tlog so that its first fix comes when "
                    "the first tlog's does (flights recorded at different times)")
    rp.add_argument("--shift", action="append", default=[], metavar="NAME=SECONDS",
                    help="shift one drone's tlog clock by SECONDS (repeatable; after --align)")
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

    ev = sub.add_parser(
        "evaluate", help="judge the alerts of recorded flights against what was flown",
        description="Replay every encounter folder under DIR (one tlog per drone, named "
        "after the file) and judge each pair against its flown tracks (SIM_STATE where the "
        "tlogs have it, else the telemetry): hit, late, missed, nuisance, near or quiet. "
        "Exit 0 when nothing is missed, late or a nuisance, 1 when something is, 2 on bad "
        "input.")
    ev.add_argument("dirs", nargs="+", metavar="DIR",
                    help="an encounter folder, or a folder of them (searched recursively)")
    ev.add_argument("--config", metavar="FILE", help="TOML configuration (default: built-in)")
    ev.add_argument("--json", action="store_true",
                    help="one JSON object per encounter pair, then a summary line")
    ev.add_argument("--junit", metavar="FILE",
                    help="also write JUnit XML: one testcase per encounter pair")
    ev.add_argument("--min-lead-s", type=float, default=None, metavar="S",
                    help="a warning must come this long before entry to be a hit "
                    "(default 3; expected.toml may state its own)")
    ev.add_argument("--nuisance-factor", type=float, default=None, metavar="K",
                    help="a warning whose pair stayed outside K times the volume is a "
                    "nuisance (default 2)")
    ev.add_argument("--sweep", action="append", default=[], metavar="KEY=V1,V2,...",
                    help="evaluate every combination of these settings (repeatable)")
    ev.add_argument("--plot", metavar="FILE",
                    help="with --sweep: a picture of lead against nuisance rate (.png, .svg)")
    ev.add_argument("--jobs", type=int, default=None, metavar="N",
                    help="processes to evaluate the encounters (and a sweep's settings) on "
                    "(default: every core); the output is the same in the same order")

    cc = sub.add_parser("check-config", help="validate a configuration file",
                        description="Validate a configuration file and say what it gave: per "
                        "zone file, the zones loaded by kind, the features skipped and why, "
                        "those beyond [site] zone_radius_m. Exit 2 on a problem (a zone file "
                        "that yields nothing usable among them).")
    cc.add_argument("file")
    cc.add_argument("--list", action="store_true",
                    help="also list every zone: name, identifier, kind, shape, heights, "
                    "distance from the origin")
    cc.add_argument("--strict", action="store_true",
                    help="exit 2 when any feature of a zone file was skipped")
    for command in sub.choices.values():  # -v after the subcommand too
        command.add_argument("-v", "--verbose", action="count", default=0, dest="sub_verbose",
                             help="more log lines on stderr (-vv for debug)")
    return parser


def _setup_logging(verbose: int, command: str | None):
    from daemon.service.logsetup import setup_logging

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
    # A warning look-ahead past the caution one: caution then looks as far.
    overrides = keep_orders(config, _model_overrides(args))
    return with_overrides(config, overrides) if overrides else config


def cmd_replay(args) -> int:
    from daemon.offline.replay import TlogError, parse_drone_args, replay

    try:
        config = _config_for_replay(args)
        drones = parse_drone_args(args.drones)
        shifts = _shifts(args.shift)
    except (ConfigError, TlogError) as exc:
        print(f"uav-stca replay: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT

    from daemon.offline.report import ReportCollector, ReportError, write_report

    if args.report and not args.report.lower().endswith((".html", ".svg", ".png")):
        print(f"uav-stca replay: --report {args.report}: must end in .html, .svg or .png",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.report:
        try:
            import matplotlib  # noqa: F401 (checked before the replay, not after it)
        except ImportError:
            print("uav-stca replay: --report needs matplotlib: pip install 'uav-stca[report]'",
                  file=sys.stderr)
            return EXIT_BAD_INPUT

    sinks: list = [JsonLines(_Stdout()) if args.json else _TextLines()]
    collector = ReportCollector(config.scan.interval_s, config.model.lookahead_s) \
        if args.report else None
    if collector is not None:
        sinks.append(collector)
    display = _DashboardFor(args, "uav-stca replay") if args.realtime else None
    if display is not None and display.wanted:
        sinks.insert(0, display.attach_state(config))
    if args.realtime:
        sinks.insert(0, _Pacer())
    try:
        with display or _nothing(), (_nothing() if args.realtime else _progress(drones)) as bar:
            summary = replay(drones, config, on_progress=bar, align=args.align, shifts=shifts,
                             sinks=sinks)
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
        from daemon.service.events import to_json

        print(to_json(summary), flush=True)
    else:
        _print_replay_summary(summary)
    return EXIT_OK


def _shifts(items: list[str]) -> dict[str, float]:
    """--shift NAME=SECONDS items as {name: s}."""
    from daemon.offline.replay import TlogError

    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            seconds = float(value)
        except ValueError:
            seconds = float("nan")
        if not sep or not name or not -1e9 < seconds < 1e9:
            raise TlogError(f"--shift {item}: expected NAME=SECONDS (a drone's name, seconds "
                            "to add to its tlog's clock)")
        out[name] = out.get(name, 0.0) + seconds
    return out


def _print_replay_summary(summary: dict):
    """Each drone (its autopilot, positions accepted of received), then the summary line."""
    for d in summary["drones"]:
        who = ("no autopilot heard" if d["sysid"] is None
               else f"sysid {d['sysid']} compid {d['compid']}")
        print(f"drone {d['name']}: {who}, {d['positions_accepted']} of "
              f"{d['positions_received']} positions accepted")
    rejected = ", ".join(f"{k} {v}" for k, v in summary["rejected"].items()) or "none"
    ignored = ", ".join(f"{k} {v}" for k, v in summary["ignored"].items()) or "none"
    print(f"summary: {summary['messages']} messages, {summary['positions']} positions received "
          f"({summary['positions_accepted']} accepted), {summary['alerts']} alerts; rejected: "
          f"{rejected}; ignored: {ignored} (before_lock: before the autopilot was heard; "
          "other_source: other senders, the ground station's own frames among them)")


class _TextLines(Sink):
    """Each event as a readable line on stdout (replay without --json)."""

    def on_event(self, event):
        from daemon.service.events import event_to_text

        print(event_to_text(event), flush=True)


class _nothing:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


class _Pacer(Sink):
    """Holds each scan back to the recorded pace (replay --realtime)."""

    def __init__(self):
        import time

        self.sleep, self.clock = time.sleep, time.monotonic
        self.origin = None

    def on_scan(self, result, links=()):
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
    from daemon.service.live import Service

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
    from daemon.service.events import to_json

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
    from daemon.offline.demo import run_demo
    from daemon.service.events import to_json
    from daemon.service.live import Service

    def make(config):
        service = Service(config, json_out=_Stdout() if args.json else None)
        service.install_signal_handlers()
        holder.append(service)
        return service

    holder: list[Service] = []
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
            service.add_sink(self.attach_state(service.config))
        return service

    def attach_state(self, config):
        """Start the dashboard; returns its state, a sink of the scans."""
        from daemon.dashboard import Dashboard, DashboardLogHandler, DashboardState

        state = DashboardState(config, self.title)
        root = logging.getLogger()
        self.saved = root.handlers[:]
        root.handlers = [DashboardLogHandler(state)]
        self.dashboard = Dashboard(state).__enter__()
        return state

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.dashboard is not None:
            self.dashboard.__exit__(*exc)
            logging.getLogger().handlers = self.saved
        return False


def cmd_evaluate(args) -> int:
    from daemon.offline import evaluate as ev

    def bad(message: str) -> int:
        print(f"uav-stca evaluate: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT

    min_lead = ev.DEFAULT_MIN_LEAD_S if args.min_lead_s is None else args.min_lead_s
    factor = ev.DEFAULT_NUISANCE_FACTOR if args.nuisance_factor is None \
        else args.nuisance_factor
    if not 0 <= min_lead <= 600:
        return bad(f"--min-lead-s {min_lead:g}: must be in [0, 600] s")
    if not 1 <= factor <= 100:
        return bad(f"--nuisance-factor {factor:g}: must be in [1, 100]")
    if args.plot and not args.sweep:
        return bad("--plot draws a sweep: give --sweep KEY=V1,V2,...")
    if args.jobs is not None and args.jobs < 1:
        return bad(f"--jobs {args.jobs}: must be at least 1")
    try:
        config = load_config(args.config) if args.config else Config()
        from daemon.site.zones import site_zones

        encounters = ev.find_encounters(args.dirs, single=bool(site_zones(config)))
        if args.sweep:
            return _evaluate_sweep(args, config, encounters, min_lead, factor)
        from daemon.offline import sweep

        with _Bar(len(encounters), "evaluate") as bar:  # the encounters over --jobs processes
            results = sweep.run(encounters, [sweep.Setting((), config)], min_lead, factor,
                                args.jobs, bar)[0]
    except (ConfigError, ev.EvaluateError) as exc:
        return bad(str(exc))
    summary = ev.summary(results)
    if args.json:
        from daemon.service.events import to_json

        for r in results:
            print(to_json(r.to_dict()))
        print(to_json(summary), flush=True)
    else:
        _print_verdicts(results, summary, args.dirs)
    if args.junit:
        try:
            with open(args.junit, "w") as f:
                f.write(ev.junit_xml(results))
        except OSError as exc:
            return bad(f"--junit {args.junit}: cannot write ({exc.strerror or exc})")
    return EXIT_OK if summary["passed"] else EXIT_FAILED


def _evaluate_sweep(args, config, encounters, min_lead, factor) -> int:
    from daemon.offline import sweep
    from daemon.service.events import to_json

    grid = sweep.settings(config, args.sweep)
    if args.plot:
        if not args.plot.lower().endswith((".png", ".svg")):
            raise ConfigError([f"--plot {args.plot}: must end in .png or .svg"])
        try:
            import matplotlib  # noqa: F401
        except ImportError as exc:
            raise ConfigError(["--plot needs matplotlib: pip install 'uav-stca[report]'"]) from exc
    with _Bar(len(grid) * len(encounters), f"sweep: {len(grid)} settings") as bar:
        per_setting = sweep.run(encounters, grid, min_lead, factor, args.jobs, bar)
    rows = [sweep.setting_row(s, r) for s, r in zip(grid, per_setting)]
    if args.json:
        for row in rows:
            print(to_json(row))
    else:
        _print_sweep(grid, rows, len(encounters))
    if args.plot:
        sweep.plot(rows, [s.label for s in grid], args.plot)
    return EXIT_OK


def _print_verdicts(results, summary, roots):
    from collections import Counter

    from rich.console import Console
    from rich.table import Table

    from daemon.offline.evaluate import FAILING

    colour = {"hit": "green", "quiet": "green", "near": "yellow", "late": "red",
              "missed": "bold red", "nuisance": "red", "untracked": "bold red"}
    table = Table(title="uav-stca evaluate", box=None, pad_edge=False)
    for col, justify in (("encounter", "left"), ("pair", "left"), ("cpa h m", "right"),
                         ("v m", "right"), ("x vol", "right"), ("in", "right"),
                         ("lead s", "right"), ("verdict", "left")):
        table.add_column(col, justify=justify, no_wrap=col != "encounter")
    for r in results:
        missing = r.flown_cpa_horizontal_m is None
        table.add_row(_short(r.encounter, roots) + (" *" if r.stated else ""),
                      (f"{r.drones[0]} ▸ {r.zone}" if hasattr(r, "zone") else "/".join(r.drones)),
                      "-" if missing else f"{r.flown_cpa_horizontal_m:.2f}",
                      "-" if missing else f"{r.flown_cpa_vertical_m:.2f}",
                      "-" if missing else f"{r.flown_cpa_normalized:.2f}",
                      str(r.entries) if r.entries else "-",
                      "-" if r.warning_lead_s is None else f"{r.warning_lead_s:.1f}",
                      f"[{colour[r.verdict]}]{r.verdict}[/]")
    kinds = Counter(r.truth for r in results)
    notes = ("cpa: the flown closest approach (horizontal, vertical, and as a fraction of "
             "the volume: < 1 inside); in: entries; lead: warning before entry; untracked: a "
             "drone tracked for less than half the time it flew; truth: "
             + ", ".join(f"{n} from {'SIM_STATE' if k == 'sim_state' else 'telemetry'}"
                         for k, n in sorted(kinds.items()))
             + ("; * stated by expected.toml" if any(r.stated for r in results) else ""))
    console = Console()
    console.print(table)
    console.print(notes, style="dim")
    v = summary["verdicts"]
    failed = sum(v[k] for k in FAILING)
    lead = summary["warning_lead_median_s"]
    zones = (f" and {summary['drone_zone_pairs']} drone-zone pairs"
             if summary.get("drone_zone_pairs") else "")
    console.print(f"{summary['pairs']} pairs{zones} in {summary['encounters']} encounters: "
                  + ", ".join(f"{v[k]} {k}" for k in v if v[k])
                  + (f"; warning lead median {lead:.1f} s" if lead is not None else "")
                  + ("; [green]all good[/]" if not failed else f"; [red]{failed} failing[/]"))


def _short(folder: str, roots) -> str:
    """A folder relative to the DIR it was found under (the DIR's own name if it is one)."""
    for root in roots:
        rel = os.path.relpath(folder, root)
        if not rel.startswith(".."):
            return os.path.basename(os.path.normpath(root)) if rel == "." else rel
    return folder


def _print_sweep(grid, rows, encounters: int):
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"uav-stca evaluate --sweep ({encounters} encounters per setting)",
                  box=None, pad_edge=False)
    keys = [key for (_, key), _ in grid[0].values] if grid else []
    stats = ("missed", "late", "nuisance", "near", "hit", "quiet", "untracked", "misguided")
    for col in (*keys, "miss", "late", "nuis", "near", "hit", "quiet", "untr", "misg", "med s",
                "p10 s"):
        table.add_column(col, justify="right", no_wrap=True)

    def num(x):
        return "-" if x is None else f"{x:.1f}"

    for s, row in zip(grid, rows):
        table.add_row(*(f"{v:g}" if isinstance(v, float) else str(v) for _, v in s.values),
                      *(str(row[k]) for k in stats),
                      num(row["warning_lead_median_s"]), num(row["warning_lead_p10_s"]))
    table.caption = ("miss(ed), late, nuis(ance), near, hit, quiet, untr(acked), misg(uided): "
                     "pairs; med s, "
                     "p10 s: "
                     "warning lead before entry, median and 10th percentile")
    Console().print(table)


class _Bar:
    """A rich progress bar on stderr while work goes on (shown on a terminal)."""

    def __init__(self, total: int, what: str):
        self.total, self.what = total, what
        self.progress = None

    def __enter__(self):
        from rich.console import Console
        from rich.progress import Progress

        console = Console(stderr=True)
        if console.is_terminal:
            self.progress = Progress(console=console, transient=True)
            self.progress.start()
            self.task = self.progress.add_task(self.what, total=self.total)
        return self.advance

    def advance(self):
        if self.progress is not None:
            self.progress.advance(self.task)

    def __exit__(self, *exc):
        if self.progress is not None:
            self.progress.stop()
        return False


def cmd_check_config(args) -> int:
    from daemon.site.report import zone_file_lines, zone_list

    try:
        config = load_config(args.file)
    except ConfigError as exc:
        for problem in exc.problems:
            print(f"{args.file}: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"{args.file}: ok ({len(config.drones)} drones, {config.model.shape} "
          f"{config.model.horizontal_m:g} m / {config.model.vertical_m:g} m, "
          f"p = {config.model.lookahead_s:g} s, t0 = {config.scan.interval_s:g} s)")
    print(f"zones: {len(config.zones)} of [[zones]], {len(config.file_zones)} from "
          f"{len(config.zone_files)} zone files")
    for line in zone_file_lines(config):
        print(line)
    if args.list:
        for line in zone_list(config):
            print(line)
    skipped = sum(len(read.skipped) for read in config.zone_files)
    if args.strict and skipped:
        print(f"{args.file}: --strict: {skipped} features of zone files skipped",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK


def reference_markdown() -> str:
    """The command-line reference (docs/reference/cli.md), from the parser's own help at 100
    columns: `python docs/generate.py` writes it, tests/test_docs.py checks it is current."""
    previous = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"
    try:
        parser = build_parser()
        out = ["# Command-line reference", "",
               "Generated from `daemon/cli.py` by `python docs/generate.py`; do not edit by "
               "hand. `uav-stca` and `python -m daemon` are the same program.", "",
               "```text", parser.format_help().rstrip(), "```", ""]
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        for name, command in sub.choices.items():
            out += [f"## `uav-stca {name}`", "", "```text", command.format_help().rstrip(),
                    "```", ""]
        return "\n".join(out)
    finally:
        if previous is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = previous


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _setup_logging(args.verbose + getattr(args, "sub_verbose", 0), args.command)
    if args.command == "replay":
        return cmd_replay(args)
    if args.command == "check-config":
        return cmd_check_config(args)
    if args.command == "run":
        return cmd_run(args)
    if args.command == "demo":
        return cmd_demo(args)
    if args.command == "evaluate":
        return cmd_evaluate(args)
    parser.print_help()
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
