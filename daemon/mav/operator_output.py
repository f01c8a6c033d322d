"""The operators' output, a sink of the scans (daemon.service.sinks): each scan's notices
(alerts.operator words them) sent on each involved drone's own link as STATUSTEXT (chunked,
with a fresh chunk id per notice), and, where [output] asks, COLLISION and ADSB_VEHICLE of
the other drone (daemon.mav.outbound builds the messages). The daemon's own HEARTBEAT is
the link's (daemon.mav.links)."""

from __future__ import annotations

import logging

from alerts.operator import OperatorNotifier
from daemon.mav.outbound import adsb_vehicle_message, collision_message, statustext_messages

log = logging.getLogger("uav_stca.service")


class OperatorOutput:
    """send(message, drone) puts a message on that drone's link; reachable(drone) says
    whether it has one now (a notice for a drone without is dropped); origin() is the
    site's origin (None until known), for ADSB_VEHICLE's position."""

    wants_paths = False

    def __init__(self, output, names, min_height_m, zone_labels, send, origin,
                 reachable=lambda drone: True):
        self.output = output
        self.notifier = OperatorNotifier(output, names, min_height_m, zone_labels)
        self.index = {name: i for i, name in enumerate(names)}
        self.send, self.origin, self.reachable = send, origin, reachable
        self.chunk_id = 0

    def on_event(self, event):
        pass

    def close(self):
        pass

    def on_scan(self, result, links=()):
        active = {p.drones: (p.level, p.details) for p in result.pairs if p.level != "none"}
        active.update({(z.drone, z.zone): (z.level, z.details) for z in result.zones
                       if z.level != "none"})
        tracks = {t.name: t for t in result.tracks}
        for notice in self.notifier.notices(result.time_s, result.events, active):
            if self.reachable(notice.drone):
                self._send(notice, tracks)

    def _send(self, notice, tracks):
        out = self.output
        if out.statustext:
            self.chunk_id = self.chunk_id % 65535 + 1
            for msg in statustext_messages(notice, self.chunk_id):
                self.send(msg, notice.drone)
            log.info("to %s's operator: %s", notice.drone, notice.text,
                     extra={"stca_sent": True})
        if notice.kind.startswith("track_") or notice.other not in self.index:
            return  # COLLISION and ADSB_VEHICLE tell of another drone, not of a zone
        other_id = self.index[notice.other]
        if out.collision:
            self.send(collision_message(notice, other_id + 1), notice.drone)
        other, origin = tracks.get(notice.other), self.origin()
        if (out.adsb_vehicle and notice.kind != "clear" and other is not None
                and other.pos_m is not None and origin is not None):
            self.send(adsb_vehicle_message(other, other_id, origin), notice.drone)
