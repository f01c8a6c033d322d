"""Encounter scenarios: `sitl_scenarios/<name>.toml`.

A scenario gives a site origin, per drone a home (ENU offset from the site, m),
a start delay, a speed and a route (ENU waypoints from the site: east, north,
height above the site's ground, m; or a circle), and the expected outcome:
whether the daemon must warn, how long before the closest approach at least,
and whether the flown closest approach lies inside the conflict volume.

Site zones: `[[zones]]` with the keys of the site configuration's (docs/guide/zones.md),
`[site] min_height_m` and `home_radius_m`, and per drone and zone what is expected
(`[[expected.zones]]`: zone, drone, warning, min_lead_s before the entry, max_warnings).
A scenario with zones may have a single drone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

HERE = Path(__file__).resolve().parent


class ScenarioError(Exception):
    pass


@dataclass(frozen=True)
class Waypoint:
    east_m: float
    north_m: float
    height_m: float
    hold_s: float = 0.0


@dataclass(frozen=True)
class DronePlan:
    name: str
    sysid: int
    home_en_m: tuple[float, float]
    speed_mps: float
    route: tuple[Waypoint, ...]
    start_delay_s: float = 0.0
    gps_noise_m: float = 0.0
    dropout_per_s: float = 0.0
    rate_hz: float = 10.0  # GLOBAL_POSITION_INT rate of the simulated vehicle
    dropout_s: float = 2.0  # how long each GPS dropout lasts


@dataclass(frozen=True)
class Expected:
    warning: bool
    min_lead_s: float = 0.0
    conflict: bool | None = None  # the flown CPA inside the volume (None: not checked)
    horizontal_m: float = 5.0
    vertical_m: float = 2.0


@dataclass(frozen=True)
class ZoneExpected:
    """One drone against one zone: whether it is warned (before its entry, by at least
    min_lead_s) or stays quiet; max_warnings: at most this many warnings in the flight
    (e.g. the safe height: the descent away from home, not the landing at home); resolved:
    warned, and kept outside by an operator who follows the advice (--operators follow)."""

    zone: str
    drone: str
    warning: bool
    min_lead_s: float = 0.0
    max_warnings: int | None = None
    resolved: bool = False


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    site: tuple[float, float, float]  # lat deg, lon deg, ground alt MSL m
    drones: tuple[DronePlan, ...]
    expected: Expected
    recorded: str | None = None  # folder in recorded/ with SITL or sim tlogs
    duration_s: float = 60.0  # the longest the flight may take
    tags: tuple[str, ...] = field(default_factory=tuple)
    sitl_skip: str | None = None  # why a multicopter SITL cannot fly it (None: it can)
    sim_skip: str | None = None  # why the simulated vehicles cannot fly it as meant
    zones: tuple[dict, ...] = ()  # [[zones]] tables, as in a site configuration
    site_options: dict = field(default_factory=dict)  # [site] min_height_m, home_radius_m
    zone_expected: tuple[ZoneExpected, ...] = ()

    @property
    def has_zones(self) -> bool:
        return bool(self.zones) or self.site_options.get("min_height_m", 0) > 0


SITE_OPTIONS = ("min_height_m", "home_radius_m")
ZONE_EXPECTED_KEYS = ("zone", "drone", "warning", "min_lead_s", "max_warnings")


def daemon_doc(scenario: Scenario) -> dict:
    """The daemon configuration's sections that come from the scenario: the volume and,
    with zones, the site (its origin: the scenario's site) and the zones."""
    e = scenario.expected
    doc: dict = {"model": {"horizontal_m": e.horizontal_m, "vertical_m": e.vertical_m}}
    if scenario.has_zones:
        lat, lon, alt = scenario.site
        doc["site"] = {"origin_lat_deg": lat, "origin_lon_deg": lon, "origin_alt_m": alt,
                       **scenario.site_options}
        doc["zones"] = [dict(z) for z in scenario.zones]
    return doc


def site_toml(scenario: Scenario) -> str:
    """The scenario's site and zones as a site configuration file (what a recording's
    folder carries as site.toml, for `uav-stca evaluate`)."""
    doc = daemon_doc(scenario)
    lines = [f"# The site of scenario {scenario.name} (sitl_scenarios/{scenario.name}.toml)",
             "[site]"] + [f"{k} = {_toml_value(v)}" for k, v in doc["site"].items()]
    for z in doc["zones"]:
        lines += ["", "[[zones]]"] + [f"{k} = {_toml_value(v)}" for k, v in z.items()]
    return "\n".join(lines) + "\n"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def scenario_names() -> list[str]:
    return sorted(p.stem for p in HERE.glob("*.toml"))


def load_scenario(name_or_path: str) -> Scenario:
    path = Path(name_or_path)
    if not path.suffix:
        path = HERE / f"{name_or_path}.toml"
    if not path.exists():
        raise ScenarioError(f"no scenario {name_or_path!r}; known: {', '.join(scenario_names())}")
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: {exc}") from exc
    try:
        return _scenario(path.stem, doc)
    except (KeyError, TypeError, ValueError) as exc:
        raise ScenarioError(f"{path}: {exc}") from exc


def _scenario(name: str, doc: dict) -> Scenario:
    site = doc["site"]
    drones = tuple(_drone(i, d) for i, d in enumerate(doc["drones"]))
    zone_tables = tuple(doc.get("zones", ()))
    options = {k: site[k] for k in SITE_OPTIONS if k in site}
    if len(drones) < 2 and not (zone_tables or options.get("min_height_m", 0) > 0):
        raise ValueError("a scenario needs at least two [[drones]] (or site zones)")
    e = doc.get("expected", {})
    if len(drones) >= 2 and "warning" not in e:
        raise ValueError("[expected] warning: missing (true or false, for the pair)")
    expected = Expected(bool(e.get("warning", False)), float(e.get("min_lead_s", 0.0)),
                        e.get("conflict"), float(e.get("horizontal_m", 5.0)),
                        float(e.get("vertical_m", 2.0)))
    scenario = Scenario(name, doc.get("description", ""),
                        (float(site["lat"]), float(site["lon"]), float(site["alt_msl_m"])),
                        drones, expected, doc.get("recorded"), float(doc.get("duration_s", 60.0)),
                        tuple(doc.get("tags", ())), doc.get("sitl_skip"), doc.get("sim_skip"),
                        zone_tables, options,
                        tuple(_zone_expected(i, z) for i, z in enumerate(e.get("zones", ()))))
    _check_zones(scenario)
    return scenario


def _zone_expected(index: int, z: dict) -> ZoneExpected:
    unknown = set(z) - set(ZONE_EXPECTED_KEYS)
    if unknown:
        raise ValueError(f"[[expected.zones]] {index + 1}: unknown key(s) {sorted(unknown)} "
                         f"(known: {', '.join(ZONE_EXPECTED_KEYS)})")
    most = z.get("max_warnings")
    return ZoneExpected(str(z["zone"]), str(z["drone"]), bool(z["warning"]),
                        float(z.get("min_lead_s", 0.0)), None if most is None else int(most))


def _check_zones(scenario: Scenario):
    """The zones as the daemon will read them (its checks name the zone and the key), and
    expectations that name a zone and a drone of the scenario."""
    if not scenario.has_zones and not scenario.zone_expected:
        return
    from daemon.config import ConfigError, config_from_dict
    from daemon.site.zones import site_zones

    try:
        names = {z.name for z in site_zones(config_from_dict(daemon_doc(scenario)))}
    except ConfigError as exc:
        raise ValueError(f"zones: {exc}") from exc
    drones = {d.name for d in scenario.drones}
    for k, z in enumerate(scenario.zone_expected):
        if z.zone not in names:
            raise ValueError(f"[[expected.zones]] {k + 1}: zone {z.zone!r} is not a zone "
                             f"of the scenario (zones: {', '.join(sorted(names))})")
        if z.drone not in drones:
            raise ValueError(f"[[expected.zones]] {k + 1}: drone {z.drone!r} is not a drone "
                             f"of the scenario")


def _drone(index: int, d: dict) -> DronePlan:
    route = [Waypoint(*w[:3], *(w[3:4])) for w in d.get("route", [])]
    if "circle" in d:
        route += _circle(d["circle"])
    if not route:
        raise ValueError(f"drones[{index}] ({d.get('name')}): no route and no circle")
    return DronePlan(str(d["name"]), int(d.get("sysid", index + 1)),
                     (float(d["home_m"][0]), float(d["home_m"][1])), float(d["speed_mps"]),
                     tuple(route), float(d.get("start_delay_s", 0.0)),
                     float(d.get("gps_noise_m", 0.0)), float(d.get("dropout_per_s", 0.0)),
                     float(d.get("rate_hz", 10.0)), float(d.get("dropout_s", 2.0)))


def _circle(c: dict) -> list[Waypoint]:
    """A circle as waypoints every 30 degrees, from start_deg (compass), laps times."""
    ce, cn = c["center_m"]
    r, h = float(c["radius_m"]), float(c["height_m"])
    sign = 1 if c.get("clockwise", True) else -1
    points = int(12 * float(c.get("laps", 1))) + 1
    out = []
    for k in range(points):
        bearing = math.radians(float(c.get("start_deg", 0.0)) + sign * 30 * k)
        out.append(Waypoint(ce + r * math.sin(bearing), cn + r * math.cos(bearing), h))
    return out
