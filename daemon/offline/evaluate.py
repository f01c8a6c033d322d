"""`uav-stca evaluate`: judge the alerts of recorded flights against what was flown.

An encounter is a folder holding one tlog per drone link (the drone named after
the file). Each is replayed through the real pipeline (daemon.offline.replay) and its
truth measured from the recording itself (daemon.offline.truth). Per pair, a verdict:

- hit: the volume was entered, and a warning was up at least min_lead_s before;
- late: entered, but the warning came less than min_lead_s before, or only after;
- missed: entered, and no warning was up or raised while inside;
- nuisance: a warning, but the flown closest approach stayed outside K times the
  volume (normalised distance > K);
- near: a warning, and the flown closest approach was inside K times the volume
  but never inside the volume itself: worth hearing about;
- quiet: no warning and no entry;
- untracked: a drone of the pair was never tracked, or for less than half the time it
  flew (its tlog's telemetry or SIM_STATE): nothing said of it can be trusted, and CI
  fails, whatever the rest (the flown_* fields are still measured).

A pair that enters several times gets the worst verdict of its entries. With site zones
(`--config SITE.toml`), each drone and zone is judged alike against the flown path: entry
into the zone widened by its margin (a keep-in zone: leaving it), warnings of that zone for
that drone; nuisance when the flown path stayed more than ZONE_NEAR_M clear of the zone;
and a folder may then hold a single drone's tlog. A folder may carry its own site:
`site.toml` beside the tlogs (a site configuration; its [site] and [[zones]] are used for
that encounter in place of the --config's, the rest comes from --config), and may then
hold a single drone's tlog too. One tlog of several vehicles is one drone per vehicle
(daemon.offline.drones: STEM-SYSID; a `[[drones]]` entry of the configuration or of
site.toml named after a tlog's stem selects its sysid). Tlogs that have no time in common
are bad input, unless expected.toml aligns them. An
optional expected.toml in the folder states the truth instead (a flight judged
by its crew, a recording whose telemetry is known to be off):

    conflict = true        # the volume was entered (true) or not (false)
    min_lead_s = 3.0       # this encounter's minimum lead
    followed = true        # flown by operators who followed the advice: a warned pair that
                           # stayed outside its volume is `resolved` (not near, nuisance)
    align = "first-fix"    # tlogs recorded apart: each later one shifted to the first's fix
    [[pairs]]              # per pair, the same keys, overriding the ones above
    drones = ["drone1", "drone2"]
    conflict = false
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import ClassVar
from xml.etree import ElementTree

import numpy as np

from alerts.threats import PAIR, ZONE
from daemon.config import Config, ConfigError, load_config
from daemon.mav import source as source_mod
from daemon.offline import drones as drones_mod
from daemon.offline import followed
from daemon.offline import truth as truth_mod
from daemon.offline.replay import (
    DroneLog,
    TlogError,
    check_tlog,
    decoders_for,
    index_tlog,
    load_recordings,
    replay_recordings,
)
from daemon.scan import volume_from_config
from daemon.scan_guidance import guidance_settings
from daemon.service.events import event_to_dict
from daemon.site.zones import site_zones

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

VERDICTS = ("hit", "late", "missed", "nuisance", "near", "quiet", "untracked", "misguided",
            "resolved")
FAILING = ("missed", "late", "nuisance", "untracked", "misguided")
TRACKED_AT_LEAST = 0.5  # of the time a drone flew, or its rows are "untracked"
WORST_FIRST = ("missed", "late", "hit")  # over several entries of one pair
DEFAULT_MIN_LEAD_S = 3.0
DEFAULT_NUISANCE_FACTOR = 2.0
EXPECTED_KEYS: dict[str, type | tuple[type, ...]] = {"conflict": bool, "min_lead_s": (int, float),
                                                     "align": str, "followed": bool}
SITE_FILE = "site.toml"  # an encounter's own site and zones, beside its tlogs
ZONE_NEAR_M = 3.0  # a zone warning for a path that came this close (m) is near, not nuisance


class EvaluateError(ValueError):
    """Input that cannot be evaluated; the message is one line for the user."""


@dataclass(frozen=True)
class Encounter:
    folder: Path
    tlogs: tuple[Path, ...]
    expected: dict  # parsed expected.toml, {} without one
    site: Config | None = None  # the folder's own site.toml (its site and zones), or None

    @property
    def name(self) -> str:
        return str(self.folder)

    def drones(self) -> list[DroneLog]:
        return [DroneLog(p.stem, str(p)) for p in self.tlogs]

    @property
    def align(self) -> str | None:
        return self.expected.get("align")


@dataclass(frozen=True)
class PairResult:
    """One pair of one encounter: the JSON line of `evaluate --json`."""

    kind: ClassVar[str] = PAIR  # the threat's (alerts.threats)
    encounter: str
    drones: tuple[str, str]
    verdict: str
    truth: str  # "sim_state" or "telemetry"
    stated: bool  # expected.toml stated the truth
    flown_cpa_horizontal_m: float | None
    flown_cpa_vertical_m: float | None
    flown_cpa_normalized: float | None
    flown_cpa_unix_s: float | None
    first_entry_unix_s: float | None
    entries: int
    warnings: int
    first_warning_unix_s: float | None
    warning_lead_s: float | None
    min_lead_s: float
    # Warnings lowered and raised again before the flown closest approach: a warning that
    # drops while the drones still converge (a defect, whatever the verdict).
    rewarned: int = 0
    # The first warning's advice (daemon.guidance), each drone's action, and the flown
    # paths with it followed (daemon.offline.followed): whether they keep outside the
    # volume, and their least normalised separation; None without advice.
    advisory: tuple | None = None
    resolved_if_followed: bool | None = None
    followed_min_clearance_normalized: float | None = None
    # Whether any single candidate manoeuvre of one drone (the other flying on as flown)
    # keeps the pair outside its volume: guidance's target is judged on these.
    resolvable: bool | None = None

    def to_dict(self) -> dict:
        return _row(self)


@dataclass(frozen=True)
class ZoneResult:
    """One drone against one zone of one encounter: the JSON line of `evaluate --json`."""

    kind: ClassVar[str] = ZONE
    encounter: str
    zone: str
    zone_kind: str
    drones: tuple[str]
    verdict: str
    truth: str
    flown_min_clearance_m: float | None
    first_entry_unix_s: float | None
    entries: int
    warnings: int
    first_warning_unix_s: float | None
    warning_lead_s: float | None
    min_lead_s: float
    stated: bool = False
    # As a pair's row shows them (none: a zone has no closest approach of two drones).
    flown_cpa_horizontal_m = None
    flown_cpa_vertical_m = None
    flown_cpa_normalized = None
    # The first warning's advice (the drone's action), and the drone's flown path with it
    # followed: whether it keeps out of the zone, its least clearance to it (m; negative:
    # inside), and whether any single candidate manoeuvre would; None without advice.
    advisory: tuple | None = None
    resolved_if_followed: bool | None = None
    followed_min_clearance_m: float | None = None
    resolvable: bool | None = None

    def to_dict(self) -> dict:
        return _row(self, leave_out=("stated",))


Result = PairResult | ZoneResult  # one row of evaluate, of either kind of threat


def _row(result, leave_out=()) -> dict:
    """A result as its JSON line: drones a list, floats to the millimetre (no -0.0)."""
    out = {k: v for k, v in asdict(result).items() if k not in leave_out}
    out["drones"] = list(result.drones)
    for key, value in out.items():
        if isinstance(value, float):
            out[key] = round(value, 3) + 0.0
    return out


# --- finding encounters -------------------------------------------------------


def find_encounters(dirs: list[str], single: bool = False) -> list[Encounter]:
    """Every folder under dirs that holds tlogs, sorted; EvaluateError on bad input.
    single: a folder may hold one drone's tlog (judged against the site's zones)."""
    found = []
    for d in dirs:
        root = Path(d)
        if not root.is_dir():
            raise EvaluateError(f"{d}: not a folder")
        for folder, _, files in sorted(os.walk(root)):
            tlogs = sorted(Path(folder) / f for f in files if f.endswith(".tlog"))
            if tlogs:
                found.append(_encounter(Path(folder), tuple(tlogs), single))
    if not found:
        raise EvaluateError(f"no tlogs under {', '.join(dirs)}")
    return found


def _encounter(folder: Path, tlogs: tuple[Path, ...], single: bool = False) -> Encounter:
    site = _site(folder / SITE_FILE)
    for path in tlogs:
        try:
            check_tlog(str(path))
        except TlogError as exc:
            raise EvaluateError(str(exc)) from exc
    if len(tlogs) < 2 and not (single or (site is not None and site_zones(site))
                               or _vehicles(tlogs[0]) >= 2):
        raise EvaluateError(f"{folder}: one tlog ({tlogs[0].name}) of one vehicle; an "
                            "encounter needs one tlog per drone, at least two (or one tlog of "
                            f"several vehicles, or site zones: --config, or a {SITE_FILE} in "
                            "the folder)")
    return Encounter(folder, tlogs, _expected(folder / "expected.toml"), site)


def _vehicles(path: Path) -> int:
    """How many vehicles flew in a tlog (daemon.offline.drones splits it into as many)."""
    counts: Counter = Counter()
    vehicles = source_mod.tlog_vehicles(index_tlog(str(path), counts), counts)
    return len(drones_mod.flying(vehicles))


def _site(path: Path) -> Config | None:
    """The encounter folder's own site (site.toml), or None without one."""
    if not path.exists():
        return None
    try:
        return load_config(path)
    except ConfigError as exc:
        raise EvaluateError(f"{path}: {exc}") from exc


