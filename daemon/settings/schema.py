"""The configuration's schema: every key declared once, with its unit, accepted range and
meaning, as frozen dataclasses (one per TOML section, `[[drones]]` and `[[zones]]`).

Nothing here reads a file or checks across keys: daemon.settings.checks converts and checks
a table against these declarations, daemon.site checks zones' geometry, and daemon.config
loads a file through both.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from daemon.model.motions import MOTIONS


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


GUIDANCE_ACTIONS = ("stop", "climb", "descend", "turn", "slow")


@dataclass(frozen=True)
class GuidanceConfig:
    """Resolution guidance: what each operator of a warned drone is advised to do
    (daemon.guidance; advice, never a command)."""

    enabled: bool = _bool(True, doc="advise each drone under a warning what to do")
    reaction_s: float = _num(1.5, 0, 10, "s",
        doc="the operator's reaction: every manoeuvre starts this long after the advice")
    prefer: tuple[str, ...] = field(default=GUIDANCE_ACTIONS, metadata={
        "kind": "names", "doc": ("the manoeuvres in the order they are advised, the first that "
                                 "resolves every threat (each of stop, climb, descend, turn, "
                                 "slow, at most once)")})
    max_height_change_m: float = _num(10.0, 1, 100, "m",
        doc="the most a climb or descent changes the height")
    height_step_m: float = _num(1.0, 0.1, 10, "m", doc="heights are tried every this much")
    course_step_deg: float = _num(10.0, 1, 90, "deg", doc="courses are tried every this much")
    speed_step_mps: float = _num(0.5, 0.1, 5, "m/s", doc="speeds are tried every this much")
    floor_m: float = _num(0.5, -1000, 1000, "m",
        doc="no descent is advised below this height above the site origin")
    buffer_m: float = _num(0.5, 0, 10, "m",
        doc=("an advised manoeuvre keeps this much more than the conflict volume, "
             "horizontally and vertically, beyond the error margins (half of it more than a "
             "zone's margin): an autopilot holds a height or a track only to a few "
             "decimetres"))
    bands: bool = _bool(True,
        doc="work out the conflict-free ranges of course, speed, vertical speed and height")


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
             "waypoints at its speed, and a waypoint it holds at is a stop; guidance flies "
             "its advice at the braking and vertical limits read (LOIT_BRK_ACCEL, "
             "WPNAV_ACCEL_Z; PX4: MPC_ACC_HOR, MPC_ACC_DOWN_MAX)"))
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
    "guidance": GuidanceConfig,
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
    guidance: GuidanceConfig = GuidanceConfig()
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
