"""The zones a scan predicts against, placed in the site's ENU frame: the site's own
(`[[zones]]`, `[site] zones_files`), then each drone's fence as its autopilot gave it.

Zones given in degrees, and fences read before the site origin is known (the first fix
where `[site]` gives none), wait for it and are placed the moment it is. Timed zones (a zone
file's periods) say when they begin and end applying. The scan loop feeds fences and the
origin's arrival in, and reads `zones`, `zone_set` and the statuses out.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from alerts.engine import AlertEvent
from daemon.model import pipeline, zones
from daemon.model.pipeline import ZoneThreat
from daemon.settings.schema import Config
from daemon.site.files import fence_items_to_zones
from daemon.site.geometry import needs_origin
from daemon.site.zones import area_zones, fence_zones, site_zones, zone_labels

log = logging.getLogger("uav_stca.scan")

Point = tuple[float, float, float]


class FenceRead(Protocol):
    """What placement reads of a drone's fence report (daemon.tracking.observations)."""

    reason: str | None
    tables: Any
    params: Any


class ZonePlacement:
    """origin(): the site origin (lat_deg, lon_deg, alt_msl_m) or None while unknown;
    home_of(name): the drone's home (ENU m) or None, where its fence is centred on it."""

    def __init__(self, config: Config, origin: Callable[[], Any],
                 home_of: Callable[[str], Point | None]):
        self.config = config
        self._origin, self._home_of = origin, home_of
        self._fence_zones: dict[str, tuple] = {}  # each drone's own fence, as zones
        self.fence_status: dict[str, str] = {}  # and what became of its last read
        self._fences_waiting: dict[str, FenceRead] = {}  # read before the site origin
        self.zone_labels: dict[str, str] = {}  # each zone's name as operators read it
        self.reconfigure(config)

    def reconfigure(self, config: Config):
        """The site's zones, placed about the site origin: zones in degrees without one
        wait for it (origin_known places them)."""
        self.config = config
        placed = self.with_origin() or config
        self.site_zones = site_zones(placed)
        self.areas = area_zones(placed)
        self._zones_waiting = placed.site.origin_lat_deg is None and any(
            needs_origin(z) for z in config.all_zones)
        self.area_looks: dict[tuple, pipeline.Looks] = {}  # made once per look-aheads
        self._place()

    def _place(self):
        """The zones the scan predicts against: the site's, then each drone's own fence."""
        self.zones = self.site_zones + tuple(z for name in sorted(self._fence_zones)
                                             for z in self._fence_zones[name])
        self.zone_kinds = {z.name: z.kind for z in self.zones}
        self.zone_labels.clear()
        self.zone_labels.update(zone_labels(self.zones))  # kept current for the notifier
        self.timed = [k for k, z in enumerate(self.zones) if z.periods is not None]
        self._applying: dict[str, bool] = {}  # the timed zones' state at the last scan
        self.zone_set = pipeline.ZoneSet(
            ZoneThreat(z.shape, z.keep_in, z.margin_m, z.lookahead_s, z.caution_lookahead_s,
                       z.drone) for z in self.zones)

    def on_fence(self, name: str, report: FenceRead):
        """A drone's own fence, read from its autopilot: its zones replace the last read's;
        a fence that could not be read (or placed) keeps none, and says why."""
        zones_of: tuple = ()
        problems = [report.reason] if report.reason else []
        if report.reason is None:
            config = self.with_origin()
            if config is None:  # placed the moment the origin is known (origin_known)
                self._fences_waiting[name] = report
                self.fence_status[name] = "waiting for the site origin"
                log.info("%s's fence: read; placed once the site origin is known", name)
                return
            tables = fence_items_to_zones(list(report.tables), name, f"{name}'s fence") \
                if report.tables else []
            zones_of, more = fence_zones(name, tables, dict(report.params), config,
                                         self._home_of(name))
            problems += more
        self._fence_zones[name] = zones_of
        self.fence_status[name] = (f"{len(zones_of)} zones" + (f"; {problems[0]}" if problems
                                                               else "")
                                   if zones_of or not problems else f"not used: {problems[0]}")
        log.log(logging.WARNING if problems else logging.INFO, "%s's fence: %s", name,
                self.fence_status[name])
        self._place()

    @property
    def waiting(self) -> bool:
        """Whether zones wait for the site origin (an autopilot's fence, zone files in
        degrees)."""
        return bool(self._fences_waiting) or self._zones_waiting

    def origin_known(self):
        """The site origin has just become known: place what waited for it."""
        if self._zones_waiting:
            self.reconfigure(self.config)
            log.info("zones placed about the site origin: %d", len(self.site_zones))
        waiting, self._fences_waiting = self._fences_waiting, {}
        for name, report in sorted(waiting.items()):
            self.on_fence(name, report)

    def with_origin(self) -> Config | None:
        """The configuration with a site origin: its own, or the tracker's first fix."""
        if self.config.site.origin_lat_deg is not None:
            return self.config
        origin = self._origin()
        if origin is None:
            return None
        site = dataclasses.replace(self.config.site, origin_lat_deg=origin.lat_deg,
                                   origin_lon_deg=origin.lon_deg, origin_alt_m=origin.alt_msl_m)
        return dataclasses.replace(self.config, site=site)

    def applicability(self, now_s: float) -> list[AlertEvent]:
        """Which timed zones apply now (a zone file's periods); an event where one begins
        or ends applying (and once, at the first scan, for each that does not apply)."""
        events = []
        for k in self.timed:
            zone = self.zones[k]
            now = zone.applies_at(now_s)
            before = self._applying.get(zone.name)
            if before != now and (before is not None or not now):
                events.append(AlertEvent("zone_active" if now else "zone_inactive", now_s, (),
                                         zone=zone.name, zone_kind=zone.kind))
                log.info("zone %r %s", zone.name, "applies from now" if now
                         else "does not apply now (outside its periods)")
            self._applying[zone.name] = now
        return events

    def graded_pairs(self, pos_m, reaction_s: float) -> dict[pipeline.Looks, set]:
        """The pairs (i < j) of drones at pos_m (ENU m) with a drone inside an `area` zone,
        by the look-aheads they take: the longest of every area either drone is in (the
        paper's graded look-ahead)."""
        if not self.areas:
            return {}
        looks_of = {}
        for k, p in enumerate(pos_m):
            inside = [a for a in self.areas if zones.contains(a.shape, np.array(p))]
            if inside:
                looks_of[k] = (max(a.lookahead_s for a in inside),
                               max(a.caution_lookahead_s for a in inside))
        out: dict[pipeline.Looks, set] = {}
        for i in range(len(pos_m)):
            for j in range(i + 1, len(pos_m)):
                mine = [looks_of[k] for k in (i, j) if k in looks_of]
                if mine:
                    w, c = max(m[0] for m in mine), max(m[1] for m in mine)
                    key = (max(c, w), w, min(reaction_s, w))
                    looks = self.area_looks.setdefault(key, pipeline.Looks(*key))
                    out.setdefault(looks, set()).add((i, j))
        return out

    def restricts_now(self, zone_name: str) -> bool:
        """Whether the zone applies at the last scan (a timed zone outside its periods
        restricts nothing)."""
        return not self.timed or self._applying.get(zone_name, True)