def with_site(config: Config, encounter: Encounter) -> Config:
    """The configuration an encounter is judged with: its own site and zones (site.toml)
    in place of config's, where it has them."""
    if encounter.site is None:
        return config
    s = encounter.site
    return dataclasses.replace(config, site=s.site, zones=s.zones, file_zones=s.file_zones,
                               source_dir=s.source_dir)


def _expected(path: Path) -> dict:
    if not path.exists():
        return {}
    try:
        doc = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise EvaluateError(f"{path}: cannot read ({exc})") from exc
    for where, table in [("", doc)] + [(f"[[pairs]] {i + 1}: ", p)
                                       for i, p in enumerate(doc.get("pairs", []))]:
        for key, value in table.items():
            if key == "pairs" and not where:
                continue
            if key == "drones" and where:
                if not (isinstance(value, list) and len(value) == 2):
                    raise EvaluateError(f"{path}: {where}drones = {value!r}: must be a list "
                                        "of two drone names")
                continue
            kind = EXPECTED_KEYS.get(key)
            if kind is None:
                raise EvaluateError(f"{path}: {where}{key}: unknown key (known: "
                                    f"{', '.join(EXPECTED_KEYS)}{', pairs' if not where else ''})")
            if not isinstance(value, kind) or isinstance(value, bool) != (kind is bool):
                want = ("true or false" if kind is bool else "a string" if kind is str
                        else "a number")
                raise EvaluateError(f"{path}: {where}{key} = {value!r}: must be {want}")
            if key == "min_lead_s" and isinstance(value, (int, float)) and not 0 <= value <= 600:
                raise EvaluateError(f"{path}: {where}min_lead_s = {value!r}: must be in [0, 600]")
            if key == "align" and (where or value not in drones_mod.ALIGNS):
                raise EvaluateError(f"{path}: {where}align = {value!r}: must be "
                                    f"{' or '.join(map(repr, drones_mod.ALIGNS))}, for the "
                                    "whole encounter")
    return doc


