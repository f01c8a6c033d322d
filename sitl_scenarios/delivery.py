"""Did the alert reach the operator? Read from the ground station's own tlog.

A ground station's tlog (sitl_scenarios.relay) holds what its operator
received. `received_alerts` lists the daemon's STATUSTEXT in it: sent as the
drone's own sysid with the daemon's compid (identity "vehicle") or as the
daemon's own sysid (identity "daemon"). `delivery_problems` checks what the
issue asks of a site: the warning arrives as CONFLICT at CRITICAL before the
closest approach, and the CLEAR after it; nothing arrives where the scenario
expects no warning.
"""

from __future__ import annotations

from dataclasses import dataclass

from alerts.operator import ZONE_PREFIX
from daemon.mav.dialect import mavutil

SEVERITY_CRITICAL = 2
DAEMON_PREFIXES = ("CONFLICT", "CAUTION", "CLEAR", "STCA:", *ZONE_PREFIX.values())


@dataclass(frozen=True)
class Received:
    time_unix: float
    sysid: int
    compid: int
    severity: int
    text: str


def received_alerts(tlog_path: str, compid: int = 196) -> list[Received]:
    """The daemon's STATUSTEXT that reached this ground station (its tlog), in order."""
    return [r for r in _from_daemon(tlog_path, compid) if r.text.startswith(DAEMON_PREFIXES)]


def received_traffic(tlog_path: str, compid: int = 196) -> dict[str, int]:
    """How many COLLISION and ADSB_VEHICLE messages from the daemon reached it."""
    counts = {"COLLISION": 0, "ADSB_VEHICLE": 0}
    for r in _from_daemon(tlog_path, compid, tuple(counts)):
        counts[r.text] += 1
    return counts


def _from_daemon(tlog_path: str, compid: int, kinds=("STATUSTEXT",)) -> list[Received]:
    out = []
    mlog = mavutil.mavlogfile(str(tlog_path), robust_parsing=True)
    try:
        while (msg := mlog.recv_match(type=list(kinds))) is not None:
            if msg.get_srcComponent() != compid:
                continue
            if msg.get_type() == "STATUSTEXT":
                text, severity = msg.text, msg.severity
            else:
                text, severity = msg.get_type(), -1
            out.append(Received(msg._timestamp, msg.get_srcSystem(), compid, severity, text))
    finally:
        mlog.close()
    return out


def first_warning(received: list[Received], other: str, sysid: int) -> Received | None:
    for r in received:
        if (r.text.startswith(f"CONFLICT {other} ") and r.severity == SEVERITY_CRITICAL
                and r.sysid == sysid):
            return r
    return None


def delivery_problems(warning_expected: bool, received: dict[str, list[Received]],
                      others: dict[str, str], sysids: dict[str, int],
                      cpa_time_unix: float) -> tuple[list[str], dict]:
    """(problems, per-drone summary). received, others, sysids: per drone name, what
    its ground station received, the other drone of the pair, the sysid the alert
    must come from."""
    problems, summary = [], {}
    for name, got in received.items():
        other, sysid = others[name], sysids[name]
        warning = first_warning(got, other, sysid)
        clear = next((r for r in got if r.text.startswith(f"CLEAR {other}")
                      and warning is not None and r.time_unix > warning.time_unix), None)
        summary[name] = {
            "statustexts": len(got),
            "conflict_text": warning.text if warning else None,
            "conflict_lead_s": None if warning is None else cpa_time_unix - warning.time_unix,
            "clear_text": clear.text if clear else None,
            "from": sorted({(r.sysid, r.compid) for r in got}),
        }
        if not warning_expected:
            conflicts = [r for r in got if r.text.startswith("CONFLICT")]
            if conflicts:
                problems.append(f"{name}'s ground station received {len(conflicts)} CONFLICT "
                                f"text(s) where none is expected: {conflicts[0].text!r}")
            continue
        if warning is None:
            problems.append(f"{name}'s ground station received no CONFLICT {other} at CRITICAL "
                            f"from sysid {sysid} (got {[r.text for r in got][:3]})")
            continue
        if warning.time_unix >= cpa_time_unix:
            problems.append(f"{name}'s ground station received CONFLICT {other} only "
                            f"{warning.time_unix - cpa_time_unix:.1f} s after the closest approach")
        if clear is None:
            problems.append(f"{name}'s ground station received no CLEAR {other} after the warning")
    return problems, summary


def zone_text_prefix(zone: str, kind: str) -> str:
    """How the daemon's notice of this zone begins (alerts.operator.zone_alert_text)."""
    return "LOW " if kind == "low" else f"{ZONE_PREFIX[kind]} {zone}"


def zone_delivery_problems(expected, received: dict[str, list[Received]],
                           sysids: dict[str, int], rows: list[dict]) -> tuple[list[str], dict]:
    """(problems, per drone and zone what its ground station received) for the
    scenario's [[expected.zones]]: the warning's notice from the drone's sysid before the
    entry (rows: the zones' evaluate rows, with first_entry_unix_s), none where none is
    expected."""
    problems, summary = [], {}
    by_key = {(r["zone"], r["drones"][0]): r for r in rows}
    for x in expected:
        row = by_key[(x.zone, x.drone)]
        prefix = zone_text_prefix(x.zone, row["zone_kind"])
        got = [r for r in received[x.drone] if r.text.startswith(prefix)
               and r.sysid == sysids[x.drone]]
        entry = row["first_entry_unix_s"]
        summary[f"{x.drone} / {x.zone}"] = {
            "text": got[0].text if got else None,
            "lead_s": None if not got or entry is None else entry - got[0].time_unix}
        if x.warning and not got:
            problems.append(f"{x.drone}'s ground station received no {prefix!r} notice from "
                            f"sysid {sysids[x.drone]}")
        elif x.warning and entry is not None and got[0].time_unix >= entry:
            problems.append(f"{x.drone}'s ground station received {got[0].text!r} only "
                            f"{got[0].time_unix - entry:.1f} s after the entry")
        elif not x.warning and (critical := [r for r in got
                                             if r.severity <= SEVERITY_CRITICAL]):
            problems.append(f"{x.drone}'s ground station received {critical[0].text!r} where "
                            "no warning is expected")
    return problems, summary
