"""Configuration: TOML in, validated frozen dataclasses out.

Every key is declared once below with its unit and accepted range; an error
names the key and that range, and unknown keys are errors, not ignored.
`configs/uav-stca.example.toml` documents every key.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from daemon.mav.urls import ACCEPTED, listen_port, url_ok
from daemon.model.motions import MOTIONS

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib


class ConfigError(ValueError):
    """A configuration that cannot be used; `problems` lists one line per key."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))

    def __reduce__(self):  # pickles (multiprocessing) with its problems, not its message
        return ConfigError, (self.problems,)


def _num(default, lo, hi, unit="", optional=False, doc=""):
    return field(default=default, metadata={"kind": "num", "range": (lo, hi), "unit": unit,
                                            "optional": optional, "doc": doc})


def _int(default, lo, hi, optional=False, doc=""):
    return field(default=default, metadata={"kind": "int", "range": (lo, hi), "unit": "",
                                            "optional": optional, "doc": doc})


def _choice(default, *choices, doc=""):
    return field(default=default, metadata={"kind": "choice", "choices": choices, "doc": doc})


def _bool(default, doc=""):
    return field(default=default, metadata={"kind": "bool", "doc": doc})


def _str(default=None, optional=False, doc=""):
    return field(default=default, metadata={"kind": "str", "optional": optional, "doc": doc})


def _paths(doc=""):
    return field(default=(), metadata={"kind": "paths", "doc": doc})


def _names(doc=""):
    return field(default=(), metadata={"kind": "names", "doc": doc})


def _internal(doc=""):
    """A key zone files set (daemon.site.files), not a TOML key."""
    return field(default=None, metadata={"kind": "internal", "optional": True, "doc": doc})


def _numbers(default=None, doc=""):
    """A list of numbers, or of lists of numbers (vertices); its length is checked with the
    keys it goes with."""
    return field(default=default, metadata={"kind": "numbers", "optional": True, "doc": doc})


@dataclass(frozen=True)
class SiteConfig:
    """Origin of the local ENU frame; without one, the first valid fix is used."""

    origin_lat_deg: float | None = _num(None, -90, 90, "deg", optional=True,
        doc=("latitude of the local frame's origin (WGS-84); give all three origin keys or none "
             "(none: the first valid fix of any drone)"))
    origin_lon_deg: float | None = _num(None, -180, 180, "deg", optional=True,
        doc="longitude of the origin")
    origin_alt_m: float | None = _num(None, -500, 9000, "m MSL", optional=True,
        doc="altitude of the origin above mean sea level")
    altitude_source: str = _choice("msl", "msl", "relative",
        doc=("heights from GLOBAL_POSITION_INT alt (MSL) or relative_alt (above home: right when "
             "every home is on one floor level)"))
    min_height_m: float = _num(0.0, 0, 500, "m",
        doc=("warn before a flying drone sinks below this height above the origin (0: off); "
             "not while it takes off or lands within home_radius_m of its home, nor in LAND"))
    zones_files: tuple = _paths(
        doc=("zone files the site has (GeoJSON / ED-318, QGroundControl .plan geofences, QGC WPL "
             "110 fence files), relative to this file; read as [[zones]]"))
    home_radius_m: float = _num(3.0, 0, 100, "m",
        doc=("below min_height_m this close (horizontally) to where the drone was first seen on "
             "the ground is taking off or landing at home"))
    takeoff_height_m: float = _num(5.0, 0.5, 100, "m",
        doc=("a drone taking off from the ground climbs to this height above home where neither "
             "its take-off command, its mission's NAV_TAKEOFF nor its PILOT_TKOFF_ALT / "
             "MIS_TAKEOFF_ALT says (its climb is predicted to stop there)"))
    zone_radius_m: float = _num(5000.0, 10, 1e6, "m",
        doc=("zones of zones_files farther than this from the origin are dropped (counted): a "
             "national dataset loads what is near the site"))
    authorised_zones: tuple = _names(
        doc=("identifiers of zone files' zones this site is authorised to fly in: their "
             "REQ_AUTHORIZATION and CONDITIONAL zones raise nothing (drawn only)"))


ZONE_KINDS = ("obstacle", "restricted", "keep-in", "area", "info")
ZONE_SHAPES = ("box", "cylinder", "polygon")
SHAPE_KEYS = {"box": ("center_m", "size_m", "heading_deg"),
              "cylinder": ("center_m", "center_deg", "radius_m", "lower_m", "upper_m"),
              "polygon": ("vertices_m", "vertices_deg", "holes_m", "holes_deg", "lower_m",
                          "upper_m")}