def stated_for(expected: dict, pair: tuple[str, str]) -> dict:
    """The expected.toml keys that apply to a pair (its [[pairs]] entry over the top)."""
    out = {k: v for k, v in expected.items() if k not in ("pairs", "align")}
    for entry in expected.get("pairs", []):
        if set(entry.get("drones", ())) == set(pair):
            out.update({k: v for k, v in entry.items() if k != "drones"})
    return out


# --- judging ----------------------------------------------------------------------


def warning_spans(events: list[dict], pair: tuple[str, ...]) -> list[tuple[float, float]]:
    """(start, end) of each time the pair's alert was at the warning level (end: inf
    while still up at the end of the recording)."""
    spans, start = [], None
    for e in events:
        if tuple(e.get("drones", ())) != pair:
            continue
        at_warning = e["event"] == "alert" and e["level"] == "warning"
        if at_warning and start is None:
            start = e["time_unix_s"]
        elif not at_warning and start is not None and e["event"] in ("alert", "clear"):
            spans.append((start, e["time_unix_s"]))
            start = None
    if start is not None:
        spans.append((start, math.inf))
    return spans


def rewarned(spans, cpa_time_s: float | None) -> int:
    """How many of the warning spans began after an earlier one had ended and before the
    closest approach (all of them after the first, without one)."""
    return sum(1 for start, _ in spans[1:] if cpa_time_s is None or start < cpa_time_s)


