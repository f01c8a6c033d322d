"""One scan's drones against the zones (the site's, each drone's fence, the safe height):
the drone-against-zone pipeline (daemon.model.pipeline.predict_zones), graded by the level
table, observed for the scan's one alert engine (each a Threat of kind "zone",
alerts.threats). The scan loop (daemon.scan) hands it the tracks of each scan; the zones
come placed (daemon.site.placement).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from alerts import levels
from alerts.engine import LEVELS, NONE, AlertEvent, Observation, ZoneDetails
from alerts.geometry import relative
from alerts.threats import Threat
from daemon.config import Config
from daemon.model import paths, pipeline, zones
from daemon.site.placement import ZonePlacement
from daemon.site.zones import LOW
from daemon.tracking.ground import Homes
from daemon.tracking.tracker import TrackState


@dataclass(frozen=True)
class ZoneView:
    """A drone against a zone as the dashboard shows it: the alert level up, the level
    this scan predicts, and the details."""

    drone: str
    zone: str
    zone_kind: str
    level: str
    predicted: str
    details: ZoneDetails
    threat: Threat  # its key (alerts.threats): the drone and the zone


class ZoneScan:
    """The zones' half of a scan: each drone against the zones, observed for the scan's
    alert engine."""

    def __init__(self, placement: ZonePlacement, homes: Homes):
        self.placement, self.homes = placement, homes

    def observe(self, now_s: float, ok: list[TrackState], grounded, config: Config,
                paths_of: Callable[[list[TrackState]], paths.Paths] | None, margins_of
                ) -> tuple[list[AlertEvent], dict[Threat, Observation]]:
        """Every tracked drone against the zones that apply now: (the zones' events of
        beginning or ending to apply, the observations). grounded: per drone of ok,
        whether it is parked (daemon.tracking.ground.on_ground, as the scan found it);
        paths_of(tracks): their predicted paths (None: constant velocity);
        margins_of(tracks): their uncertainty margins (daemon.model.em.Margins) or None."""
        if not len(self.placement.zone_set):
            return [], {}
        events = self.placement.applicability(now_s)
        return events, self._observe(ok, grounded, config, paths_of, margins_of)

    def unavailable(self, lost: set[str]) -> set[Threat]:
        """Every zone's threat of each drone whose track is lost."""
        return {Threat.of_zone(name, z.name, z.kind) for name in lost
                for z in self.placement.zones}

    def _observe(self, ok: list[TrackState], grounded, config: Config, paths_of, margins_of
                 ) -> dict[Threat, Observation]:
        """Each drone and zone whose entry (keep-in: exit) the pipeline foresees within
        a level's look-ahead, graded by the level table."""
        for track, parked in zip(ok, grounded):
            if parked:
                self.homes.seen_parked(track)
        flying = [t for t, parked in zip(ok, grounded) if not parked]  # parked: no zone alert
        if not flying:
            return {}
        drone_paths = paths_of(flying) if paths_of is not None else None
        outlooks = pipeline.predict_zones([t.pos_m for t in flying], [t.vel_mps for t in flying],
                                          drone_paths, self.placement.zone_set,
                                          config.model.reaction_s, margins_of(flying),
                                          names=[t.name for t in flying])
        out = {}
        for o in outlooks:
            track, zone = flying[o.drone], self.placement.zones[o.zone]
            if zone.kind == LOW and self.homes.landing(track, config.site.home_radius_m):
                continue
            if not self.placement.restricts_now(zone.name):
                continue  # outside its periods: it restricts nothing now
            out[Threat.of_zone(track.name, zone.name, zone.kind)] = Observation(
                levels.grade(o), o.inside, zone_details(track, zone, o))
        return out


def zone_views(observations: Mapping[Threat, Observation], active: Mapping[Threat, str]
               ) -> tuple[ZoneView, ...]:
    """The zones' threats of a scan as the dashboard shows them, alerts up first."""
    zoned = [(k, o) for k, o in observations.items() if k.zone is not None]
    return tuple(
        ZoneView(key.drones[0], key.zone or "", key.zone_kind or "", active.get(key, LEVELS[NONE]),
                 LEVELS[obs.level], obs.details, key)  # type: ignore[arg-type]
        for key, obs in sorted(zoned, key=lambda kv: (kv[0] not in active,
                                                      kv[0].drones, kv[0].zone)))


def zone_details(track: TrackState, zone, outlook: pipeline.Outlook) -> ZoneDetails:
    """A drone's details against a zone, from its caution-look-ahead prediction (and for a
    keep-in zone, the face its predicted path leaves by)."""
    assert track.pos_m is not None, "a tracked drone's"
    pos, caution = track.pos_m, outlook.at(levels.CAUTION)
    face = (zones.face_of(zone.shape, outlook.point_m)
            if zone.kind == "keep-in" and outlook.point_m is not None else None)

    def where():
        near = zones.nearest_point_m(zone.shape, pos)
        return (math.dist(pos, near) if zone.kind != "keep-in" else 0.0,
                relative(pos, track.heading_deg, track.vel_mps, near))

    return ZoneDetails(zone=zone.name, zone_kind=zone.kind,
                       time_to_entry_s=None if math.isnan(caution.t_in_s) else caution.t_in_s,
                       height_m=pos[2], face=face, where=where)