@dataclass(frozen=True)
class ZoneConfig:
    """One site zone (`[[zones]]`): the aircraft on the stand, a restricted area, the
    hangar's inside, or an area of denser traffic. Heights are metres above the site
    origin, in the frame of the tracks."""

    name: str = _str(doc="unique among zones; shown to operators")
    kind: str = _choice("obstacle", *ZONE_KINDS,
        doc=("obstacle and restricted warn before entry; keep-in (the hangar's inside) before "
             "exit; area raises nothing and gives pairs with a drone inside its look-aheads; "
             "info raises nothing and is drawn on the dashboard"))
    shape: str = _choice("box", *ZONE_SHAPES, doc="box, cylinder or polygon (a vertical prism)")
    center_m: tuple | None = _numbers(
        doc="box: [east, north, up] of its centre; cylinder: [east, north] of its axis (m)")
    center_deg: tuple | None = _numbers(
        doc="cylinder: [lat, lon] of its axis (deg, WGS-84) instead, with the site origin given")
    size_m: tuple | None = _numbers(doc="box: [length, width, height] (m)")
    heading_deg: float = _num(0.0, -360, 360, "deg",
        doc="box: its length axis, degrees clockwise from north")
    radius_m: float | None = _num(None, 0, 1e5, "m", optional=True, doc="cylinder: radius")
    lower_m: float | None = _num(None, -1000, 10000, "m", optional=True,
        doc="cylinder, polygon: bottom height above the origin")
    upper_m: float | None = _num(None, -1000, 10000, "m", optional=True,
        doc="cylinder, polygon: top height above the origin")
    vertices_m: tuple | None = _numbers(doc="polygon: [[east, north], ...] (m), at least 3")
    vertices_deg: tuple | None = _numbers(
        doc="polygon: [[lat, lon], ...] (deg, WGS-84) instead, with the site origin given")
    holes_m: tuple | None = _numbers(
        doc="polygon: its holes, [[[east, north], ...], ...] (m): not part of the zone")
    holes_deg: tuple | None = _numbers(
        doc="polygon: its holes in [lat, lon] (deg) instead, with vertices_deg")
    margin_m: float = _num(0.0, 0, 100, "m",
        doc="clearance added around the zone (obstacle, restricted) or inside it (keep-in)")
    lookahead_s: float | None = _num(None, 0.5, 300, "s", optional=True,
        doc="the zone's warning look-ahead (default [model] lookahead_s)")
    caution_lookahead_s: float | None = _num(None, 0.5, 600, "s", optional=True,
        doc="the zone's caution look-ahead (default [alerts] caution_lookahead_s; at "
            "least its lookahead_s, or without one [model] lookahead_s)")
    identifier: str | None = _str(optional=True,
        doc="the zone's identifier where an authority gave one (in events; authorised_zones)")
    group: str | None = _str(optional=True,
        doc=("parts of one zone to the operator: zones of one group raise one alert, named "
             "after the group (default: the zone's name)"))
    applicability: tuple | None = _internal(
        doc=("when the zone applies (zone files: ED-318 limitedApplicability, ED-269 "
             "applicability); none: always"))

    @property
    def shown_as(self) -> str:
        """The name operators see: its group's, else its own."""
        return self.group or self.name


@dataclass(frozen=True)
class ModelConfig:
    """The pair's conflict volume, the warning look-ahead p, and how drones' paths are
    predicted over it (daemon.model.motion_models)."""

    shape: str = _choice("ellipsoid", "ellipsoid", "cylinder",
        doc=("the pair's conflict volume: the paper's ellipsoid (eq. 9, closed) or the STCA "
             "cylinder (eq. 1, open)"))
    horizontal_m: float = _num(5.0, 0.1, 1000, "m",
        doc="ellipsoid semi-axis a / cylinder radius HM")
    vertical_m: float = _num(2.0, 0.1, 1000, "m",
        doc="ellipsoid semi-axis c / cylinder half-height VM")
    lookahead_s: float = _num(10.0, 0.5, 300, "s", doc="the warning look-ahead p")
    motion: str = _choice("manoeuvre+intent", *MOTIONS,
        doc=("how each drone's path is predicted: constant velocity (the paper's straight line), "
             "constant acceleration, coordinated turn, manoeuvre (turn or speed change, whichever "
             "dominates), each also +intent (the autopilot's own target, read passively)"))
    manoeuvre_s: float = _num(1.0, 0, 60, "s", doc="how long a measured speed change is carried on")
    reaction_s: float = _num(1.0, 0, 60, "s",
        doc=("a warning constant velocity gives with less than this to go is raised whatever the "
             "model; at most lookahead_s"))
    brake_mps2: float = _num(2.5, 0.5, 20, "m/s²",
        doc=("how hard a drone brakes to stop at its target (ArduCopter's WPNAV_ACCEL); a claimed "
             "stop needing more than 1.5 times this is not believed"))


@dataclass(frozen=True)
class ScanConfig:
    """t0, the interval between predictions."""

    interval_s: float = _num(0.25, 0.02, 10, "s",
        doc="t0, the time between two scans (predictions of every pair)")
    budget_share: float = _num(0.8, 0.1, 1.0,
        doc=("the share of t0 a live scan may take: five scans in a row over it and the scans "
             "predict with constant velocity (logged once) until the model fits again"))


@dataclass(frozen=True)
class TrackerConfig:
    """How plots become tracks: velocity estimate, rejection limits, uncertainty."""

    velocity: str = _choice("filtered", "difference", "reported", "filtered",
        doc=("velocity estimate: difference of plots (paper eq. 11-12), the autopilot's reported "
             "vx/vy/vz, or a Kalman filter over both"))
    stale_after_s: float = _num(3.0, 0.2, 600, "s", doc="no plot for this long: the track is lost")
    max_speed_mps: float = _num(30.0, 1, 300, "m/s",
        doc="faster reported or implied motion is rejected")
    jump_tolerance_m: float = _num(2.0, 0, 1000, "m",
        doc="slack on the implied-speed test, for GPS noise")
    reboot_backstep_s: float = _num(2.0, 0.1, 3600, "s",
        doc="the autopilot's time_boot going back further than this is a reboot")
    max_range_m: float = _num(50000.0, 10, 1e6, "m",
        doc="plots further than this from the origin are rejected (not at this site)")
    position_sigma_h_m: float = _num(1.0, 0.01, 100, "m",
        doc="1-sigma horizontal position error when the drone sends no GPS_RAW_INT accuracy")
    position_sigma_v_m: float = _num(1.5, 0.01, 100, "m", doc="the same, vertical")
    velocity_sigma_mps: float = _num(0.3, 0.01, 50, "m/s", doc="the same, velocity")
    range_error_m: float = _num(3.0, 0.1, 100, "m",
        doc="GPS range error that multiplies HDOP/VDOP when h_acc/v_acc are not sent")
    accel_sigma_mps2: float = _num(5.0, 0.01, 100, "m/s²",
        doc=("unmodelled acceleration, for the filtered estimator and the growth of a stale plot's"
             " uncertainty"))
    motion_estimator: str = _choice("window", "window", "imm",
        doc=("acceleration and turn rate for [model] motion: least squares over 2 s (window) or an"
             " interacting multiple model (imm)"))