def judge_entry(entry: tuple[float, float], spans, min_lead_s: float
                ) -> tuple[str, float | None]:
    """(verdict, lead before entry) for one stay inside the volume."""
    t_in, t_out = entry
    up = [s for s, e in spans if s <= t_in < e]
    if up:
        lead = t_in - max(up)
        return ("hit" if lead >= min_lead_s else "late"), lead
    during = [s for s, _ in spans if t_in < s <= t_out]
    if during:
        return "late", t_in - min(during)
    return "missed", None


def judge(pair_truth: truth_mod.PairTruth, spans, min_lead_s: float, nuisance_factor: float,
          stated: dict) -> tuple[str, tuple, float | None]:
    """(verdict, entries judged, lead of the first entry) for one pair."""
    entries = pair_truth.entries
    if "conflict" in stated:
        if stated["conflict"] and not entries:  # stated, not measured: at the closest approach
            t = pair_truth.cpa_time_s
            entries = ((t, t),) if t is not None else ()
        elif not stated["conflict"]:
            entries = ()
    if entries:
        judged = [judge_entry(e, spans, min_lead_s) for e in entries]
        verdict = min((v for v, _ in judged), key=WORST_FIRST.index)
        return verdict, entries, judged[0][1]
    if not spans:
        return "quiet", entries, None
    d = pair_truth.cpa_normalized
    return ("nuisance" if d is None or d > nuisance_factor else "near"), entries, None


