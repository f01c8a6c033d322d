"""The operator's terminal dashboard (rich): plan view, drones, pairs, alert log.

Two halves. `DashboardState.update` runs in the scan thread after each scan and
only builds an immutable `Snapshot` (tuples, no rendering). `render(snapshot)`
turns a snapshot into rich renderables; the `Dashboard` redraws from the latest
snapshot on rich's own refresh thread, so drawing never delays a scan.

Plan view: top-down ENU (east right, north up), auto-scaled to the drones and
their predicted segments over the look-ahead. Terminal cells are about twice as
tall as wide, so one row spans two columns' worth of metres. Under a warning, each
drone's advice (daemon.guidance, carried by the warning events) is listed with its
conflict-free bands, and an advised manoeuvre is drawn on the plan ('+').
"""

from __future__ import annotations

import io
import logging
import math
import threading
import time
from collections import deque
from dataclasses import dataclass

from rich import box
from rich.console import Console, Group
from rich.layout import Layout
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from alerts.operator import advice_text, bands_text
from daemon.scan_guidance import advised_path_m
from daemon.service.sinks import Sink
from daemon.site.zones import drawn_zones, outline_m

LEVEL_STYLE = {"none": "green", "caution": "bold yellow", "warning": "bold white on red"}
RING_STYLE = {"caution": "yellow", "warning": "red"}
ZONE_STYLE = {"obstacle": "red", "restricted": "magenta", "keep-in": "blue"}
LOG_LINES = 50


@dataclass(frozen=True)
class DroneRow:
    name: str
    link: str
    status: str
    pos_m: tuple[float, float, float] | None
    vel_mps: tuple[float, float, float] | None
    age_s: float | None
    rate_hz: float | None
    plots: int
    rejected: int
    sigma_h_m: float
    path_m: tuple[tuple[float, float], ...] = ()  # predicted (east, north) over p, if curved


@dataclass(frozen=True)
class PairRow:
    drones: tuple[str, str]
    level: str
    horizontal_m: float
    vertical_m: float
    time_to_conflict_s: float | None
    cpa_horizontal_m: float
    cpa_vertical_m: float
    t_cpa_s: float


@dataclass(frozen=True)
class ZoneRow:
    """A drone against a zone: the level up (or predicted), distance now, time to entry."""

    drone: str
    zone: str
    kind: str
    level: str
    distance_m: float
    time_to_entry_s: float | None


@dataclass(frozen=True)
class AdviceRow:
    """A drone's advice under a warning: the operator's words, whether it resolves, its
    conflict-free bands in words, and the advised manoeuvre's (east, north) path (m)."""

    drone: str
    text: str
    resolves: bool
    free: str
    path_m: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Snapshot:
    """What the dashboard draws; ENU metres about the site origin."""

    time_s: float
    title: str
    lookahead_s: float
    shape: str
    horizontal_m: float
    vertical_m: float
    drones: tuple[DroneRow, ...]
    pairs: tuple[PairRow, ...]
    log: tuple[tuple[str, str], ...]  # (style, line), newest first
    zones: tuple[ZoneRow, ...] = ()
    # The site's zones from above: (name, kind, closed (east, north) outline in m).
    outlines: tuple[tuple[str, str, tuple[tuple[float, float], ...]], ...] = ()
    advice: tuple[AdviceRow, ...] = ()