@dataclass(frozen=True)
class MarginsConfig:
    """Error margins (paper eq. 3): volumes inflated by z x the tracks' sigmas."""

    enabled: bool = _bool(False,
        doc="inflate every volume by the tracks' uncertainty (paper eq. 3)")
    z: float = _num(2.0, 0, 10, doc="z-score applied to each drone's 1-sigma errors")
    deviation_h_mps: float = _num(0.0, 0, 50, "m/s",
        doc="per drone, horizontal deviation growth O(t)/t")
    deviation_v_mps: float = _num(0.0, 0, 50, "m/s", doc="the same, vertical")


@dataclass(frozen=True)
class AlertsConfig:
    """Graded alerts and their hysteresis (M of N scans to raise, a hold to lower)."""

    caution_lookahead_s: float = _num(20.0, 0.5, 600, "s",
        doc="the caution look-ahead; at least [model] lookahead_s")
    raise_scans: int = _int(2, 1, 100,
        doc=("scans that must call for a level, out of window_scans, to raise it; at most "
             "window_scans"))
    window_scans: int = _int(3, 1, 100, doc="the recent scans raise_scans counts in")
    hold_s: float = _num(2.0, 0, 600, "s",
        doc="a level is lowered or cleared after this long without a scan calling for it")
    ground_height_m: float = _num(0.5, 0, 100, "m",
        doc=("a drone below this height above its home and slower than 1 m/s is on the ground; a "
             "pair with both on the ground is not alerted (0: off)"))


@dataclass(frozen=True)
class OutputConfig:
    """What the daemon sends back into each drone's link for its operator."""

    statustext: bool = _bool(True,
        doc=("send STATUSTEXT alerts into each drone's link, e.g. CONFLICT bravo 4s 12m 2 o'clock "
             "2m above"))
    identity: str = _choice("vehicle", "vehicle", "daemon",
        doc=("send as the drone's own sysid with compid (QGroundControl shows it), or as "
             "sysid/compid (impersonates nothing)"))
    sysid: int = _int(250, 1, 255, doc="the daemon's own system id (identity daemon)")
    compid: int = _int(196, 1, 255,
        doc="the daemon's component id (both identities; 196 is MAV_COMP_ID_OBSTACLE_AVOIDANCE)")
    repeat_s: float = _num(5.0, 0.5, 600, "s", doc="repeat an active alert this often")
    max_per_s: int = _int(4, 1, 50, doc="most messages per link per second, level changes first")
    collision: bool = _bool(False,
        doc="also send COLLISION (#247, action REPORT) with the threat level")
    adsb_vehicle: bool = _bool(False,
        doc="also send ADSB_VEHICLE (#246) for the other drone (map traffic)")


@dataclass(frozen=True)
class ServiceConfig:
    """The running service: the event file."""

    events_file: str | None = _str(optional=True,
        doc="append every event to this file as a JSON line (none: no file)")


@dataclass(frozen=True)
class DroneConfig:
    """One drone's link: its name and a pymavlink connection string."""

    name: str = _str(doc="the drone's name, shown to operators; unique")
    url: str | None = _str(optional=True,
        doc=("pymavlink connection string: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
             "tcpin:HOST:PORT or a serial device path; drones sharing one url share one "
             "connection, told apart by sysid"))
    sysid: int | None = _int(None, 1, 255, optional=True,
        doc="the autopilot's system id to listen to (default: the first autopilot heard)")
    compid: int | None = _int(None, 0, 255, optional=True, doc="its component id, likewise")
    baud: int = _int(57600, 1200, 4_000_000, doc="serial devices only")
    position_rate_hz: float = _num(0.0, 0, 50, "Hz",
        doc=("ask for GLOBAL_POSITION_INT (and the intent messages) at this rate with "
             "SET_MESSAGE_INTERVAL, the one command ever sent (0: never ask)"))
    signing_key: str | None = _str(optional=True,
        doc=("MAVLink 2 signing: 64 hex digits, or a passphrase (its SHA-256, as MAVProxy's "
             "signing setup); signs what the daemon sends"))
    require_signed: bool = _bool(False,
        doc="drop unsigned or badly signed input (needs signing_key)")
    fence: bool = _bool(False,
        doc=("read this autopilot's own geofence over MAVLink (mission protocol, FENCE_* "
             "parameters; read-only) and warn before the drone crosses it"))
    fence_poll_s: float = _num(30.0, 5, 3600, "s",
        doc="read the fence again this often (autopilots do not announce a change)")
    mission: bool = _bool(False,
        doc=("read this autopilot's mission and WPNAV_* parameters (PX4: MPC_*) over "
             "MAVLink (mission protocol; read-only): in AUTO the prediction follows its next "
             "waypoints at its speed, and a waypoint it holds at is a stop"))
    mission_poll_s: float = _num(10.0, 2, 3600, "s",
        doc=("read the mission again this often, and soon (not within 2 s of the last "
             "read) when MISSION_CURRENT points at an item the last read did not have"))


SECTIONS = {
    "site": SiteConfig,
    "model": ModelConfig,
    "scan": ScanConfig,
    "tracker": TrackerConfig,
    "margins": MarginsConfig,
    "alerts": AlertsConfig,
    "output": OutputConfig,
    "service": ServiceConfig,
}


