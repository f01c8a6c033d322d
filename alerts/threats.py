"""What an alert is about: one `Threat` key for every kind.

A threat is two drones that may come too close (kind "pair"), or one drone and a zone it
may enter, or leave when it must stay inside (kind "zone": an obstacle, a restricted area,
the hangar's keep-in walls and ceiling, the safe height). The alert engine keys its state
by threat, and each output (operator text, events, dashboard rows, evaluate rows) asks a
threat's `kind` in one place. A later kind (a manned aircraft, a crane) is one more entry
of KINDS, with the field that names what the drone meets (as `zone` names the zone): the
engine keys it as it keys these.
"""

from __future__ import annotations

from typing import NamedTuple

PAIR = "pair"
ZONE = "zone"
KINDS = (PAIR, ZONE)  # the order threats sort in: every pair's, then every zone's


class Threat(NamedTuple):
    """drones: the drones of the threat (a pair: both, in the configured order; a zone:
    the one drone); zone: the zone's name (None for a pair); zone_kind: the zone's kind
    ("obstacle", "keep-in", "low", ...), for the outputs. A tuple: the engine hashes its
    keys several times a scan, and a tuple's hash is the cheapest."""

    drones: tuple[str, ...]
    zone: str | None = None
    zone_kind: str | None = None

    @classmethod
    def pair(cls, a: str, b: str) -> Threat:
        return cls((a, b))

    @classmethod
    def of_zone(cls, drone: str, zone: str, zone_kind: str | None = None) -> Threat:
        return cls((drone,), zone, zone_kind)

    @property
    def kind(self) -> str:
        return PAIR if self.zone is None else ZONE

    @property
    def key(self) -> tuple[str, ...]:
        """As the service's and the summary's `active` name it: a pair's two drones, a
        zone's (drone, zone name)."""
        return self.drones if self.zone is None else (*self.drones, self.zone)

    def sort_key(self) -> tuple:
        """Every pair first, in name order, then every drone and zone."""
        return (KINDS.index(self.kind), self.drones, self.zone or "")
