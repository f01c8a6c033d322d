"""Configuration: TOML in, validated frozen dataclasses out.

Every key is declared once below with its unit and accepted range; an error
names the key and that range, and unknown keys are errors, not ignored.
`configs/uav-stca.example.toml` documents every key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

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


def _num(default, lo, hi, unit="", optional=False):
    return field(default=default, metadata={"kind": "num", "range": (lo, hi), "unit": unit,
                                            "optional": optional})


def _int(default, lo, hi):
    return field(default=default, metadata={"kind": "int", "range": (lo, hi), "unit": ""})


def _choice(default, *choices):
    return field(default=default, metadata={"kind": "choice", "choices": choices})


def _bool(default):
    return field(default=default, metadata={"kind": "bool"})


def _str(default=None, optional=False):
    return field(default=default, metadata={"kind": "str", "optional": optional})


@dataclass(frozen=True)
class SiteConfig:
    """Origin of the local ENU frame; without one, the first valid fix is used."""

    origin_lat_deg: float | None = _num(None, -90, 90, "deg", optional=True)
    origin_lon_deg: float | None = _num(None, -180, 180, "deg", optional=True)
    origin_alt_m: float | None = _num(None, -500, 9000, "m MSL", optional=True)
    altitude_source: str = _choice("msl", "msl", "relative")


@dataclass(frozen=True)
class ModelConfig:
    """The pair's conflict volume, the warning look-ahead p, and how drones' paths are
    predicted over it (daemon.model.motion_models)."""

    shape: str = _choice("ellipsoid", "ellipsoid", "cylinder")
    horizontal_m: float = _num(5.0, 0.1, 1000, "m")
    vertical_m: float = _num(2.0, 0.1, 1000, "m")
    lookahead_s: float = _num(10.0, 0.5, 300, "s")
    motion: str = _choice("manoeuvre+intent", *MOTIONS)
    manoeuvre_s: float = _num(1.0, 0, 60, "s")
    reaction_s: float = _num(1.0, 0, 60, "s")
    brake_mps2: float = _num(2.5, 0.5, 20, "m/s²")


@dataclass(frozen=True)
class ScanConfig:
    """t0, the interval between predictions."""

    interval_s: float = _num(0.25, 0.02, 10, "s")


@dataclass(frozen=True)
class TrackerConfig:
    """How plots become tracks: velocity estimate, rejection limits, uncertainty."""

    velocity: str = _choice("filtered", "difference", "reported", "filtered")
    stale_after_s: float = _num(3.0, 0.2, 600, "s")
    max_speed_mps: float = _num(30.0, 1, 300, "m/s")
    jump_tolerance_m: float = _num(2.0, 0, 1000, "m")
    reboot_backstep_s: float = _num(2.0, 0.1, 3600, "s")
    max_range_m: float = _num(20000.0, 10, 1e6, "m")
    position_sigma_h_m: float = _num(1.0, 0.01, 100, "m")
    position_sigma_v_m: float = _num(1.5, 0.01, 100, "m")
    velocity_sigma_mps: float = _num(0.3, 0.01, 50, "m/s")
    range_error_m: float = _num(3.0, 0.1, 100, "m")
    accel_sigma_mps2: float = _num(5.0, 0.01, 100, "m/s²")
    motion_estimator: str = _choice("window", "window", "imm")


@dataclass(frozen=True)
class MarginsConfig:
    """Error margins (paper eq. 3): volumes inflated by z x the tracks' sigmas."""

    enabled: bool = _bool(False)
    z: float = _num(2.0, 0, 10)
    deviation_h_mps: float = _num(0.0, 0, 50, "m/s")
    deviation_v_mps: float = _num(0.0, 0, 50, "m/s")


@dataclass(frozen=True)
class AlertsConfig:
    """Graded alerts and their hysteresis (M of N scans to raise, a hold to lower)."""

    caution_lookahead_s: float = _num(20.0, 0.5, 600, "s")
    raise_scans: int = _int(2, 1, 100)
    window_scans: int = _int(3, 1, 100)
    hold_s: float = _num(2.0, 0, 600, "s")
    ground_height_m: float = _num(0.5, 0, 100, "m")


@dataclass(frozen=True)
class OutputConfig:
    """What the daemon sends back into each drone's link for its operator."""

    statustext: bool = _bool(True)
    identity: str = _choice("vehicle", "vehicle", "daemon")
    sysid: int = _int(250, 1, 255)
    compid: int = _int(196, 1, 255)
    repeat_s: float = _num(5.0, 0.5, 600, "s")
    max_per_s: int = _int(4, 1, 50)
    collision: bool = _bool(False)
    adsb_vehicle: bool = _bool(False)


@dataclass(frozen=True)
class ServiceConfig:
    """The running service: the event file."""

    events_file: str | None = _str(optional=True)