@dataclass(frozen=True)
class Config:
    site: SiteConfig = SiteConfig()
    model: ModelConfig = ModelConfig()
    scan: ScanConfig = ScanConfig()
    tracker: TrackerConfig = TrackerConfig()
    margins: MarginsConfig = MarginsConfig()
    alerts: AlertsConfig = AlertsConfig()
    output: OutputConfig = OutputConfig()
    service: ServiceConfig = ServiceConfig()
    drones: tuple[DroneConfig, ...] = ()
    zones: tuple[ZoneConfig, ...] = ()
    file_zones: tuple[ZoneConfig, ...] = ()  # read from [site] zones_files
    source_dir: str | None = field(default=None, compare=False)  # where zones_files are
    # What each of [site] zones_files gave (daemon.site.files.ZoneFile, its tables read into
    # file_zones): for check-config and the log at start-up.
    zone_files: tuple = field(default=(), compare=False)

    @property
    def all_zones(self) -> tuple[ZoneConfig, ...]:
        return self.zones + self.file_zones


def _check(where: str, meta: Mapping, value):
    """The value converted to its kind, or a problem string naming the key."""
    kind = meta["kind"]
    if value is None and meta.get("optional"):
        return value, None
    if kind == "num":
        lo, hi = meta["range"]
        unit = f" {meta['unit']}" if meta["unit"] else ""
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok and math.isfinite(value) and lo <= value <= hi:
            return float(value), None
        return None, f"{where} = {value!r}: must be a number in [{lo}, {hi}]{unit}"
    if kind == "int":
        lo, hi = meta["range"]
        if isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi:
            return value, None
        return None, f"{where} = {value!r}: must be an integer in [{lo}, {hi}]"
    if kind == "choice":
        if value in meta["choices"]:
            return value, None
        return None, f"{where} = {value!r}: must be one of {', '.join(meta['choices'])}"
    if kind == "bool":
        if isinstance(value, bool):
            return value, None
        return None, f"{where} = {value!r}: must be true or false"
    if kind in ("paths", "names"):
        if isinstance(value, (list, tuple)) and all(isinstance(x, str) and x for x in value):
            return tuple(value), None
        what = "file paths" if kind == "paths" else "non-empty strings"
        return None, f"{where} = {value!r}: must be a list of {what}"
    if kind == "internal":
        return value, None
    if kind == "numbers":
        converted = _as_numbers(value)
        if converted is not None:
            return converted, None
        return None, f"{where} = {value!r}: must be a list of numbers (or of [a, b] pairs)"
    if isinstance(value, str) and value:
        return value, None
    return None, f"{where} = {value!r}: must be a non-empty string"


def _as_numbers(value, depth: int = 0):
    """A TOML list of finite numbers, or of lists of them (of lists: holes' rings), as
    tuples; None if not."""
    def number(x):
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    if not isinstance(value, (list, tuple)) or not value:
        return None
    if all(number(x) for x in value):
        return tuple(float(x) for x in value)
    if depth < 2 and all(isinstance(x, (list, tuple)) for x in value):
        inner = [_as_numbers(x, depth + 1) for x in value]
        return None if any(x is None for x in inner) else tuple(inner)
    return None


def _build(cls, where: str, table, problems: list[str], internal: bool = False):
    """cls from a table, or None; each problem appended naming the key. internal: keys
    zone files set are accepted too."""
    if not isinstance(table, dict):
        problems.append(f"{where}: must be a table")
        return cls() if not where.startswith("[[") else None
    fields = {f.name: f for f in dataclasses.fields(cls)
              if internal or f.metadata.get("kind") != "internal"}
    values = {}
    for key, value in table.items():
        if key not in fields:
            problems.append(f"{where} {key}: unknown key (known: {', '.join(fields)})")
            continue
        converted, problem = _check(f"{where} {key}", fields[key].metadata, value)
        if problem:
            problems.append(problem)
        else:
            values[key] = converted
    for name, f in fields.items():
        if f.default is None and not f.metadata.get("optional") and name not in values:
            problems.append(f"{where} {name}: required")
            return None
    return cls(**values)


def config_from_dict(data: dict, base_dir=None) -> Config:
    """Validate a parsed TOML document; raise ConfigError listing every problem.
    base_dir: where [site] zones_files are relative to (default: the working directory)."""
    problems: list[str] = []
    sections = {}
    for key, table in data.items():
        if key in SECTIONS:
            sections[key] = _build(SECTIONS[key], f"[{key}]", table, problems)
        elif key not in ("drones", "zones"):
            problems.append(f"[{key}]: unknown section (known: {', '.join(SECTIONS)}, drones, "
                            "zones)")
    drones = _array_of_tables(data, "drones", DroneConfig, problems)
    names = [d.name for d in drones]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"[[drones]] name = {name!r}: names must be unique")
    zones = _array_of_tables(data, "zones", ZoneConfig, problems)
    site = sections.get("site") or SiteConfig()
    file_zones, zone_files = _file_zones(site, base_dir, problems, {z.name for z in zones})
    config = Config(**sections, drones=tuple(drones), zones=tuple(zones),
                    file_zones=tuple(file_zones),
                    source_dir=None if base_dir is None else str(base_dir),
                    zone_files=tuple(zone_files))
    problems += _cross_checks(config)
    problems += _zone_checks(config)
    if problems:
        raise ConfigError(problems)
    return config


@dataclass(frozen=True)
class Order:
    """A rule across two keys ("section.key" each): key op other, op "<=" or ">="; why,
    said with the problem. The checks and the generated reference both read ORDERS."""

    key: str
    op: str
    other: str
    why: str

    def values(self, config: Config) -> tuple[float, float]:
        return _value(config, self.key), _value(config, self.other)

    def holds(self, config: Config) -> bool:
        a, b = self.values(config)
        return a <= b if self.op == "<=" else a >= b

    def problem(self, config: Config) -> str:
        a, b = self.values(config)
        return (f"{_bracketed(self.key)} = {a}: must be {self.op} {_bracketed(self.other)} "
                f"({b}): {self.why}")

    def text(self) -> str:
        return f"`{_bracketed(self.key)}` {self.op} `{_bracketed(self.other)}`: {self.why}"


