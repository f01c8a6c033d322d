"""Two or more drones flown by the kinematic multicopter (sitl_scenarios.kinematics)
through the real scan loop, with the telemetry an ArduCopter sends: GLOBAL_POSITION_INT
at 10 Hz and, while flying a leg, its HEARTBEAT mode and POSITION_TARGET_GLOBAL_INT at
4 Hz. No noise: these tests are about the prediction, not the filters."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from daemon.config import Config, ModelConfig, SiteConfig, TrackerConfig
from daemon.mav.decode import decode
from daemon.scan import ScanLoop
from sitl_scenarios.kinematics import Kinematic, step
from tests.mavlink_fixtures import (
    COPTER_AUTO,
    COPTER_GUIDED,
    ORIGIN,
    gpi,
    heartbeat_mode,
    mission_current,
    position_target,
)

DT_S = 0.02


@dataclass
class Leg:
    target: tuple[float, float, float]
    speed_mps: float
    stop: bool = True  # GUIDED to a stop, else an AUTO waypoint flown through
    flies_to: tuple[float, float, float] | None = None  # where it really goes (a lie)
    seq: int | None = None  # AUTO: the mission item (MISSION_CURRENT seq, total) it flies
    total: int = 0
    auto: bool = False  # in AUTO even where it stops (a mission item it holds at)


@dataclass
class Drone:
    name: str
    start: tuple[float, float, float]
    legs: list[Leg] = field(default_factory=list)
    start_s: float = 0.0
    max_accel_mps2: float = 2.5
    initial_vel: tuple[float, float, float] = (0.0, 0.0, 0.0)  # already flying
    plan: object = None  # a PlanReport fed at the start (its mission, as read)


def config(motion: str, **model) -> Config:
    return Config(site=SiteConfig(*ORIGIN),
                  model=dataclasses.replace(ModelConfig(motion=motion), **model),
                  tracker=TrackerConfig(motion_estimator="window"))


def fly(drones: list[Drone], cfg: Config, duration_s: float, degraded: bool = False):
    """Fly and scan every t0; returns (first warning time or None, first caution time
    or None, each drone's positions per step, the step times). degraded: the scans as a
    live service's over their budget make them (constant velocity)."""
    loop = ScanLoop([d.name for d in drones], cfg)
    loop.degraded = degraded
    states = [Kinematic(list(d.start), list(d.initial_vel), 12.0, d.max_accel_mps2)
              for d in drones]
    leg = [0] * len(drones)
    first = {"warning": None, "caution": None}
    track = {d.name: [] for d in drones}
    times = []
    for d in drones:
        if d.plan is not None:
            loop.feed(d.name, d.plan, 0.0)
    steps = int(round(duration_s / DT_S))
    scan_every = int(round(cfg.scan.interval_s / DT_S))
    for n in range(steps):
        t = n * DT_S
        for k, (d, s) in enumerate(zip(drones, states)):
            current = d.legs[leg[k]] if t >= d.start_s and leg[k] < len(d.legs) else None
            if current is not None:
                goal = current.flies_to or current.target
                if step(s, list(goal), current.speed_mps, DT_S, current.stop):
                    leg[k] += 1
            else:
                step(s, list(s.pos_m), 0.0, DT_S)
            track[d.name].append(tuple(s.pos_m))
            if n % 5 == 0:
                loop.feed(d.name, decode(gpi(1000 * t + 5000, *s.pos_m, vel_enu=tuple(s.vel_mps))),
                                t + 0.05)
            if n % 12 == 0 and current is not None:
                mode = COPTER_GUIDED if current.stop and not current.auto else COPTER_AUTO
                if n % 48 == 0:
                    loop.feed(d.name, decode(heartbeat_mode(mode)), t + 0.05)
                if current.seq is not None:
                    loop.feed(d.name, decode(mission_current(current.seq, current.total)),
                              t + 0.05)
                loop.feed(d.name, decode(position_target(*current.target)), t + 0.05)
        times.append(t)
        if n % scan_every == 0 and n:
            for e in loop.scan(t + 0.06).events:
                if e.event == "alert" and first[e.level] is None:
                    first[e.level] = t
    return first["warning"], first["caution"], track, times


def closest(track, times, a: str, b: str, horizontal_m=5.0, vertical_m=2.0):
    """(time of the closest approach, its normalised distance: < 1 inside the volume,
    time of the first entry or None)."""
    best, best_t, entry = math.inf, None, None
    for t, p, q in zip(times, track[a], track[b]):
        d = math.hypot(math.hypot(p[0] - q[0], p[1] - q[1]) / horizontal_m,
                       (p[2] - q[2]) / vertical_m)
        if d < best:
            best, best_t = d, t
        if d <= 1.0 and entry is None:
            entry = t
    return best_t, best, entry


def approach_to_a_stop(short_m: float, speed_mps: float = 5.0, honest: bool = True):
    """b flies at a hovering a from 45 m west and (claims to) stop short_m before it;
    not honest: it flies on to 20 m past a instead."""
    return [Drone("a", (0.0, 0.0, 6.0)),
            Drone("b", (-45.0, 0.0, 6.0), [Leg((-short_m, 0.0, 6.0), speed_mps, True,
                                               None if honest else (20.0, 0.0, 6.0))],
                  start_s=2.0)]