def evaluate_encounter(encounter: Encounter, config: Config,
                       min_lead_s: float = DEFAULT_MIN_LEAD_S,
                       nuisance_factor: float = DEFAULT_NUISANCE_FACTOR,
                       events: list[dict] | None = None) -> list[Result]:
    """Replay one encounter and judge each of its pairs (and each drone against each
    zone). events: judge these instead of the replay's (a live daemon's event dicts, on
    the tlogs' clock: a flown scenario checked as it was flown)."""
    config = with_site(config, encounter)
    counts: Counter = Counter()
    configured = tuple(config.drones) + (tuple(encounter.site.drones) if encounter.site else ())
    try:
        recordings = load_recordings(encounter.drones(), counts, decoders_for(config),
                                     configured, encounter.align)
    except TlogError as exc:
        raise EvaluateError(f"{encounter.folder}: {exc}") from exc
    _no_time_in_common(encounter, recordings)
    replayed: list[dict] = []
    summary, sources = replay_recordings(recordings, config, counts,
                                         on_event=lambda e: replayed.append(event_to_dict(e)))
    tracked_s = {d["name"]: d["tracked_s"] for d in summary["drones"]}
    events = replayed if events is None else events
    site = config.site
    origin = (None if site.origin_lat_deg is None else
              (site.origin_lat_deg, site.origin_lon_deg, site.origin_alt_m))
    kind, tracks = truth_mod.tracks_of(recordings, sources, origin)
    volume = volume_from_config(config)
    names = [r.drone.name for r in recordings]
    untracked = {n for n in names if _untracked(tracked_s.get(n, 0.0), tracks[n])}
    out: list[Result] = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            pair = (a, b)
            stated = stated_for(encounter.expected, pair)
            flown = truth_mod.pair_truth(tracks[a], tracks[b], volume,
                                         config.alerts.ground_height_m)
            spans = warning_spans(events, pair)
            lead_needed = float(stated.get("min_lead_s", min_lead_s))
            verdict, entries, lead = judge(flown, spans, lead_needed, nuisance_factor, stated)
            advisory, resolved, clearance, misguided, can = _followed(events, pair, tracks,
                                                                     volume, config)
            if untracked & set(pair):
                verdict = "untracked"
            elif misguided:
                verdict = "misguided"
            elif stated.get("followed") and verdict in ("near", "nuisance"):
                verdict = "resolved"  # warned, the advice followed: kept outside the volume
            out.append(PairResult(
                encounter.name, pair, verdict, kind, bool(stated), flown.cpa_horizontal_m,
                flown.cpa_vertical_m, flown.cpa_normalized, flown.cpa_time_s,
                entries[0][0] if entries else None, len(entries), len(spans),
                spans[0][0] if spans else None, lead, lead_needed,
                rewarned(spans, flown.cpa_time_s), advisory, resolved, clearance, can))
    zone_lead_s = float(encounter.expected.get("min_lead_s", min_lead_s))  # as stated
    out += _zone_results(encounter, config, names, tracks, kind, events, zone_lead_s,
                         untracked)
    return out


def _followed(events, threat: tuple[str, ...], tracks, volume, config: Config, zone=None):
    """(advisory, resolved_if_followed, its clearance, misguided, resolvable) of a threat,
    its first warning's advice followed (daemon.offline.followed): of a pair (zone None;
    the clearance its least normalised separation) or of one drone against a zone (the
    clearance its least to the zone, m, negative inside). Misguided: the advice followed
    leads into a threat the flown paths kept out of (another drone's volume, another
    zone). Resolvable: some single manoeuvre would have kept the threat out."""
    event = followed.first_advice(events, threat)
    if event is None:
        return None, None, None, False, None
    ground, radius = config.alerts.ground_height_m, config.site.home_radius_m

    def truth(*flown):
        return (truth_mod.pair_truth(*flown, volume, ground) if zone is None
                else truth_mod.zone_truth(*flown, zone, ground, radius))

    advisory = tuple((a["drone"], a["action"]) for a in event["advisories"])
    moved = followed.followed_tracks(tracks, event)
    after = truth(*(moved[n] for n in threat))
    resolved = not after.entries
    clearance = after.cpa_normalized if zone is None else after.min_clearance_m
    misguided = _misguided(event, tracks, moved, set(threat),
                           None if zone is None else zone.name, volume, config)
    can = resolved or followed.resolvable(tracks, event, threat,
                                          lambda *flown: not truth(*flown).entries,
                                          guidance_settings(config.guidance))
    return advisory, resolved, clearance, misguided, can


