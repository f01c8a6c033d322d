"""A mission seen on the wire: the MISSION items a ground station uploads to an autopilot
or downloads from it, as a listener on the link sees them, without sending anything.

This is how replay knows the plan of a drone whose ground station's link was recorded
(the tlog holds both directions), and how a daemon on a shared link could learn it. A
transfer counts only when it is whole: an upload (MISSION_COUNT from a ground station,
its items, then the autopilot's MISSION_ACK ACCEPTED) gives the receiver's mission; a
download (MISSION_REQUEST_LIST, the autopilot's MISSION_COUNT and every item from it)
gives the sender's. The WPNAV_* parameters (PX4: MPC_*) the autopilot reports in
PARAM_VALUE go with its mission, and a changed value reports the mission again.

Items are checked as the daemon's own read checks them (daemon.mav.plan.plan_item).
Bounded whatever the link carries: at most MAX_TRANSFERS transfers at once, each at most
plan.MAX_ITEMS items; a transfer that goes wrong (a refusal, an item that is not one, a
count too large) is dropped; bad input (an item that is not one, a count beyond
plan.MAX_ITEMS) is counted as `bad_mission_item`.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from daemon.mav import tlog
from daemon.mav.dialect import mavlink
from daemon.mav.mission_protocol import param_name, param_value
from daemon.mav.plan import MAX_ITEMS, MISSION, PARAMS, PX4_PARAMS, plan_item
from daemon.tracking.observations import PlanReport

MAX_TRANSFERS = 8  # transfers followed at once (a link has a ground station or two)
WATCHED = ("MISSION_REQUEST_LIST", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK",
           "PARAM_VALUE")

Party = tuple[int, int]  # (sysid, compid)


@dataclass
class _Transfer:
    count: int
    download: bool  # the sender answered a MISSION_REQUEST_LIST: the mission is its own
    items: dict[int, tuple] = field(default_factory=dict)


class MissionWatch:
    """Follows the mission transfers of one link; `feed` returns (owner, PlanReport) when
    one is whole (owner: the (sysid, compid) of the autopilot that holds the mission)."""

    def __init__(self, counts: Counter | None = None):
        self.counts = counts if counts is not None else Counter()
        self._transfers: dict[tuple[Party, Party], _Transfer] = {}  # (sender, receiver)
        self._listed: set[tuple[Party, Party]] = set()  # (asked, asker) REQUEST_LISTs
        self._params: dict[Party, dict[str, float]] = {}
        self._missions: dict[Party, tuple] = {}  # the last whole mission of each owner

    def feed(self, kind: str, msg, sender: Party) -> tuple[Party, PlanReport] | None:
        """One message of WATCHED from `sender`; the mission it completes, if any."""
        if kind == "PARAM_VALUE":
            return self._on_param(msg, sender)
        if getattr(msg, "mission_type", MISSION) != MISSION:
            return None
        receiver = (int(msg.target_system), int(msg.target_component))
        if kind == "MISSION_REQUEST_LIST":
            self._listed.add((receiver, sender))
            return None
        if kind == "MISSION_COUNT":
            return self._on_count(msg, sender, receiver)
        if kind == "MISSION_ITEM_INT":
            return self._on_item(msg, sender, receiver)
        if kind == "MISSION_ACK":
            return self._on_ack(msg, sender, receiver)
        return None

    def _on_count(self, msg, sender: Party, receiver: Party):
        key = (sender, receiver)
        self._transfers.pop(key, None)
        if not 0 <= msg.count <= MAX_ITEMS:
            return self._bad(None)
        if len(self._transfers) >= MAX_TRANSFERS:
            del self._transfers[next(iter(self._transfers))]  # the oldest gives way
        download = (sender, receiver) in self._listed
        self._listed.discard((sender, receiver))
        self._transfers[key] = _Transfer(int(msg.count), download)
        if download and msg.count == 0:
            return self._whole(key, sender)
        return None

    def _on_item(self, msg, sender: Party, receiver: Party):
        key = (sender, receiver)
        transfer = self._transfers.get(key)
        if transfer is None or not 0 <= msg.seq < transfer.count:
            return None
        item = plan_item(msg)
        if isinstance(item, str):
            return self._bad(key)
        transfer.items[int(msg.seq)] = item
        if transfer.download and len(transfer.items) == transfer.count:
            return self._whole(key, sender)
        return None

    def _on_ack(self, msg, sender: Party, receiver: Party):
        """An upload's end: the autopilot (sender) acks the ground station (receiver)."""
        key = (receiver, sender)
        transfer = self._transfers.get(key)
        if transfer is None or transfer.download:
            return None
        if msg.type != mavlink.MAV_MISSION_ACCEPTED or len(transfer.items) != transfer.count:
            del self._transfers[key]  # refused, or acked before every item was seen
            return None
        return self._whole(key, sender)

    def _whole(self, key, owner: Party):
        transfer = self._transfers.pop(key)
        items = tuple(transfer.items[seq] for seq in range(transfer.count))
        self._missions[owner] = items
        return owner, self._report(owner)

    def _on_param(self, msg, sender: Party):
        name = param_name(msg.param_id)
        value = param_value(msg, bytewise=name in PX4_PARAMS)
        if (name not in PARAMS and name not in PX4_PARAMS) or not np.isfinite(value):
            return None
        params = self._params.setdefault(sender, {})
        changed = params.get(name) != value
        params[name] = value
        if changed and sender in self._missions:
            return sender, self._report(sender)
        return None

    def _report(self, owner: Party) -> PlanReport:
        params = self._params.get(owner, {})
        return PlanReport(self._missions[owner], tuple(sorted(params.items())), None)

    def _bad(self, key):
        if key is not None:
            self._transfers.pop(key, None)
        self.counts["bad_mission_item"] += 1
        return None


IDS = {getattr(mavlink, f"MAVLINK_MSG_ID_{kind}"): kind for kind in WATCHED}


def plans_in_tlog(ix: tlog.Index, counts: Counter) -> list[tuple[int, Party, PlanReport]]:
    """The whole missions a tlog's link carried: (record number where each became
    whole, owner, PlanReport), in file order. Frames with a bad CRC are counted."""
    rows, kinds, records = [], [], []
    for msgid, kind in IDS.items():
        fields, good = tlog.decode(ix, np.flatnonzero(ix.msgid == msgid), msgid, counts)
        names = fields.dtype.names or ()
        rows += good.tolist()
        kinds += [kind] * len(good)
        records += [SimpleNamespace(**dict(zip(names, row))) for row in fields.tolist()]
    watch = MissionWatch(counts)
    found = []
    for k in np.argsort(np.asarray(rows, dtype=np.int64), kind="stable").tolist():
        row = rows[k]
        seen = watch.feed(kinds[k], records[k], (int(ix.sysid[row]), int(ix.compid[row])))
        if seen is not None:
            found.append((row, *seen))
    return found