def _value(config: Config, dotted: str) -> float:
    section, key = dotted.split(".")
    return getattr(getattr(config, section), key)


def _bracketed(dotted: str) -> str:
    section, key = dotted.split(".")
    return f"[{section}] {key}"


@dataclass(frozen=True)
class LevelSetting:
    """One level of the table (alerts.levels) resolved against a configuration: its
    look-ahead and the look-ahead within which constant velocity always raises it (s)."""

    level: Any  # alerts.levels.Level
    lookahead_s: float
    constant_velocity_s: float


def level_settings(config: Config) -> tuple[LevelSetting, ...]:
    """The level table as values of this configuration, least urgent first: the keys the
    table names are read here once, not by the scan."""
    from alerts import levels

    return tuple(LevelSetting(level, _value(config, level.lookahead),
                              _value(config, level.constant_velocity))
                 for level in levels.TABLE)


def _level_orders() -> tuple[Order, ...]:
    """What the level table (alerts.levels) asks of the keys it names: a more urgent level
    looks no further ahead than a less urgent one, and a level's constant-velocity rule
    lies within its look-ahead."""
    from alerts import levels

    out = [Order(lower.lookahead, ">=", higher.lookahead,
                 f"the {lower.name} looks at least as far ahead as the {higher.name}")
           for lower, higher in zip(levels.TABLE, levels.TABLE[1:])]
    out += [Order(level.constant_velocity, "<=", level.lookahead,
                  f"constant velocity's {level.name}s within it are {level.name}s within the "
                  f"{level.name} look-ahead")
            for level in levels.TABLE if level.constant_velocity != level.lookahead]
    return tuple(out)


ORDERS = _level_orders() + (
    Order("alerts.raise_scans", "<=", "alerts.window_scans",
          "an alert is raised by raise_scans of the last window_scans scans"),)


def keep_orders(config: Config, overrides: dict) -> dict:
    """overrides ({(section, key): value}) with what keeps ORDERS' ">=" rules: a key raised
    past the one that must stay at least as large (a warning look-ahead past the caution
    one) raises that one too, unless it is overridden itself."""
    out = dict(overrides)
    for order in ORDERS:
        key, other = tuple(order.key.split(".")), tuple(order.other.split("."))
        if order.op != ">=" or key in out or other not in out:
            continue
        if out[other] > _value(config, order.key):
            out[key] = out[other]
    return out


def _cross_checks(config: Config) -> list[str]:
    problems = [order.problem(config) for order in ORDERS if not order.holds(config)]
    for d in config.drones:
        if d.url is not None and not url_ok(d.url):
            problems.append(f"[[drones]] url = {d.url!r} ({d.name}): must be a pymavlink "
                            f"connection string: {ACCEPTED}")
        if d.require_signed and not d.signing_key:
            problems.append(f"[[drones]] require_signed ({d.name}): needs a signing_key")
    problems += _shared_url_checks(config.drones)
    site = config.site
    given = [site.origin_lat_deg, site.origin_lon_deg, site.origin_alt_m]
    if any(v is not None for v in given) and any(v is None for v in given):
        problems.append("[site] origin_lat_deg, origin_lon_deg, origin_alt_m: give all three "
                        "or none (none: the first valid fix is the origin)")
    return problems


LINK_SETTINGS = ("baud", "signing_key", "require_signed")  # one connection, one value


def _array_of_tables(data: dict, key: str, cls, problems: list[str]) -> list:
    """The checked entries of `[[key]]` (an array of tables), each as cls."""
    raw = data.get(key, [])
    if not isinstance(raw, list):
        problems.append(f"[[{key}]]: must be an array of tables ([[{key}]])")
        raw = []
    built = (_build(cls, f"[[{key}]]", entry, problems) for entry in raw)
    return [b for b in built if b is not None]


def _file_zones(site: SiteConfig, base_dir, problems: list[str], taken=frozenset()
                ) -> tuple[list, list]:
    """(the zones of [site] zones_files, what each file gave). Each zone is checked as a
    [[zones]] table is; a feature that fails is skipped with its line in the file's
    report, not a problem: only a file that cannot be read, or gives nothing usable, is."""
    from daemon.site.files import SiteFrame, ZoneFileError, read_zone_file

    lat, lon, alt = site.origin_lat_deg, site.origin_lon_deg, site.origin_alt_m
    origin = None if lat is None or lon is None or alt is None else (lat, lon, alt)
    frame = SiteFrame(origin, site.zone_radius_m, frozenset(site.authorised_zones))
    probe = Config(site=site)  # the origin, for checking degrees
    files = []
    for name in site.zones_files:
        path = Path(base_dir or ".") / name
        try:
            read = read_zone_file(path, frame)
        except ZoneFileError as exc:
            problems.append(f"[site] zones_files: {exc}")
            continue
        kept = []
        for table in read.tables:
            where = f"{path}: zone {table.get('name')!r}"
            found: list[str] = []
            zone = _build(ZoneConfig, where, table, found, internal=True)
            if zone is not None and not found:
                found = [f"{where} {p}" for p in _zone_geometry(zone, probe, waits=True)]
            if found:
                read.skipped.append("; ".join(found))
            else:
                kept.append(zone)
        if not kept and not read.beyond:  # every zone far from the site is not a problem
            why = read.skipped[0] if read.skipped else "no zones in it"
            problems.append(f"[site] zones_files: {path}: nothing usable ({why})")
        read.zones = kept
        files.append(read)
    _named_apart(files, taken)
    return [z for read in files for z in read.zones], files