class DashboardState(Sink):
    """Keeps what a snapshot needs across scans: plot rates and the alert log."""

    def __init__(self, config, title="uav-stca"):
        self.config = config
        self.title = title
        outlines = ((z.name, z.kind, outline_m(z.shape)) for z in drawn_zones(config))
        self._outlines = tuple(o for o in outlines if o[2])  # the safe height has none
        self._log: deque[tuple[str, str]] = deque(maxlen=LOG_LINES)
        self._reads: dict[tuple[str, str], str] = {}  # (drone, "fence"/"mission"): status
        self._rates: dict[str, float] = {}
        self._last: dict[str, tuple[float, int]] = {}
        # Each warning's advice, by its threat (drones, zone): (time s, advisories)
        self._advice: dict[tuple, tuple[float, tuple]] = {}
        self._lock = threading.Lock()
        self.snapshot: Snapshot | None = None

    def add_log(self, style: str, line: str):
        with self._lock:
            self._log.appendleft((style, line))

    wants_paths = True  # the plan view draws each drone's predicted path

    def on_scan(self, result, links=()):
        self.update(result, links)

    def update(self, result, links=()) -> Snapshot:
        """Build the snapshot for one ScanResult (and the links' statuses)."""
        for event in result.events:
            level = event.level if event.event == "alert" else "none"
            style = "yellow" if event.event == "track_lost" else LEVEL_STYLE.get(level, "")
            self.add_log(style, log_line(event))
            self._keep_advice(event)
        reads = [(name, "fence", status) for name, status in getattr(result, "fences", ())]
        reads += [(name, "mission", status) for name, status in getattr(result, "plans", ())]
        for name, what, status in reads:  # each autopilot's fence and mission, as read
            if self._reads.get((name, what)) != status:
                self._reads[(name, what)] = status
                self.add_log("yellow" if status.startswith("not used") else "",
                             f"{name}'s {what}: {status}")
        link_state = {name: link.state for link in links for name in link.drones or (link.name,)}
        paths = dict(getattr(result, "paths_m", ()))
        drones = tuple(self._drone_row(t, link_state.get(t.name, "replay"), result.time_s,
                                       paths.get(t.name, ()))
                       for t in result.tracks)
        pairs = tuple(_pair_row(p) for p in result.pairs)
        zones = tuple(ZoneRow(z.drone, z.zone, z.zone_kind,
                              z.level if z.level != "none" else z.predicted,
                              z.details.distance_m, z.details.time_to_entry_s)
                      for z in getattr(result, "zones", ()))
        m = self.config.model
        with self._lock:
            log = tuple(self._log)
        advice = advice_rows(self._advice, {d.name: d for d in drones}, result.time_s,
                             m.lookahead_s)
        self.snapshot = Snapshot(result.time_s, self.title, m.lookahead_s, m.shape,
                                 m.horizontal_m, m.vertical_m, drones, pairs, log, zones,
                                 self._outlines, advice)
        return self.snapshot

    def _keep_advice(self, event):
        """A warning's advice is kept until the threat clears or drops below warning."""
        key = (tuple(event.drones), getattr(event, "zone", None))
        if event.event == "alert" and event.level == "warning" and event.advisories:
            self._advice[key] = (event.time_s, tuple(event.advisories))
        elif event.event in ("alert", "clear"):
            self._advice.pop(key, None)

    def _drone_row(self, track, link: str, now_s: float, path_m=()) -> DroneRow:
        last = self._last.get(track.name)
        if last is not None and now_s > last[0]:
            rate = (track.plots - last[1]) / (now_s - last[0])
            old = self._rates.get(track.name)
            self._rates[track.name] = rate if old is None else 0.7 * old + 0.3 * rate
        self._last[track.name] = (now_s, track.plots)
        return DroneRow(track.name, link, track.status, track.pos_m, track.vel_mps,
                        track.age_s, self._rates.get(track.name), track.plots, track.rejected,
                        track.pos_sigma_h_m, tuple(path_m))


def log_line(event) -> str:
    """An event in a few words: 01:22:01 WARNING drone1/drone2 in 7.5 s, CPA 0.9 m."""
    clock = time.strftime("%H:%M:%S", time.gmtime(event.time_s))
    who = "/".join(event.drones)
    d = event.details
    if event.event in ("zone_active", "zone_inactive"):
        state = "applies from now" if event.event == "zone_active" else "does not apply now"
        return f"{clock} {event.zone_kind} {event.zone} {state}"
    if getattr(event, "zone", None) is not None:
        what = f"{who} {event.zone_kind} {event.zone}"
        if event.event == "clear":
            return f"{clock} CLEAR {what} ({event.reason})"
        t = getattr(d, "time_to_entry_s", None)
        when = "" if t is None else " now" if t == 0 else f" in {t:.1f} s"
        return f"{clock} {event.level.upper()} {what}{when} ({event.change})"
    if event.event == "alert":
        when = ("inside now" if d and d.time_to_conflict_s == 0.0 else
                f"in {d.time_to_conflict_s:.1f} s" if d and d.time_to_conflict_s is not None
                else "")
        cpa = f", CPA {d.cpa_horizontal_m:.1f} m" if d else ""
        return f"{clock} {event.level.upper()} {who} {when}{cpa} ({event.change})"
    if event.event == "clear":
        apart = f", {d.horizontal_m:.0f} m apart" if d else ""
        return f"{clock} CLEAR {who}{apart} ({event.reason})"
    return f"{clock} {event.event.replace('_', ' ')}: {who}"


def _pair_row(p) -> PairRow:
    d = p.details
    return PairRow(p.drones, p.level if p.level != "none" else p.predicted, d.horizontal_m,
                   d.vertical_m, d.time_to_conflict_s, d.cpa_horizontal_m, d.cpa_vertical_m,
                   d.t_cpa_s)