def _misguided(event, tracks, moved, threat_drones: set, threat_zone: str | None, volume,
               config: Config) -> bool:
    """Whether an advised drone's path, the advice followed (moved), leads into a threat
    its flown path kept out of: another drone's volume (one not of threat_drones), a zone
    (not threat_zone)."""
    ground = config.alerts.ground_height_m
    out = False
    for name in {a["drone"] for a in event["advisories"]} & set(tracks):
        if moved[name] is tracks[name]:
            continue
        for other in tracks:
            if other in threat_drones or other == name:
                continue
            was = truth_mod.pair_truth(tracks[name], tracks[other], volume, ground)
            now = truth_mod.pair_truth(moved[name], moved[other], volume, ground)
            out |= bool(now.entries) and not was.entries
        for zone in site_zones(config):
            if zone.name == threat_zone:
                continue
            radius = config.site.home_radius_m
            was_in = truth_mod.zone_truth(tracks[name], zone, ground, radius).entries
            now_in = truth_mod.zone_truth(moved[name], zone, ground, radius).entries
            out |= bool(now_in) and not was_in
    return out


def _untracked(tracked_s: float, flown: truth_mod.Track) -> bool:
    """Never tracked, or tracked for less than TRACKED_AT_LEAST of the time it flew (its
    flown samples' span, holes longer than truth.MAX_GAP_S left out)."""
    if tracked_s <= 0:
        return True
    steps = np.diff(flown.time_s)
    flew_s = float(steps[steps <= truth_mod.MAX_GAP_S].sum()) if len(steps) else 0.0
    return tracked_s < TRACKED_AT_LEAST * flew_s


def _no_time_in_common(encounter: Encounter, recordings):
    """EvaluateError for an encounter whose tlogs were not recorded at the same time
    (unless expected.toml aligns them): judging them together would compare nothing."""
    spans = {r.drone.path: r.span_s() for r in recordings}
    ranges = [s for s in spans.values() if s is not None]
    if len(spans) > 1 and not drones_mod.overlap(ranges):
        raise EvaluateError(
            f"{encounter.folder}: its tlogs have no time in common ("
            + drones_mod.describe_ranges([r.drone for r in recordings],
                                         {p: s for p, s in spans.items() if s is not None})
            + "); give expected.toml align = \"first-fix\" to judge them flown together")


def _zone_results(encounter: Encounter, config: Config, names, tracks, kind: str, events,
                  min_lead_s: float, untracked: frozenset[str] | set[str] = frozenset()
                  ) -> list[ZoneResult]:
    """Each drone against each of the site's zones, judged against its flown path."""
    out = []
    volume = volume_from_config(config)
    for zone in site_zones(config):
        for name in names:
            flown = truth_mod.zone_truth(tracks[name], zone, config.alerts.ground_height_m,
                                         config.site.home_radius_m)
            zone_events = [e for e in events if e.get("zone") == zone.name]
            spans = warning_spans(zone_events, (name,))
            advisory, resolved, clearance, misguided, can = _followed(
                zone_events, (name,), tracks, volume, config, zone)
            if flown.entries:
                judged = [judge_entry(e, spans, min_lead_s) for e in flown.entries]
                verdict = min((v for v, _ in judged), key=WORST_FIRST.index)
                lead = judged[0][1]
            else:
                clearance = flown.min_clearance_m
                verdict = ("quiet" if not spans else "near" if clearance is not None
                           and clearance <= ZONE_NEAR_M else "nuisance")
                lead = None
            if name in untracked:
                verdict = "untracked"
            elif misguided:
                verdict = "misguided"
            elif encounter.expected.get("followed") and verdict in ("near", "nuisance"):
                verdict = "resolved"  # warned, the advice followed: kept out of the zone
            out.append(ZoneResult(
                encounter.name, zone.name, zone.kind, (name,), verdict, kind,
                flown.min_clearance_m, flown.entries[0][0] if flown.entries else None,
                len(flown.entries), len(spans), spans[0][0] if spans else None, lead,
                min_lead_s, advisory=advisory, resolved_if_followed=resolved,
                followed_min_clearance_m=clearance, resolvable=can))
    return out


# --- reporting --------------------------------------------------------------------


def percentile(values: list[float], q: float) -> float | None:
    """The q-th percentile (linear interpolation), None for no values."""
    if not values:
        return None
    values = sorted(values)
    pos = (len(values) - 1) * q / 100.0
    lo = math.floor(pos)
    hi = min(lo + 1, len(values) - 1)
    return values[lo] + (values[hi] - values[lo]) * (pos - lo)