def _named_apart(files, taken):
    """Zones of different files with one name, or named as one of [[zones]] (taken): each
    named with its file, "NAME (file)", keeping the name as its group (what operators
    read)."""
    names = Counter(z.name for read in files for z in read.zones)
    names.update({name: 2 for name in taken})
    for read in files:
        read.zones = [z if names[z.name] < 2 else dataclasses.replace(
            z, name=f"{z.name} ({read.path.name})", group=z.group or z.name)
            for z in read.zones]


def zone_from_table(table: dict, config: Config, where: str) -> ZoneConfig:
    """One zone table (as `[[zones]]`), checked as the configuration checks its zones;
    ConfigError naming `where` and the key."""
    problems: list[str] = []
    zone = _build(ZoneConfig, f"{where}: zone {table.get('name')!r}", table, problems)
    if zone is not None:
        problems += [f"{where}: zone {zone.name!r} {p}" for p in _zone_geometry(zone, config)]
    if problems or zone is None:
        raise ConfigError(problems or [f"{where}: not a zone"])
    return zone


def _zone_checks(config: Config) -> list[str]:
    """Each [[zones]] zone's geometry: the keys its shape needs and no others, sizes
    positive, lower below upper, polygons simple with 3 or more vertices and holes inside
    (shapely), degrees only with a site origin, and every zone within [tracker]
    max_range_m of the origin (zones_files' zones were checked as they were read). Names
    unique: a zone file's zone named as one of [[zones]] is named with its file."""
    problems = []
    names = [z.name for z in config.zones]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"[[zones]] name = {name!r}: names must be unique")
    for z in config.zones:
        problems += [f"[[zones]] {z.name!r} {p}" for p in _zone_geometry(z, config)]
        if (z.caution_lookahead_s is not None and z.lookahead_s is None
                and z.caution_lookahead_s < config.model.lookahead_s):
            problems.append(
                f"[[zones]] {z.name!r} caution_lookahead_s = {z.caution_lookahead_s}: must be "
                f">= its warning look-ahead, here [model] lookahead_s "
                f"({config.model.lookahead_s}): a caution comes before the warning")
    return problems


def _zone_geometry(z: ZoneConfig, config: Config, waits: bool = False) -> list[str]:
    """What is wrong with a zone's geometry (none: []). waits: a zone in degrees may wait
    for the site origin (a zone file's): without one it is checked about itself."""
    need = SHAPE_KEYS[z.shape]
    given = {k for k in ("center_m", "center_deg", "size_m", "radius_m", "lower_m", "upper_m",
                         "vertices_m", "vertices_deg", "holes_m", "holes_deg")
             if getattr(z, k) is not None}
    if z.heading_deg != 0.0:
        given.add("heading_deg")
    out = [f"{k}: does not apply to shape {z.shape!r} (its keys: {', '.join(need)})"
           for k in sorted(given - set(need))]
    required = {"box": ("center_m", "size_m"), "cylinder": ("radius_m", "lower_m", "upper_m"),
                "polygon": ("lower_m", "upper_m")}[z.shape]
    out += [f"{k}: required for shape {z.shape!r}" for k in required if getattr(z, k) is None]
    if out:
        return out
    if z.shape == "box":
        assert z.center_m is not None and z.size_m is not None  # required above
        if not _flat(z.center_m, 3):
            out.append(f"center_m = {list(z.center_m)}: must be [east, north, up] (m)")
        if not _flat(z.size_m, 3) or min(z.size_m) <= 0:
            out.append(f"size_m = {list(z.size_m)}: must be [length, width, height], each > 0 m")
        reach = math.hypot(*z.center_m[:2]) if _flat(z.center_m, 3) else 0.0
    elif z.shape == "cylinder":
        reach = 0.0
        if (z.center_m is None) == (z.center_deg is None):
            out.append("give center_m or center_deg (one of them)")
        elif z.center_m is not None and not _flat(z.center_m, 2):
            out.append(f"center_m = {list(z.center_m)}: must be [east, north] (m)")
        elif z.center_deg is not None and not (_flat(z.center_deg, 2) and -90 <= z.center_deg[0]
                                               <= 90 and -180 <= z.center_deg[1] <= 180):
            out.append(f"center_deg = {list(z.center_deg)}: must be [lat, lon] in degrees")
        elif z.center_deg is not None and config.site.origin_lat_deg is None:
            if not waits:
                out.append("center_deg: needs the site origin ([site] origin_lat_deg, "
                           "origin_lon_deg, origin_alt_m) to place degrees in the local frame")
        else:
            reach = math.hypot(*zone_center_m(z, config))
        if z.radius_m is not None and z.radius_m <= 0:
            out.append(f"radius_m = {z.radius_m}: must be > 0 m")
    else:
        reach, polygon_problems = _polygon_checks(z, config, waits)
        out += polygon_problems
    if z.lower_m is not None and z.upper_m is not None and z.lower_m >= z.upper_m:
        out.append(f"lower_m = {z.lower_m}: must be below upper_m ({z.upper_m})")
    if (z.lookahead_s is not None and z.caution_lookahead_s is not None
            and z.caution_lookahead_s < z.lookahead_s):
        out.append(f"caution_lookahead_s = {z.caution_lookahead_s}: must be >= lookahead_s "
                   f"({z.lookahead_s})")
    if reach > config.tracker.max_range_m:
        out.append(f"is {reach:.0f} m from the site origin: beyond [tracker] max_range_m "
                   f"({config.tracker.max_range_m:g}), where no drone is tracked")
    return out


def _flat(value, n: int) -> bool:
    return (isinstance(value, tuple) and len(value) == n
            and all(isinstance(x, float) for x in value))


