"""The operators' output, a sink of the scans (daemon.service.sinks): each scan's notices
(alerts.operator words them) sent on each involved drone's own link as STATUSTEXT (chunked,
with a fresh chunk id per notice), and, where [output] asks, COLLISION and ADSB_VEHICLE of
the other drone (daemon.mav.outbound builds the messages). The daemon's own HEARTBEAT is
the link's (daemon.mav.links)."""

from __future__ import annotations

import logging

from alerts.operator import OperatorNotifier, alerts_up
from daemon.mav.outbound import adsb_vehicle_message, collision_message, statustext_messages

log = logging.getLogger("uav_stca.service")


class OperatorOutput:
    """links: each drone's Link (daemon.mav.links) by name, as the service holds them now
    (a notice for a drone without one is dropped)."""

    wants_paths = False

    def __init__(self, output, names, min_height_m, zone_labels, links):
        self.output = output
        self.notifier = OperatorNotifier(output, names, min_height_m, zone_labels)
        self.index = {name: i for i, name in enumerate(names)}
        self.links = links
        self.chunk_id = 0

    def on_event(self, event):
        pass

    def close(self):
        pass

    def on_scan(self, result, links=()):
        tracks = {t.name: t for t in result.tracks}
        active = alerts_up(result.pairs + result.zones)
        for notice in self.notifier.notices(result.time_s, result.events, active):
            link = self.links.get(notice.drone)
            if link is not None:
                self._send(notice, link, tracks, result.origin)

    def _send(self, notice, link, tracks, origin):
        out, drone = self.output, notice.drone
        if out.statustext:
            self.chunk_id = self.chunk_id % 65535 + 1
            for msg in statustext_messages(notice, self.chunk_id):
                link.send(msg, drone)
            log.info("to %s's operator: %s", notice.drone, notice.text,
                     extra={"stca_sent": True})
        if (notice.kind.startswith("track_") or notice.kind == "advise"
                or notice.other not in self.index):
            return  # COLLISION and ADSB_VEHICLE tell of another drone, not of a zone or advice
        other_id = self.index[notice.other]
        if out.collision:
            link.send(collision_message(notice, other_id + 1), drone)
        other = tracks.get(notice.other)
        if (out.adsb_vehicle and notice.kind != "clear" and other is not None
                and other.pos_m is not None and origin is not None):
            link.send(adsb_vehicle_message(other, other_id, origin), drone)