def advice_rows(kept: dict, drones: dict, now_s: float, lookahead_s: float
                ) -> tuple[AdviceRow, ...]:
    """The advice up, one row per drone (the latest warning's where a drone has two)."""
    latest: dict[str, tuple[float, dict]] = {}
    for at_s, advisories in kept.values():
        for a in advisories:
            if a["drone"] not in latest or at_s >= latest[a["drone"]][0]:
                latest[a["drone"]] = (at_s, a)
    return tuple(AdviceRow(name, advice_text(a), bool(a.get("resolves")), bands_text(a),
                           advised_path(a, drones.get(name), now_s - at_s, lookahead_s))
                 for name, (at_s, a) in sorted(latest.items()))


def advised_path(advisory: dict, d: DroneRow | None, since_s: float, lookahead_s: float
                 ) -> tuple[tuple[float, float], ...]:
    """The advised manoeuvre flown from the drone's state now (east, north m over the
    look-ahead), what is left of the operator's reaction first; () for none or continue."""
    if d is None or d.pos_m is None or d.vel_mps is None:
        return ()
    return advised_path_m(advisory, d.pos_m, d.vel_mps, since_s, lookahead_s)


# --- rendering -----------------------------------------------------------------


def render(snap: Snapshot, width: int, height: int) -> Layout:
    """The whole screen for a console of width x height cells."""
    layout = Layout()
    table_rows = max(1, len(snap.drones)) + max(1, len(snap.pairs) + len(snap.zones))
    table_rows += len(snap.advice) + 3 if snap.advice else 0  # a gap, a heading, a rule
    tables_h = min(table_rows + 5, max(7, height // 2))  # two headings, two rules, a gap
    top_h = max(6, height - 1 - tables_h)
    layout.split_column(Layout(_header(snap), name="header", size=1),
                        Layout(name="top", size=top_h), Layout(name="tables"))
    plan_w = max(24, width * 11 // 20)
    plan, scale = plan_view(snap, plan_w - 2, top_h - 2)
    layout["top"].split_row(
        Layout(Panel(plan, title="plan, north up", subtitle=scale, box=box.SQUARE, padding=0),
               name="plan", size=plan_w),
        Layout(Panel(_log_text(snap, top_h - 2), title="alerts, newest first", box=box.SQUARE,
                     padding=0), name="log"))
    tables: list[Table | Text] = [drones_table(snap), Text(""), pairs_table(snap)]
    if snap.advice:
        tables += [Text(""), advice_table(snap)]
    layout["tables"].update(Group(*tables))
    return layout


def _header(snap: Snapshot) -> Text:
    worst = max([p.level for p in snap.pairs] + [z.level for z in snap.zones], key=_rank,
                default="none")
    text = Text(f" {snap.title}  ", style="bold")
    text.append(f"{snap.shape} {snap.horizontal_m:g} m / {snap.vertical_m:g} m, "
                f"p = {snap.lookahead_s:g} s  ")
    label = {"none": "clear sky", "caution": "CAUTION", "warning": "WARNING"}[worst]
    text.append(f" {label} ", style=LEVEL_STYLE[worst])
    return text


def _rank(level: str) -> int:
    return {"none": 0, "caution": 1, "warning": 2}.get(level, 0)


def _log_text(snap: Snapshot, rows: int) -> Text:
    text = Text()  # long lines wrap; the panel crops the oldest at the bottom
    if not snap.log:
        text.append("no alerts", style="dim")
    for style, line in snap.log[:max(1, rows)]:
        text.append(line + "\n", style=style)
    text.rstrip()
    return text


def drones_table(snap: Snapshot) -> Table:
    table = _table()
    for col, justify in (("drone", "left"), ("link", "left"), ("age s", "right"),
                         ("rate Hz", "right"), ("height m", "right"), ("speed m/s", "right"),
                         ("plots/rej", "right"), ("σh m", "right")):
        table.add_column(col, justify=justify, no_wrap=True)  # type: ignore[arg-type]
    for d in snap.drones:
        link = d.link if d.status == "ok" else f"{d.link}/{d.status}"
        style = "" if d.status == "ok" else "yellow"
        table.add_row(d.name, Text(link, style=style), _num(d.age_s, 1), _num(d.rate_hz, 1),
                      _num(d.pos_m[2] if d.pos_m else None, 1),
                      _num(math.hypot(*d.vel_mps[:2]) if d.vel_mps else None, 1),
                      f"{d.plots}/{d.rejected}", _num(d.sigma_h_m, 1))
    return table


def pairs_table(snap: Snapshot) -> Table:
    table = _table()
    for col, justify in (("pair", "left"), ("level", "left"), ("horiz m", "right"),
                         ("vert m", "right"), ("conflict s", "right"),
                         ("CPA h/v m", "right"), ("CPA s", "right")):
        table.add_column(col, justify=justify, no_wrap=True)  # type: ignore[arg-type]
    if not snap.pairs:
        table.add_row(Text("fewer than two drones tracked", style="dim"), "", "", "", "", "", "")
    for p in sorted(snap.pairs, key=lambda p: -_rank(p.level)):
        table.add_row(" / ".join(p.drones), Text(p.level, style=LEVEL_STYLE[p.level]),
                      _num(p.horizontal_m, 1), _num(p.vertical_m, 1),
                      _num(p.time_to_conflict_s, 1),
                      f"{_num(p.cpa_horizontal_m, 1)}/{_num(p.cpa_vertical_m, 1)}",
                      _num(p.t_cpa_s, 1))
    for z in sorted(snap.zones, key=lambda z: -_rank(z.level)):  # a zone: entry time, distance
        table.add_row(f"{z.drone} ▸ {z.zone}", Text(z.level, style=LEVEL_STYLE[z.level]),
                      _num(z.distance_m, 1), "-", _num(z.time_to_entry_s, 1), "-", "-")
    return table


def advice_table(snap: Snapshot) -> Table:
    """Each drone's advice under a warning and its conflict-free bands."""
    table = _table()
    for col in ("drone", "advice", "free bands"):
        table.add_column(col, justify="left", no_wrap=(col != "free bands"))
    for a in snap.advice:
        table.add_row(a.drone,
                      Text(a.text, style="bold green" if a.resolves else "bold yellow"),
                      Text(a.free, style="dim") if a.free else "")
    return table


def _table() -> Table:
    return Table(box=box.SIMPLE_HEAD, show_edge=False, expand=True, pad_edge=False,
                 padding=(0, 1))


def _num(x, digits) -> str:
    """x to `digits` decimals; "-" for none; never "-0.0" (a drone 2 cm below its home
    is at 0.0 m, not at minus nothing)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{round(x, digits) + 0.0:.{digits}f}"


# --- the plan view -----------------------------------------------------------------


def plan_view(snap: Snapshot, cols: int, rows: int) -> tuple[Text, str]:
    """Top-down ENU: each drone's initial, its predicted path ('·' over the
    look-ahead: the motion model's curve, or constant velocity's segment), for an
    alerted pair the ring of radius horizontal_m around both drones (the other drone
    inside the ring = horizontal conflict), and the site's zones ('░', by kind; in the
    alert's colour while one is up).
    Returns the text and its scale."""
    cols, rows = max(cols, 8), max(rows, 3)
    tracked = [d for d in snap.drones if d.pos_m is not None and d.status == "ok"]
    if not tracked:
        return Text("waiting for positions".center(cols)[:cols], style="dim"), ""
    rings = _rings(snap, {d.name: d for d in tracked})
    view = _Viewport(tracked, rings, snap.lookahead_s, cols, rows)
    grid = [[(" ", "")] * cols for _ in range(rows)]
    alerted = {z.zone: z.level for z in snap.zones if z.level in RING_STYLE}
    for name, kind, points in snap.outlines:  # the site's zones, under everything else
        style = RING_STYLE.get(alerted.get(name, ""), ZONE_STYLE.get(kind, "dim"))
        for (x0, y0), (x1, y1) in zip(points[:-1], points[1:]):
            steps = max(2, int(math.hypot(x1 - x0, y1 - y0) / view.metres_per_col * 2))
            for k in range(steps):
                view.put(grid, x0 + (x1 - x0) * k / steps, y0 + (y1 - y0) * k / steps, "░",
                         style)
    for (x, y), radius, style in rings:
        for k in range(72):
            a = k * math.pi / 36
            view.put(grid, x + radius * math.cos(a), y + radius * math.sin(a), "∘", style)
    for d in tracked:
        for x, y in _predicted(d, snap.lookahead_s)[1:]:
            view.put(grid, x, y, "·", "cyan")
    for advice in snap.advice:  # the advised manoeuvres, over the predictions
        for x, y in advice.path_m[1:]:
            view.put(grid, x, y, "+", "green")
    for d in tracked:
        assert d.pos_m is not None  # tracked
        c, r = view.cell(d.pos_m[0], d.pos_m[1])
        label = d.name[: max(1, cols - c - 1)]
        for i, ch in enumerate("●" + label):
            if 0 <= c + i < cols and 0 <= r < rows:
                grid[r][c + i] = (ch, "bold" if i else "bold magenta")
    text = Text(no_wrap=True)
    for r, line in enumerate(grid):
        for ch, style in line:
            text.append(ch, style=style)
        if r < rows - 1:
            text.append("\n")
    return text, f"{view.metres_per_col * 10:.0f} m per 10 columns"


def _predicted(d: DroneRow, lookahead_s: float) -> list[tuple[float, float]]:
    """The drone's predicted (east, north) points over the look-ahead: the motion
    model's curve where the scan drew one, else the straight segment."""
    if d.path_m:
        return list(d.path_m)
    if d.pos_m is None or d.vel_mps is None:
        return []
    return [(d.pos_m[0] + d.vel_mps[0] * lookahead_s * k / 20,
             d.pos_m[1] + d.vel_mps[1] * lookahead_s * k / 20) for k in range(21)]


def _rings(snap: Snapshot, by_name: dict) -> list:
    rings = []
    for p in snap.pairs:
        if p.level in RING_STYLE and all(n in by_name for n in p.drones):
            for name in p.drones:
                pos = by_name[name].pos_m
                rings.append(((pos[0], pos[1]), snap.horizontal_m, RING_STYLE[p.level]))
    return rings


class _Viewport:
    """Metres to cells: fits every drone, its segment end and every ring."""

    def __init__(self, drones, rings, lookahead_s, cols, rows):
        xs, ys = [], []
        for d in drones:
            points = _predicted(d, lookahead_s)
            xs += [x for x, _ in points]
            ys += [y for _, y in points]
        for (x, y), radius, _ in rings:
            xs += [x - radius, x + radius]
            ys += [y - radius, y + radius]
        span_x = max(max(xs) - min(xs), 10.0) * 1.1
        span_y = max(max(ys) - min(ys), 10.0) * 1.1
        self.cols, self.rows = cols, rows
        # A row is about two columns tall: metres per row = 2 x metres per column.
        self.metres_per_col = max(span_x / cols, span_y / (2 * rows))
        self.cx, self.cy = (max(xs) + min(xs)) / 2, (max(ys) + min(ys)) / 2

    def cell(self, x, y) -> tuple[int, int]:
        c = round((x - self.cx) / self.metres_per_col + (self.cols - 1) / 2)
        r = round((self.rows - 1) / 2 - (y - self.cy) / (2 * self.metres_per_col))
        return c, r

    def put(self, grid, x, y, ch, style):
        c, r = self.cell(x, y)
        if 0 <= c < self.cols and 0 <= r < self.rows and grid[r][c][0] == " ":
            grid[r][c] = (ch, style)


# --- the live display ----------------------------------------------------------------


class DashboardLogHandler(logging.Handler):
    """Log records into the dashboard's alert log (events are there already)."""

    def __init__(self, state: DashboardState, level=logging.INFO):
        super().__init__(level)
        self.state = state

    def emit(self, record):
        if getattr(record, "stca_event", False):
            return
        try:
            message = record.getMessage()
        except Exception:  # a bad log call must not break the display
            return
        clock = time.strftime("%H:%M:%S", time.gmtime(record.created))
        if getattr(record, "stca_sent", False):
            self.state.add_log("cyan", f"{clock} -> {message.removeprefix('to ')}")
        elif record.levelno >= logging.WARNING:
            self.state.add_log("yellow", f"{clock} {message}")
        else:
            self.state.add_log("dim", f"{clock} {message}")


class Dashboard:
    """rich Live on the terminal, redrawn at refresh_hz from the latest snapshot."""

    def __init__(self, state: DashboardState, console: Console | None = None,
                 refresh_hz: float = 4.0):
        from rich.live import Live

        self.state = state
        self.console = console or Console()
        self.live = Live(console=self.console, refresh_per_second=refresh_hz, screen=True,
                         get_renderable=self._renderable, redirect_stderr=True,
                         redirect_stdout=True)

    def _renderable(self):
        snap = self.state.snapshot
        if snap is None:
            return Text("uav-stca: opening links, waiting for the first scan ...")
        return render(snap, self.console.width, self.console.height)

    def __enter__(self):
        self.live.start()
        return self

    def __exit__(self, *exc):
        self.live.stop()
        return False


def render_text(snap: Snapshot, width: int, height: int) -> str:
    """The dashboard as plain text at width x height (snapshot tests, reports)."""
    console = Console(width=width, height=height, record=True, file=io.StringIO(),
                      color_system=None, legacy_windows=False)
    console.print(render(snap, width, height))
    return console.export_text()