def _polygon_checks(z: ZoneConfig, config: Config, waits: bool = False
                    ) -> tuple[float, list[str]]:
    """(the furthest vertex from the origin (m), problems) of a polygon zone."""
    from shapely.geometry import Polygon  # validity of simple polygons, not by hand

    key = "vertices_m" if z.vertices_m is not None else "vertices_deg"
    if (z.vertices_m is None) == (z.vertices_deg is None):
        return 0.0, ["give vertices_m or vertices_deg (one of them)"]
    holes_key = "holes_m" if key == "vertices_m" else "holes_deg"
    wrong = "holes_deg" if key == "vertices_m" else "holes_m"
    if getattr(z, wrong) is not None:
        return 0.0, [f"{wrong}: give {holes_key} with {key}"]
    rings = [getattr(z, key)] + list(getattr(z, holes_key) or ())
    for ring in rings:
        if not all(isinstance(v, tuple) and len(v) == 2 and all(isinstance(c, float) for c in v)
                   for v in ring):
            return 0.0, [f"{key if ring is rings[0] else holes_key}: must be a list of "
                         "[a, b] pairs"]
        if len(set(ring)) < 3:
            what = "a polygon" if ring is rings[0] else "a hole"
            return 0.0, [f"{key if ring is rings[0] else holes_key}: {len(set(ring))} "
                         f"distinct vertices; {what} needs at least 3"]
    provisional = False
    if key == "vertices_deg":
        bad = [v for ring in rings for v in ring
               if not (-90 <= v[0] <= 90 and -180 <= v[1] <= 180)]
        if bad:
            return 0.0, [f"{key}: {list(bad[0])} is not a [lat, lon] in degrees"]
        if config.site.origin_lat_deg is None:
            if not waits:
                return 0.0, ["vertices_deg: needs the site origin ([site] origin_lat_deg, "
                             "origin_lon_deg, origin_alt_m) to place degrees in the local "
                             "frame"]
            first = rings[0][0]  # checked about itself until the origin is known
            config = dataclasses.replace(config, site=dataclasses.replace(
                config.site, origin_lat_deg=first[0], origin_lon_deg=first[1],
                origin_alt_m=0.0))
            provisional = True
        rings = [ring_m(ring, config) for ring in rings]
    poly = Polygon(rings[0], rings[1:])
    if not poly.is_valid or poly.area <= 0:
        what = "with its holes is not valid (an edge crosses, or a hole is not inside)" \
            if len(rings) > 1 else "is not simple (its edges cross or touch)"
        return 0.0, [f"{key}: the polygon {what}"]
    if provisional:
        return 0.0, []  # its distance from the site is known once the origin is
    return max(math.hypot(*v) for v in rings[0]), []


def ring_m(ring, config: Config) -> tuple[tuple[float, float], ...]:
    """A ring of [lat, lon] (deg) in the local frame (east, north m)."""
    return tuple(_east_north(lat, lon, config) for lat, lon in ring)


def zone_vertices_m(z: ZoneConfig, config: Config) -> tuple[tuple[float, float], ...]:
    """A polygon zone's vertices (east, north) in the local frame (m)."""
    if z.vertices_m is not None:
        return z.vertices_m
    return ring_m(z.vertices_deg, config)


def zone_holes_m(z: ZoneConfig, config: Config) -> tuple:
    """A polygon zone's holes, each a ring (east, north) in the local frame (m)."""
    if z.holes_m is not None:
        return z.holes_m
    return tuple(ring_m(ring, config) for ring in z.holes_deg or ())


def needs_origin(z: ZoneConfig) -> bool:
    """Whether a zone is given in degrees (placed once the site origin is known)."""
    return z.vertices_deg is not None or z.center_deg is not None


def zone_center_m(z: ZoneConfig, config: Config) -> tuple[float, float]:
    """A cylinder zone's axis (east, north) in the local frame (m)."""
    if z.center_m is not None:
        return (z.center_m[0], z.center_m[1])
    assert z.center_deg is not None  # checked: one of the two
    return _east_north(z.center_deg[0], z.center_deg[1], config)


def _east_north(lat: float, lon: float, config: Config) -> tuple[float, float]:
    import pymap3d  # geodetic -> local ENU, as daemon.tracking.geodesy

    site = config.site
    e, n, _ = pymap3d.geodetic2enu(lat, lon, site.origin_alt_m, site.origin_lat_deg,
                                   site.origin_lon_deg, site.origin_alt_m)
    return (float(e), float(n))


def _shared_url_checks(drones) -> list[str]:
    """Drones sharing a url share one connection (a router endpoint, a radio): each
    needs its sysid to be told apart, and the connection's settings must agree.
    Different urls listening on one port would fight over it: the kernel hands each
    datagram to one socket, so one drone would get everything and the other nothing."""
    problems = []
    by_url: dict[str, list] = {}
    for d in drones:
        if d.url is not None:
            by_url.setdefault(d.url, []).append(d)
    for url, group in by_url.items():
        if len(group) < 2:
            continue
        names = ", ".join(d.name for d in group)
        missing = [d.name for d in group if d.sysid is None]
        if missing:
            problems.append(f"[[drones]] url = {url!r} is shared by {names}: each needs its "
                            f"sysid, in [1, 255], to be told apart (missing: "
                            f"{', '.join(missing)})")
        ids = [(d.sysid, d.compid) for d in group if d.sysid is not None]
        for sysid in sorted({s for s, _ in ids if [i[0] for i in ids].count(s) > 1}):
            problems.append(f"[[drones]] url = {url!r}: sysid {sysid} is given to more than one "
                            f"of {names}; each drone on a shared url needs its own sysid")
        for key in LINK_SETTINGS:
            if len({getattr(d, key) for d in group}) > 1:
                problems.append(f"[[drones]] {key} ({names}): drones sharing url = {url!r} share "
                                "one connection and must give the same value")
    listeners: dict[tuple[str, int], str] = {}
    for url, group in by_url.items():
        port = listen_port(url)
        if port is None:
            continue
        other = listeners.setdefault(port, url)
        if other != url:
            problems.append(f"[[drones]] url = {url!r} ({group[0].name}) and {other!r} "
                            f"({by_url[other][0].name}) listen on the same port {port[1]}: give "
                            "them the same url (one connection, drones told apart by sysid) "
                            "or different ports")
    return problems




