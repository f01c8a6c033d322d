"""Encounter report: `uav-stca replay ... --report FILE` (.html, .svg or .png).

For each pair that was alerted (or, with no alert, the pair that came closest):
separation over time, horizontal and vertical, with the volume's thresholds
(a and c) and the alert levels as coloured bands, the closest approach marked;
and a plan view of both tracks (ENU, east right, north up) with the points
where each alert was raised, and each warning's advice (daemon.guidance): the advised
manoeuvre drawn from where the drone was, dashed, and listed with its conflict-free bands.
The HTML is self-contained: inline SVG plus the
series as JSON (`<script type="application/json" id="uav-stca-series">`), so
a safety manager can check the numbers and a test can read them.

matplotlib is an optional dependency (`pip install 'uav-stca[report]'`).
"""

from __future__ import annotations

import html
import io
import json
import math
from dataclasses import dataclass, field

from alerts.operator import advice_text, bands_text
from daemon.scan_guidance import advised_path_m
from daemon.service.sinks import Sink

LEVEL_COLOURS = {"caution": "#f5c518", "warning": "#e03131"}


class ReportError(Exception):
    pass


@dataclass
class PairSeries:
    drones: tuple[str, str]
    time_s: list = field(default_factory=list)
    horizontal_m: list = field(default_factory=list)
    vertical_m: list = field(default_factory=list)
    level: list = field(default_factory=list)
    # The closest approach: between scans the drones may pass closer than at any
    # scan, so a scan's predicted CPA counts when it falls before the next scan.
    closest_point: tuple[float, float, float] | None = None  # (time_s, horizontal_m, vertical_m)

    def add(self, t: float, details, level: str, interval_s: float):
        self.time_s.append(t)
        self.horizontal_m.append(details.horizontal_m)
        self.vertical_m.append(details.vertical_m)
        self.level.append(level)
        candidates = [(t, details.horizontal_m, details.vertical_m)]
        if details.t_cpa_s <= interval_s:
            candidates.append((t + details.t_cpa_s, details.cpa_horizontal_m,
                               details.cpa_vertical_m))
        for c in candidates:
            if self.closest_point is None or _dist(c) < _dist(self.closest_point):
                self.closest_point = c


def _dist(point) -> float:
    return math.hypot(point[1], point[2])


class ReportCollector(Sink):
    """Gathers, scan by scan, what the report draws (a sink of replay's scans)."""

    def __init__(self, interval_s: float, lookahead_s: float = 10.0):
        self.interval_s = interval_s
        self.lookahead_s = lookahead_s  # how far an advised manoeuvre is drawn (s)
        self.tracks: dict[str, tuple[list, list, list]] = {}
        self.pairs: dict[tuple[str, str], PairSeries] = {}
        self.alert_points: list[dict] = []
        self.zone_alerts: list[dict] = []  # drone-zone alerts and clears, in order
        self.advice: list[dict] = []  # each warning's advice that changed, in order
        self._told: dict[str, str] = {}  # each drone's last advice text
        self.t0: float | None = None

    def on_scan(self, result, links=()):
        self(result)

    def __call__(self, result):
        if self.t0 is None:
            self.t0 = result.time_s
        t = result.time_s - self.t0
        positions, velocities = {}, {}
        for track in result.tracks:
            if track.status == "ok" and track.pos_m is not None:
                ts, xs, ys = self.tracks.setdefault(track.name, ([], [], []))
                ts.append(t), xs.append(track.pos_m[0]), ys.append(track.pos_m[1])
                positions[track.name] = track.pos_m
                velocities[track.name] = track.vel_mps
        for pair in result.pairs:
            series = self.pairs.setdefault(pair.drones, PairSeries(pair.drones))
            series.add(t, pair.details, pair.level, self.interval_s)
        for event in result.events:
            self._advice(t, event, positions, velocities)
            if getattr(event, "zone", None) is not None:
                d = event.details
                self.zone_alerts.append({
                    "time_s": round(t, 3), "event": event.event, "level": event.level,
                    "drone": event.drones[0], "zone": event.zone, "zone_kind": event.zone_kind,
                    "time_to_entry_s": getattr(d, "time_to_entry_s", None)})
                continue
            if event.event == "alert":
                self.alert_points.append({
                    "time_s": t, "level": event.level, "change": event.change,
                    "drones": list(event.drones),
                    "positions": {n: list(positions[n][:2]) for n in event.drones
                                  if n in positions}})

    def _advice(self, t: float, event, positions, velocities):
        """A warning's advisories, each drone's kept where its words changed."""
        if event.event != "alert" or not getattr(event, "advisories", ()):
            return
        for a in event.advisories:
            name, text = a["drone"], advice_text(a)
            if self._told.get(name) == text:
                continue
            self._told[name] = text
            pos, vel = positions.get(name), velocities.get(name)
            path = () if pos is None or vel is None else advised_path_m(
                a, pos, vel, 0.0, self.lookahead_s)
            self.advice.append({"time_s": round(t, 3), "drone": name, "text": text,
                                "resolves": bool(a.get("resolves")),
                                "threat": list(event.drones), "bands": bands_text(a),
                                "path_m": [[round(x, 2), round(y, 2)] for x, y in path]})

    def reported_pairs(self) -> list[PairSeries]:
        alerted = [s for s in self.pairs.values() if any(lv != "none" for lv in s.level)]
        if alerted:
            return sorted(alerted, key=lambda s: s.drones)
        closest = [s for s in self.pairs.values() if s.time_s]
        if not closest:
            return []
        return [min(closest, key=lambda s: _dist(s.closest_point))]

    def series_dict(self, config) -> dict:
        out = {"start_unix_s": self.t0, "shape": config.model.shape,
               "horizontal_m": config.model.horizontal_m, "vertical_m": config.model.vertical_m,
               "lookahead_s": config.model.lookahead_s, "pairs": [], "alerts": self.alert_points,
               "zone_alerts": self.zone_alerts, "advice": self.advice}
        for s in self.reported_pairs():
            assert s.closest_point is not None  # a reported pair was seen
            t, h, v = s.closest_point
            out["pairs"].append({
                "drones": list(s.drones), "time_s": _rounded(s.time_s),
                "horizontal_m": _rounded(s.horizontal_m), "vertical_m": _rounded(s.vertical_m),
                "level": s.level,
                "closest": {"time_s": round(t, 3), "horizontal_m": round(h, 3),
                            "vertical_m": round(v, 3)}})
        return out


