"""Velocity estimators for one track: the paper's difference, the reported
velocity, and a constant-velocity Kalman filter fusing both.

Each estimator takes plots in the site's ENU frame (m, m/s) timed by the
drone's own clock (time_boot_s) and returns its estimate of position (m) and
velocity (m/s). Pure Python floats: a plot is a handful of numbers, numpy's
per-call overhead would cost more than the arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec = tuple[float, float, float]

ESTIMATORS = ("difference", "reported", "filtered")


@dataclass(frozen=True)
class Estimate:
    pos_m: Vec
    vel_mps: Vec


class DifferenceEstimator:
    """The paper's eq. 11-12 (sign corrected): V = (P_{i+1} - P_i) / t0 from two
    successive plots, timed by the autopilot's clock. Zero until the second plot."""

    def __init__(self):
        self._last: tuple[float, Vec] | None = None

    def update(self, t_s: float, pos_m: Vec, reported_vel_mps: Vec, **_) -> Estimate:
        vel = (0.0, 0.0, 0.0)
        if self._last is not None and t_s > self._last[0]:
            t0, p0 = self._last
            dt = t_s - t0
            vel = ((pos_m[0] - p0[0]) / dt, (pos_m[1] - p0[1]) / dt, (pos_m[2] - p0[2]) / dt)
        self._last = (t_s, pos_m)
        return Estimate(pos_m, vel)


class ReportedEstimator:
    """The velocity the autopilot sends in GLOBAL_POSITION_INT (its EKF's)."""

    def update(self, t_s: float, pos_m: Vec, reported_vel_mps: Vec, **_) -> Estimate:
        return Estimate(pos_m, reported_vel_mps)


class _Axis:
    """A 2-state (position, velocity) Kalman filter along one axis."""

    __slots__ = ("p", "v", "p00", "p01", "p11")

    def __init__(self, p: float, v: float, var_p: float, var_v: float):
        self.p, self.v = p, v
        self.p00, self.p01, self.p11 = var_p, 0.0, var_v

    def step(self, dt: float, q: float, z: float, var: float, zv: float, var_v: float):
        """Predict over dt (white acceleration noise of spectral density q), then
        measure the position z (variance var), then the velocity zv (var_v)."""
        p = self.p + self.v * dt
        # P = F P F' + Q for white acceleration noise of spectral density q.
        p00 = self.p00 + dt * (2 * self.p01 + dt * self.p11) + q * dt**4 / 4
        p01 = self.p01 + dt * self.p11 + q * dt**3 / 2
        p11 = self.p11 + q * dt**2
        v = self.v
        s = p00 + var
        k0, k1 = p00 / s, p01 / s
        y = z - p
        p += k0 * y
        v += k1 * y
        p00, p01, p11 = (1 - k0) * p00, (1 - k0) * p01, p11 - k1 * p01
        s = p11 + var_v
        k0, k1 = p01 / s, p11 / s
        y = zv - v
        self.p = p + k0 * y
        self.v = v + k1 * y
        self.p00, self.p01, self.p11 = p00 - k0 * p01, (1 - k1) * p01, (1 - k1) * p11


# A plot's noise about its neighbours (the filter's measurement noise) is learnt over about
# this many plots; plots further apart than JITTER_MAX_DT_S teach nothing (the velocity
# may have changed in between); and it is taken as at least JITTER_FLOOR_M.
JITTER_PLOTS = 50
JITTER_MAX_DT_S = 0.5
JITTER_FLOOR_M = 0.1
# The plots are taken as this many times noisier (in variance) than their scatter: GPS-grade
# scatter (0.3 m) is still smoothed about as the position sigma says, an EKF's centimetres
# are followed.
JITTER_MARGIN = 10.0


class FilteredEstimator:
    """Constant-velocity Kalman filter per axis over all plots, fusing the
    reported velocity as a second measurement. Noise: the accel_sigma_mps2 of
    unmodelled manoeuvres, the plot's velocity sigma (m/s), and as the position's,
    JITTER_MARGIN times the plots' own scatter about one another (at least
    JITTER_FLOOR_M) where that is less than the position sigma.

    The position sigma (GPS_RAW_INT's accuracy, or the configured one) is how far the
    position may be off, not how much successive plots scatter: an autopilot sends its
    EKF's position, smooth from plot to plot. Taken as each plot's independent noise, it
    had the filter follow the reported velocity and drift from the positions by up to
    1.3 m on PX4 SITL (0.2 m now), whose reported velocity and position disagree by 0.1-0.4 m/s for
    seconds at a time. The scatter is learnt per axis: half the mean square of each
    plot's step less the step its reported velocities give (trapezoid), the mean of the
    steps seen until there are JITTER_PLOTS, then a moving one over about as many; until
    the first step, the position sigma."""

    def __init__(self, accel_sigma_mps2: float):
        self._q = accel_sigma_mps2**2
        self._axes: list[_Axis] | None = None
        self._last: tuple[float, Vec, Vec] | None = None  # the last plot's time, pos, vel
        self._jitter: list[float] | None = None  # per axis, the plots' variance (m²)
        self._steps = 0  # the steps it was learnt from

    def update(self, t_s: float, pos_m: Vec, reported_vel_mps: Vec, *,
               pos_sigma_m: Vec = (1.0, 1.0, 1.5), vel_sigma_mps: float = 0.3) -> Estimate:
        var_v = vel_sigma_mps**2
        if self._axes is None:
            self._axes = [_Axis(p, v, s * s, var_v)
                          for p, v, s in zip(pos_m, reported_vel_mps, pos_sigma_m)]
            self._jitter = [s * s for s in pos_sigma_m]
        else:
            assert self._last is not None  # set with the axes
            dt = max(t_s - self._last[0], 0.0)
            self._learn_jitter(dt, pos_m, reported_vel_mps)
            for axis, p, v, s, j in zip(self._axes, pos_m, reported_vel_mps, pos_sigma_m,
                                        self._jitter or ()):
                var = min(s * s, max(JITTER_MARGIN * j, JITTER_FLOOR_M**2))
                axis.step(dt, self._q, p, var, v, var_v)
        self._last = (t_s, pos_m, reported_vel_mps)
        x, y, z = self._axes
        return Estimate((x.p, y.p, z.p), (x.v, y.v, z.v))

    def _learn_jitter(self, dt: float, pos_m: Vec, vel_mps: Vec):
        if self._last is None or self._jitter is None or not 0 < dt <= JITTER_MAX_DT_S:
            return
        self._steps += 1
        (_, p0, v0), rate = self._last, 1.0 / min(self._steps, JITTER_PLOTS)
        for k in range(3):
            miss = pos_m[k] - p0[k] - 0.5 * (v0[k] + vel_mps[k]) * dt
            self._jitter[k] += rate * (0.5 * miss * miss - self._jitter[k])


def make_estimator(kind: str, accel_sigma_mps2: float):
    """A fresh estimator of the configured kind."""
    if kind == "difference":
        return DifferenceEstimator()
    if kind == "reported":
        return ReportedEstimator()
    if kind == "filtered":
        return FilteredEstimator(accel_sigma_mps2)
    raise ValueError(f"velocity estimator must be one of {ESTIMATORS}, got {kind!r}")
