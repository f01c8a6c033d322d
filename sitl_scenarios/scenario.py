"""Encounter scenarios: `sitl_scenarios/<name>.toml`.

A scenario gives a site origin, per drone a home (ENU offset from the site, m),
a start delay, a speed and a route (ENU waypoints from the site: east, north,
height above the site's ground, m; or a circle), and the expected outcome:
whether the daemon must warn, how long before the closest approach at least,
and whether the flown closest approach lies inside the conflict volume.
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
    if len(drones) < 2:
        raise ValueError("a scenario needs at least two [[drones]]")
    e = doc["expected"]
    expected = Expected(bool(e["warning"]), float(e.get("min_lead_s", 0.0)),
                        e.get("conflict"), float(e.get("horizontal_m", 5.0)),
                        float(e.get("vertical_m", 2.0)))
    return Scenario(name, doc.get("description", ""),
                    (float(site["lat"]), float(site["lon"]), float(site["alt_msl_m"])),
                    drones, expected, doc.get("recorded"), float(doc.get("duration_s", 60.0)),
                    tuple(doc.get("tags", ())), doc.get("sitl_skip"), doc.get("sim_skip"))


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