def _rounded(values, digits=3):
    return [round(v, digits) for v in values]


def write_report(path: str, collector: ReportCollector, config, title: str):
    """Draw and write the report; the suffix of path picks the format."""
    suffix = path.rsplit(".", 1)[-1].lower() if "." in path else ""
    if suffix not in ("html", "svg", "png"):
        raise ReportError(f"{path}: the report must end in .html, .svg or .png")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ReportError("the report needs matplotlib: pip install 'uav-stca[report]'") from exc
    pairs = collector.reported_pairs()
    if not pairs:
        raise ReportError("nothing to report: fewer than two drones were ever tracked together")
    matplotlib.rcParams["svg.fonttype"] = "none"  # text stays text in SVG
    fig = _figure(plt, collector, pairs, config, title)
    try:
        if suffix == "png":
            fig.savefig(path, format="png", dpi=110)
            return
        buf = io.StringIO()
        fig.savefig(buf, format="svg")
        svg = buf.getvalue()
    finally:
        plt.close(fig)
    if suffix == "svg":
        with open(path, "w", encoding="utf-8") as f:
            f.write(svg)
        return
    data = json.dumps(collector.series_dict(config), separators=(",", ":"))
    with open(path, "w", encoding="utf-8") as f:
        f.write(_html(title, svg[svg.index("<svg"):], data, collector, config))


def _figure(plt, collector, pairs, config, title):
    a, c = config.model.horizontal_m, config.model.vertical_m
    fig, axes = plt.subplots(len(pairs), 2, figsize=(12, 4.2 * len(pairs)), squeeze=False,
                             gridspec_kw={"width_ratios": [3, 2]})
    fig.suptitle(title)
    for row, s in zip(axes, pairs):
        ax, plan = row
        ax.plot(s.time_s, s.horizontal_m, label="horizontal separation (m)", color="#1c7ed6")
        ax.plot(s.time_s, s.vertical_m, label="vertical separation (m)", color="#2f9e44")
        ax.axhline(a, color="#1c7ed6", linestyle="--", linewidth=0.8,
                   label=f"horizontal threshold a = {a:g} m")
        ax.axhline(c, color="#2f9e44", linestyle="--", linewidth=0.8,
                   label=f"vertical threshold c = {c:g} m")
        for start, end, level in _bands(s):
            ax.axvspan(start, end, color=LEVEL_COLOURS[level], alpha=0.25, linewidth=0,
                       label=f"{level} alert")
        t, h, v = s.closest_point
        ax.plot([t], [h], "kv", label="closest approach")
        ax.annotate(f"closest {h:.1f} m / {v:.1f} m", (t, h), textcoords="offset points",
                    xytext=(6, 10))
        ax.set_xlabel(f"time (s) from {_utc(collector.t0)}")
        ax.set_ylabel("separation (m)")
        ax.set_title(" / ".join(s.drones))
        ax.set_yscale("symlog", linthresh=max(a, c) * 2)
        handles, labels = ax.get_legend_handles_labels()
        unique = dict(zip(labels, handles))
        ax.legend(unique.values(), unique.keys(), fontsize=8, loc="upper right")
        _plan(plan, collector, s)
    fig.tight_layout()
    return fig