def summary(results: list[Result]) -> dict:
    """The last JSON line: counts per verdict, lead statistics, whether CI passes."""
    verdicts = Counter(r.verdict for r in results)
    leads = [r.warning_lead_s for r in results if r.warning_lead_s is not None]
    safe = sum(verdicts[v] for v in ("nuisance", "near", "quiet"))
    advised = [bool(r.resolved_if_followed) for r in results
               if r.resolved_if_followed is not None]
    resolvable = [bool(r.resolved_if_followed) for r in results if r.resolvable]
    return {
        "event": "summary",
        "encounters": len({r.encounter for r in results}),
        "pairs": sum(r.kind == PAIR for r in results),
        "drone_zone_pairs": sum(r.kind == ZONE for r in results),
        "verdicts": {v: verdicts[v] for v in VERDICTS},
        "warning_lead_median_s": _round(percentile(leads, 50)),
        "warning_lead_p10_s": _round(percentile(leads, 10)),
        "nuisance_rate": _round(verdicts["nuisance"] / safe) if safe else None,
        "rewarned": sum(getattr(r, "rewarned", 0) for r in results),
        "advised": len(advised),
        "resolved_if_followed_share": _round(sum(advised) / len(advised)) if advised else None,
        "resolvable": len(resolvable),
        "resolved_of_resolvable_share": _round(sum(resolvable) / len(resolvable))
        if resolvable else None,
        "passed": not any(verdicts[v] for v in FAILING),
    }


def _round(x):
    return None if x is None else round(x, 3) + 0.0


def junit_xml(results: list[Result], seconds: float = 0.0) -> str:
    """JUnit XML: one testsuite, one testcase per encounter pair, a failure for
    missed, late and nuisance (GitLab and Jenkins render it)."""
    failures = sum(r.verdict in FAILING for r in results)
    suite = ElementTree.Element("testsuite", name="uav-stca evaluate", tests=str(len(results)),
                                failures=str(failures), errors="0", time=f"{seconds:.3f}")
    for r in results:
        label = (f"{r.drones[0]} / zone {r.zone}" if isinstance(r, ZoneResult)
                 else " / ".join(r.drones))
        case = ElementTree.SubElement(suite, "testcase", classname=r.encounter, name=label,
                                      time="0")
        text = describe(r)
        if r.verdict in FAILING:
            failure = ElementTree.SubElement(case, "failure", type=r.verdict,
                                             message=f"{r.verdict}: {text}")
            failure.text = text
        else:
            ElementTree.SubElement(case, "system-out").text = f"{r.verdict}: {text}"
    ElementTree.indent(suite)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(
        suite, encoding="unicode") + "\n"


def describe(r) -> str:
    """One line on what was flown and warned."""
    if isinstance(r, ZoneResult):
        flown = ("no track" if r.flown_min_clearance_m is None else
                 f"closest {r.flown_min_clearance_m:.2f} m to {r.zone_kind} {r.zone!r}")
    elif r.flown_cpa_horizontal_m is None:
        flown = "no overlapping tracks"
    else:
        flown = (f"closest {r.flown_cpa_horizontal_m:.2f} m / {r.flown_cpa_vertical_m:.2f} m "
                 f"({r.flown_cpa_normalized:.2f} of the volume)")
    if r.first_entry_unix_s is not None:
        flown += f", entered {r.entries}x"
    warned = (f"warning {r.warning_lead_s:.1f} s before entry" if r.warning_lead_s is not None
              else f"{r.warnings} warning(s)" if r.warnings else "no warning")
    if r.verdict == "untracked":
        warned += ("; a drone was tracked for less than half the time it flew: the daemon "
                   "did not see it (replay its tlog for why)")
    return f"{flown}; {warned} (truth: {r.truth}{', stated' if r.stated else ''})"