def load_config(path) -> Config:
    """Read and validate a TOML file; ConfigError on any problem, naming the file."""
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise ConfigError([f"{path}: cannot read ({exc.strerror or exc})"]) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError([f"{path}: not valid TOML ({exc})"]) from exc
    return config_from_dict(data, Path(path).parent)


def with_overrides(config: Config, overrides: dict[tuple[str, str], object]) -> Config:
    """A copy with (section, key) -> value overrides, validated like the file."""
    data: dict[str, Any] = {name: dataclasses.asdict(getattr(config, name))
                            for name in SECTIONS}
    for (section, key), value in overrides.items():
        data[section][key] = value
    for table in data.values():
        for key in [k for k, v in table.items() if v is None]:
            del table[key]
    data["drones"] = [{k: v for k, v in dataclasses.asdict(d).items() if v is not None}
                      for d in config.drones]
    data["zones"] = [{k: v for k, v in dataclasses.asdict(z).items() if v is not None}
                     for z in config.zones]
    return config_from_dict(data, config.source_dir)


# --- the configuration reference (docs/reference/configuration.md) ---------------------


def _default_text(f: dataclasses.Field) -> str:
    if f.default is None or f.default is dataclasses.MISSING:
        return "none" if f.metadata.get("optional") else "required"
    if isinstance(f.default, bool):
        return "true" if f.default else "false"
    if isinstance(f.default, str):
        return f'"{f.default}"'
    return f"{f.default:g}" if isinstance(f.default, float) else str(f.default)


def _accepts_text(meta: Mapping) -> str:
    kind = meta["kind"]
    if kind in ("num", "int"):
        lo, hi = meta["range"]
        what = "number" if kind == "num" else "integer"
        unit = f" {meta['unit']}" if meta.get("unit") else ""
        return f"{what} in [{lo:g}, {hi:g}]{unit}"
    if kind == "choice":
        return " \\| ".join(f'"{c}"' for c in meta["choices"])
    return {"bool": "true \\| false", "str": "non-empty string",
            "numbers": "list of numbers", "paths": "list of file paths",
            "names": "list of strings", "internal": "set by zone files only"}[kind]


def reference_markdown() -> str:
    """The configuration reference, generated from each key's own metadata above (and the
    alert levels from alerts.levels) by `python docs/generate.py`; tests/test_docs.py fails
    when the committed docs/reference/configuration.md is not what this returns."""
    from alerts import levels

    out = ["# Configuration reference", "",
           "Generated from `daemon/config.py` by `python docs/generate.py`; do not edit by "
           "hand. A TOML file; `uav-stca check-config FILE` validates one (each problem names "
           "the key and its accepted range; unknown keys are errors). Units are SI, the frame "
           "ENU about the site origin. `configs/uav-stca.example.toml` is a commented example.",
           ""]
    tables = [(f"[{name}]", cls) for name, cls in SECTIONS.items()] + [
        ("[[drones]]", DroneConfig), ("[[zones]]", ZoneConfig)]
    for title, cls in tables:
        out += [f"## `{title}`", "", (cls.__doc__ or "").strip().replace("\n    ", " "), "",
                "| key | accepts | default | meaning |", "|---|---|---|---|"]
        for f in dataclasses.fields(cls):
            out.append(f"| `{f.name}` | {_accepts_text(f.metadata)} | {_default_text(f)} | "
                       f"{f.metadata['doc']} |")
        out.append("")
    out += ["## Checks across keys", ""] + [f"- {order.text()}" for order in ORDERS] + [
            "- `[site] origin_lat_deg`, `origin_lon_deg`, `origin_alt_m`: all three or none",
            "- `[[drones]]`: names unique; `require_signed` needs `signing_key`; drones sharing "
            "a url each give their own `sysid` and the same `baud`, `signing_key`, "
            "`require_signed`; two urls may not listen on one port",
            "- `[[zones]]`: names unique; each shape takes its own keys only (box: `center_m`, "
            "`size_m`, `heading_deg`; cylinder: `center_m`, `radius_m`, `lower_m`, `upper_m`; "
            "polygon: `vertices_m` or `vertices_deg`, `holes_m` or `holes_deg` with them, "
            "`lower_m`, `upper_m`); sizes and radius > 0; `lower_m` < `upper_m`; a polygon has "
            "3 or more vertices and is simple, its holes inside it; `vertices_deg` needs the "
            "site origin; every zone within `[tracker] max_range_m`",
            "- `[site] zones_files`: each zone checked as a `[[zones]]` one; a feature that fails "
            "is skipped (check-config lists it), a file with nothing usable is a problem; zones "
            "in degrees without a site origin wait for it; a zone named as another file's or a "
            "`[[zones]]` one is named with its file",
            "", "## Alert levels", "",
            "What each level looks ahead and what raises it (`alerts/levels.py`, read by the "
            "scan, the alert engine and the operator's messages).", "",
            "| level | look-ahead | constant velocity always raises it within | notice starts | "
            "severity | raised by |", "|---|---|---|---|---|---|"]
    for level in levels.TABLE:
        out.append(f"| {level.name} | `{level.lookahead}` | `{level.constant_velocity}` | "
                   f"`{level.prefix}` | {level.severity} | {level.raised_by} |")
    return "\n".join(out) + "\n"