@dataclass(frozen=True)
class DroneConfig:
    """One drone's link: its name and a pymavlink connection string."""

    name: str = _str()
    url: str | None = _str(optional=True)
    sysid: int | None = field(default=None, metadata={"kind": "int", "range": (1, 255),
                                                      "unit": "", "optional": True})
    compid: int | None = field(default=None, metadata={"kind": "int", "range": (0, 255),
                                                       "unit": "", "optional": True})
    baud: int = _int(57600, 1200, 4_000_000)
    position_rate_hz: float = _num(0.0, 0, 50, "Hz")
    signing_key: str | None = _str(optional=True)
    require_signed: bool = _bool(False)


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


def _check(where: str, meta: dict, value):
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
    if isinstance(value, str) and value:
        return value, None
    return None, f"{where} = {value!r}: must be a non-empty string"


def _build(cls, where: str, table, problems: list[str]):
    if not isinstance(table, dict):
        problems.append(f"{where}: must be a table")
        return cls() if where != "[[drones]]" else None
    fields = {f.name: f for f in dataclasses.fields(cls)}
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


def config_from_dict(data: dict) -> Config:
    """Validate a parsed TOML document; raise ConfigError listing every problem."""
    problems: list[str] = []
    sections = {}
    for key, table in data.items():
        if key in SECTIONS:
            sections[key] = _build(SECTIONS[key], f"[{key}]", table, problems)
        elif key != "drones":
            problems.append(f"[{key}]: unknown section (known: {', '.join(SECTIONS)}, drones)")
    drones = []
    raw_drones = data.get("drones", [])
    if not isinstance(raw_drones, list):
        problems.append("[[drones]]: must be an array of tables ([[drones]])")
        raw_drones = []
    for entry in raw_drones:
        drone = _build(DroneConfig, "[[drones]]", entry, problems)
        if drone is not None:
            drones.append(drone)
    names = [d.name for d in drones]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"[[drones]] name = {name!r}: names must be unique")
    config = Config(**sections, drones=tuple(drones))
    problems += _cross_checks(config)
    if problems:
        raise ConfigError(problems)
    return config


def _cross_checks(config: Config) -> list[str]:
    problems = []
    if config.alerts.caution_lookahead_s < config.model.lookahead_s:
        problems.append(
            f"[alerts] caution_lookahead_s = {config.alerts.caution_lookahead_s}: must be >= "
            f"[model] lookahead_s ({config.model.lookahead_s}), caution looks further ahead")
    if config.model.reaction_s > config.model.lookahead_s:
        problems.append(
            f"[model] reaction_s = {config.model.reaction_s}: must be <= [model] lookahead_s "
            f"({config.model.lookahead_s}): constant velocity's warnings within reaction_s "
            "are warnings within the warning look-ahead")
    if config.alerts.raise_scans > config.alerts.window_scans:
        problems.append(
            f"[alerts] raise_scans = {config.alerts.raise_scans}: must be <= window_scans "
            f"({config.alerts.window_scans})")
    for d in config.drones:
        if d.url is not None and not _url_ok(d.url):
            problems.append(f"[[drones]] url = {d.url!r} ({d.name}): must be a pymavlink "
                            "connection string: udpin:HOST:PORT, udpout:HOST:PORT, "
                            "tcp:HOST:PORT, tcpin:HOST:PORT or a serial device path")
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
        port = _listen_port(url)
        if port is None:
            continue
        other = listeners.setdefault(port, url)
        if other != url:
            problems.append(f"[[drones]] url = {url!r} ({group[0].name}) and {other!r} "
                            f"({by_url[other][0].name}) listen on the same port {port[1]}: give "
                            "them the same url (one connection, drones told apart by sysid) "
                            "or different ports")
    return problems


def _listen_port(url: str) -> tuple[str, int] | None:
    """("udp" | "tcp", port) for a url the daemon listens on, else None."""
    for prefix, proto in (("udpin:", "udp"), ("udp:", "udp"), ("tcpin:", "tcp")):
        if url.startswith(prefix) and _url_ok(url):
            return proto, int(url.rpartition(":")[2])
    return None


URL_PREFIXES = ("udpin:", "udpout:", "udp:", "udpbcast:", "tcp:", "tcpin:")


def _url_ok(url: str) -> bool:
    if url.startswith(URL_PREFIXES):
        host, _, port = url.split(":", 1)[1].rpartition(":")
        return bool(host) and port.isdigit() and 0 < int(port) < 65536
    return url.startswith("/") or url.upper().startswith("COM")


def load_config(path) -> Config:
    """Read and validate a TOML file; ConfigError on any problem, naming the file."""
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise ConfigError([f"{path}: cannot read ({exc.strerror or exc})"]) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError([f"{path}: not valid TOML ({exc})"]) from exc
    return config_from_dict(data)


def with_overrides(config: Config, overrides: dict[tuple[str, str], object]) -> Config:
    """A copy with (section, key) -> value overrides, validated like the file."""
    data = {name: dataclasses.asdict(getattr(config, name)) for name in SECTIONS}
    for (section, key), value in overrides.items():
        data[section][key] = value
    for table in data.values():
        for key in [k for k, v in table.items() if v is None]:
            del table[key]
    data["drones"] = [{k: v for k, v in dataclasses.asdict(d).items() if v is not None}
                      for d in config.drones]
    return config_from_dict(data)