def _plan(ax, collector, s):
    for name, colour in zip(s.drones, ("#5f3dc4", "#e8590c")):
        ts, xs, ys = collector.tracks.get(name, ([], [], []))
        ax.plot(xs, ys, color=colour, label=f"{name} track", linewidth=1)
        if xs:
            ax.plot(xs[-1:], ys[-1:], "o", color=colour)
    for point in collector.alert_points:
        if tuple(point["drones"]) != s.drones:
            continue
        for pos in point["positions"].values():
            ax.plot([pos[0]], [pos[1]], "^", color=LEVEL_COLOURS[point["level"]],
                    markeredgecolor="black", label=f"{point['level']} {point['change']}")
    for advice in collector.advice:
        if tuple(advice["threat"]) == s.drones and advice["path_m"]:
            xs, ys = zip(*advice["path_m"])
            ax.plot(xs, ys, "--", color="#2f9e44", linewidth=1.2, label="advised manoeuvre")
            ax.annotate(f"{advice['drone']}: {advice['text']}", (xs[-1], ys[-1]),
                        fontsize=7, color="#2f9e44")
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title("plan view, alert points")


def _bands(s: PairSeries):
    """(start_s, end_s, level) runs where the pair's alert level was up."""
    bands, start, current = [], None, "none"
    for t, level in zip(s.time_s + [math.inf], s.level + ["none"]):
        if level != current:
            if current != "none":
                bands.append((start, t if math.isfinite(t) else s.time_s[-1], current))
            start, current = t, level
    return bands


def _utc(t) -> str:
    import time

    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(t)) if t else "start"


def _html(title, svg, data, collector, config) -> str:
    rows = []
    for p in collector.series_dict(config)["pairs"]:
        cl = p["closest"]
        raised = [a for a in collector.alert_points if a["drones"] == p["drones"]]
        first = f"{raised[0]['time_s']:.1f} s ({raised[0]['level']})" if raised else "none"
        lead = (f"{cl['time_s'] - raised[0]['time_s']:.1f} s" if raised else "-")
        rows.append(f"<tr><td>{html.escape(' / '.join(p['drones']))}</td>"
                    f"<td>{cl['horizontal_m']:.1f} m / {cl['vertical_m']:.1f} m at "
                    f"{cl['time_s']:.1f} s</td><td>{first}</td><td>{lead}</td></tr>")
    zone_rows = "".join(
        f"<tr><td>{z['time_s']:.1f} s</td><td>{html.escape(z['drone'])}</td>"
        f"<td>{html.escape(z['zone_kind'] or '')} {html.escape(z['zone'])}</td>"
        f"<td>{z['event']} {z['level'] or ''}</td><td>"
        + ("-" if z["time_to_entry_s"] is None else f"{z['time_to_entry_s']:.1f} s")
        + "</td></tr>" for z in collector.zone_alerts)
    zones_table = ("<h2>Zone alerts</h2><table><tr><th>time</th><th>drone</th><th>zone</th>"
                   f"<th>alert</th><th>entry in</th></tr>{zone_rows}</table>"
                   if collector.zone_alerts else "")
    advice_rows = "".join(
        f"<tr><td>{a['time_s']:.1f} s</td><td>{html.escape(a['drone'])}</td>"
        f"<td>{html.escape(a['text'])}</td><td>{'yes' if a['resolves'] else 'no'}</td>"
        f"<td>{html.escape(a['bands'])}</td></tr>" for a in collector.advice)
    advice_table = ("<h2>Advice</h2><table><tr><th>time</th><th>drone</th><th>advice</th>"
                    f"<th>resolves</th><th>free bands</th></tr>{advice_rows}</table>"
                    if collector.advice else "")
    m = config.model
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;margin:1.5em}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:4px 8px}}</style></head><body>
<h1>{html.escape(title)}</h1>
<p>Model: {m.shape}, a = {m.horizontal_m:g} m, c = {m.vertical_m:g} m, look-ahead
p = {m.lookahead_s:g} s, scan interval {config.scan.interval_s:g} s. Times from
{_utc(collector.t0)}.</p>
<table><tr><th>pair</th><th>closest approach</th><th>first alert</th>
<th>alert lead before closest</th></tr>
{''.join(rows)}</table>
{zones_table}
{advice_table}
{svg}
<script type="application/json" id="uav-stca-series">{data}</script>
</body></html>
"""
