"""Motion state beyond velocity: each drone's acceleration, and from it its turn rate.

Two estimators, both fed the velocity each GLOBAL_POSITION_INT reports (the
autopilot's EKF velocity: far less noisy than differentiated positions), timed by
the drone's own clock, ENU m/s:

- `ImmFilter`: the interacting multiple model estimator (Blom & Bar-Shalom) over two
  models of each axis's [velocity, acceleration]: constant velocity (the acceleration
  held at zero, the velocity a slow random walk) and constant acceleration (a jerk
  random walk), with Markov switching between them. It gives the mixed acceleration,
  its 1-sigma, and the probability that the drone is manoeuvring.
- `WindowFilter`: the least-squares slope of the velocity over the last WINDOW_S (shrunk
  to what the last RECENT_S still shows), its 1-sigma from the velocity noise, and the
  manoeuvre probability from how far the slope stands out of it.

Both are pure Python floats (a plot is a handful of numbers). `turn_and_along` derives the
horizontal turn rate (the acceleration across the track over the speed: a coordinated
turn) and the acceleration along it. bench/motion_estimators.py measures both against
the simulator's truth (SIM_STATE) in the SITL recordings.
"""

from __future__ import annotations

import bisect
import math
from collections import deque

from daemon.model.kinematics import MIN_SPEED_MPS, STILL, Motion, Vec, angle_between

ESTIMATORS = ("imm", "window")
CV_SOJOURN_S = 8.0  # mean time in straight flight before a manoeuvre
CA_SOJOURN_S = 3.0  # mean time a manoeuvre lasts
CV_ACCEL_MPS2 = 0.05  # 1-sigma unmodelled acceleration while flying straight
CA_JERK_MPS3 = 1.0  # 1-sigma jerk while manoeuvring
WINDOW_S = 2.0
RECENT_S = 0.5  # ... and the window that tells whether the acceleration still goes on
CRUISE_S = 6.0  # the speed a drone cruised at: the highest RECENT_S mean over this long
TURN_MEMORY_S = 6.0  # the mean turn rate: the course change over this long
TURN_BEFORE_S = 3.0  # ... and over its part older than this: did it turn before this turn?
MEAN_VEL_TAU_S = 1.0  # the IMM's mean velocity: an exponential average over about this long


class ImmFilter:
    """IMM over constant velocity (model 0) and constant acceleration (model 1), per axis a
    2-state [v, a] Kalman filter, the model probabilities shared by the three axes."""

    def __init__(self):
        self._t: float | None = None
        self._mu = [0.9, 0.1]
        self._mean_vel: Vec | None = None  # velocity averaged over MEAN_VEL_TAU_S
        # per model, per axis: [v, a, p00, p01, p11]
        self._x: list[list[list[float]]] = [[[0.0] * 5 for _ in range(3)] for _ in range(2)]
        self._last = STILL

    def add(self, t_s: float, vel_mps: Vec, vel_sigma_mps: float):
        """Take a plot's velocity (ENU m/s, its 1-sigma m/s) at t_s."""
        self._last = self.update(t_s, vel_mps, vel_sigma_mps)

    def current(self) -> Motion | None:
        """The motion as of the last plot taken (None before the first)."""
        return None if self._t is None else self._last

    def update(self, t_s: float, vel_mps: Vec, vel_sigma_mps: float) -> Motion:
        r = vel_sigma_mps * vel_sigma_mps
        if self._t is None or t_s <= self._t:
            if self._t is None:
                self._mean_vel = vel_mps
                for model in self._x:
                    for k, axis in enumerate(model):
                        axis[:] = [vel_mps[k], 0.0, r, 0.0, 4.0 if model is self._x[1] else 0.0]
            self._t = t_s if self._t is None else self._t
            return self._combined()
        dt = min(t_s - self._t, 1.0)
        self._t = t_s
        w = 1.0 - math.exp(-dt / MEAN_VEL_TAU_S)
        m = self._mean_vel or vel_mps
        self._mean_vel = (m[0] + w * (vel_mps[0] - m[0]), m[1] + w * (vel_mps[1] - m[1]),
                          m[2] + w * (vel_mps[2] - m[2]))
        stay = (math.exp(-dt / CV_SOJOURN_S), math.exp(-dt / CA_SOJOURN_S))
        pi = ((stay[0], 1.0 - stay[0]), (1.0 - stay[1], stay[1]))  # pi[i][j]: i -> j
        mu = self._mu
        c = [pi[0][j] * mu[0] + pi[1][j] * mu[1] for j in (0, 1)]
        likelihood = [1.0, 1.0]
        new: list[list[list[float]]] = [[[], [], []], [[], [], []]]
        for k in range(3):
            for j in (0, 1):
                w0, w1 = pi[0][j] * mu[0] / c[j], pi[1][j] * mu[1] / c[j]
                x0, x1 = self._x[0][k], self._x[1][k]
                v = w0 * x0[0] + w1 * x1[0]
                a = w0 * x0[1] + w1 * x1[1]
                d0v, d0a, d1v, d1a = x0[0] - v, x0[1] - a, x1[0] - v, x1[1] - a
                p00 = w0 * (x0[2] + d0v * d0v) + w1 * (x1[2] + d1v * d1v)
                p01 = w0 * (x0[3] + d0v * d0a) + w1 * (x1[3] + d1v * d1a)
                p11 = w0 * (x0[4] + d0a * d0a) + w1 * (x1[4] + d1a * d1a)
                if j == 0:  # constant velocity: the acceleration is nothing
                    q = CV_ACCEL_MPS2 * CV_ACCEL_MPS2
                    p00, p01, p11, a = p00 + q * dt, 0.0, 0.0, 0.0
                else:  # constant acceleration, jerk noise
                    q = CA_JERK_MPS3 * CA_JERK_MPS3
                    v += a * dt
                    p00, p01, p11 = (p00 + dt * (2 * p01 + dt * p11) + q * dt**3 / 3,
                                     p01 + dt * p11 + q * dt * dt / 2, p11 + q * dt)
                s = p00 + r
                k0, k1 = p00 / s, p01 / s
                y = vel_mps[k] - v
                likelihood[j] *= math.exp(-0.5 * y * y / s) / math.sqrt(2 * math.pi * s)
                new[j][k] = [v + k0 * y, a + k1 * y, (1 - k0) * p00, (1 - k0) * p01,
                             p11 - k1 * p01]
        total = likelihood[0] * c[0] + likelihood[1] * c[1]
        if total > 0 and math.isfinite(total):
            self._mu = [likelihood[0] * c[0] / total, likelihood[1] * c[1] / total]
        else:  # a measurement neither model believes (a glitch): keep the prior
            self._mu = c
        self._x = new
        return self._combined()

    def _combined(self) -> Motion:
        m0, m1 = self._mu
        accel: list[float] = []
        sigma: list[float] = []
        for k in range(3):
            x0, x1 = self._x[0][k], self._x[1][k]
            a = m0 * x0[1] + m1 * x1[1]
            var = m0 * (x0[4] + (x0[1] - a) ** 2) + m1 * (x1[4] + (x1[1] - a) ** 2)
            accel.append(a)
            sigma.append(math.sqrt(max(var, 0.0)))
        return Motion((accel[0], accel[1], accel[2]), (sigma[0], sigma[1], sigma[2]), m1, None,
                      self._mean_vel)


class _SlopeFit:
    """Least-squares slope of the velocity over the last window_s, from running sums
    (a plot costs the same however many the window holds)."""

    def __init__(self, window_s: float):
        self.window_s = window_s
        self.samples: deque = deque()
        self._t_ref: float | None = None
        self._sums = [0.0] * 10  # n, Σt, Σt², Σv (3), Σt·v (3), Σ|v_h|; t from _t_ref

    def add(self, t_s: float, vel_mps: Vec, speed_mps: float | None = None):
        """Take a velocity (ENU m/s; speed_mps: its horizontal speed, where known)."""
        if self._t_ref is None:
            self._t_ref = t_s
        if speed_mps is None:
            speed_mps = math.hypot(vel_mps[0], vel_mps[1])
        sample = (t_s, vel_mps, speed_mps)
        samples = self.samples
        samples.append(sample)
        self._sum(sample, 1.0)
        while t_s - samples[0][0] > self.window_s:
            self._sum(samples.popleft(), -1.0)

    def _sum(self, sample, sign: float):
        """Add (sign 1) or take out (-1) a sample (t s, velocity, horizontal speed): the
        sums as one new list (cheaper than ten item updates)."""
        t_s, (vx, vy, vz), speed = sample
        t = t_s - self._t_ref
        st = sign * t
        n, s_t, s_tt, s_x, s_y, s_z, s_tx, s_ty, s_tz, s_speed = self._sums
        self._sums = [n + sign, s_t + st, s_tt + st * t, s_x + sign * vx, s_y + sign * vy,
                      s_z + sign * vz, s_tx + st * vx, s_ty + st * vy, s_tz + st * vz,
                      s_speed + sign * speed]

    def mean_speed_mps(self) -> float:
        """The mean horizontal speed over the window (at least one sample taken)."""
        return self._sums[9] / self._sums[0]

    def fit(self):
        """(slope m/s² per axis, Σ(t - t̄)², mean velocity, mean horizontal speed), or
        None with fewer than 3 samples or no spread in time."""
        n, st, stt, sx, sy, sz, stx, sty, stz, speed = self._sums
        if len(self.samples) < 3:
            return None
        var_t = stt - st * st / n
        if var_t <= 1e-9:
            return None
        slope = ((stx - st * sx / n) / var_t, (sty - st * sy / n) / var_t,
                 (stz - st * sz / n) / var_t)
        return slope, var_t, (sx / n, sy / n, sz / n), speed / n


class WindowFilter:
    """The velocity's least-squares slope over the last WINDOW_S, its speed change let go
    of as soon as the last RECENT_S no longer shows it: a 2 s slope lags the end of an
    acceleration by a second, and carried on it would speed a drone past the speed it
    has settled at. The recent slope only ever shrinks the long one (to its share, in
    [0, 1]), so its noise cannot bend a prediction that the long one does not."""

    def __init__(self):
        self._long = _SlopeFit(WINDOW_S)
        self._recent = _SlopeFit(RECENT_S)
        self._last = STILL
        self._pending: tuple[Vec, float] | None = None  # the last plot's, not yet fitted
        self._cruise: deque = deque()  # (t, recent mean speed), decreasing speeds: a max
        self._courses = _CourseMemory(TURN_MEMORY_S)

    def add(self, t_s: float, vel_mps: Vec, vel_sigma_mps: float):
        """Take a plot's velocity (ENU m/s, its 1-sigma m/s) at t_s; the fit waits for
        `current` (plots come faster than scans read them)."""
        samples = self._long.samples
        if samples and t_s <= samples[-1][0]:
            return
        speed = math.hypot(vel_mps[0], vel_mps[1])
        self._long.add(t_s, vel_mps, speed)
        self._recent.add(t_s, vel_mps, speed)
        self._pending = (vel_mps, vel_sigma_mps)
        self._hold_cruise(t_s, self._recent.mean_speed_mps())
        self._courses.add(t_s, vel_mps, speed)

    def _hold_cruise(self, t_s: float, speed_mps: float):
        """The running maximum of the recent mean speed over CRUISE_S."""
        cruise = self._cruise
        while cruise and cruise[-1][1] <= speed_mps:
            cruise.pop()
        cruise.append((t_s, speed_mps))
        while t_s - cruise[0][0] > CRUISE_S:
            cruise.popleft()

    def current(self) -> Motion | None:
        """The motion as of the last plot taken (None before the first)."""
        if not self._long.samples:
            return None
        if self._pending is not None:
            self._last = self._motion(*self._pending)
            self._pending = None
        return self._last

    def update(self, t_s: float, vel_mps: Vec, vel_sigma_mps: float) -> Motion:
        self.add(t_s, vel_mps, vel_sigma_mps)
        return self.current() or STILL

    def _motion(self, vel_mps: Vec, vel_sigma_mps: float) -> Motion:
        fit = self._long.fit()
        if fit is None:
            return STILL
        accel, var_t, mean_vel, mean_speed = fit
        recent = self._recent.fit()
        turn_share = 1.0
        if recent is not None:
            accel = _let_go(accel, recent[0], vel_mps)
            turn_share = _turn_share(accel, recent[0], vel_mps)
        sigma = vel_sigma_mps / math.sqrt(var_t)
        z2 = (accel[0] * accel[0] + accel[1] * accel[1] + accel[2] * accel[2]) / (sigma * sigma)
        # How far the slope stands out of the noise: chi-square with 3 degrees of freedom.
        p = 1.0 - math.exp(-0.5 * max(z2 - 3.0, 0.0))
        cruise = self._cruise[0][1] if self._cruise else None
        return Motion(accel, (sigma, sigma, sigma), p, mean_speed, mean_vel, cruise,
                      self._courses.turn_rps(), self._courses.turn_rps(before_s=TURN_BEFORE_S),
                      turn_share)


class _CourseMemory:
    """The mean turn rate over the last memory_s: the course change (unwrapped, plot to
    plot) over the time it took; None until the drone has flown at MIN_SPEED_MPS or more
    for most of memory_s (slower, its course means little: the memory starts again)."""

    def __init__(self, memory_s: float):
        self.memory_s = memory_s
        self._turned: deque = deque()  # (t, course turned since the first sample, rad)
        self._course: float | None = None

    def add(self, t_s: float, vel_mps: Vec, speed_mps: float | None = None):
        if speed_mps is None:
            speed_mps = math.hypot(vel_mps[0], vel_mps[1])
        if speed_mps < MIN_SPEED_MPS:
            self._turned.clear()
            self._course = None
            return
        course = math.atan2(vel_mps[1], vel_mps[0])
        turned = 0.0
        if self._course is not None and self._turned:
            step = angle_between(course, self._course)
            turned = self._turned[-1][1] + step
        self._course = course
        self._turned.append((t_s, turned))
        while t_s - self._turned[0][0] > self.memory_s:
            self._turned.popleft()

    def turn_rps(self, before_s: float = 0.0) -> float | None:
        """The mean turn rate (rad/s, counterclockwise) over the memory, or over its part
        older than before_s (s); None while that part spans less than 3/4 of it."""
        if len(self._turned) < 2:
            return None
        t0, a0 = self._turned[0]
        t1, a1 = self._turned[-1]
        if before_s > 0:  # the last sample at least before_s old (times increase)
            k = bisect.bisect_right(self._turned, t1 - before_s, key=_time_of)
            t1, a1 = self._turned[k - 1] if k else (t0, a0)
        if t1 - t0 < 0.75 * (self.memory_s - before_s):
            return None
        return (a1 - a0) / (t1 - t0)


def _time_of(sample: tuple[float, float]) -> float:
    return sample[0]


def _share(long: float, recent: float) -> float:
    return min(max(recent / long, 0.0), 1.0) if long else 1.0


def _let_go(accel: Vec, recent: Vec, vel_mps: Vec) -> Vec:
    """The long slope with its speed change (along the track, and vertically) shrunk to
    the share the recent slope still shows. The turn (across the track) is kept: a
    circle flown through waypoints turns at each corner and not between them, and it is
    the long window's average that is the circle's turn rate."""
    ae, an, az = accel
    az *= _share(az, recent[2])
    speed = math.hypot(vel_mps[0], vel_mps[1])
    if speed < MIN_SPEED_MPS:  # no track to split along: the horizontal as a whole
        size2 = ae * ae + an * an
        share = _share(size2, ae * recent[0] + an * recent[1]) if size2 else 1.0
        return ae * share, an * share, az
    ue, un = vel_mps[0] / speed, vel_mps[1] / speed
    along = ae * ue + an * un
    cut = along * (1.0 - _share(along, recent[0] * ue + recent[1] * un))
    return ae - cut * ue, an - cut * un, az


def _turn_share(accel: Vec, recent: Vec, vel_mps: Vec) -> float:
    """The share (in [0, 1]) of the long slope's turn (its acceleration across the
    track) that the recent slope still shows: about 1 while the drone turns, 0 once it
    flies straight again. The long slope is kept (see _let_go); the motion model
    decides where this share counts (a lone turn, not a circle)."""
    speed = math.hypot(vel_mps[0], vel_mps[1])
    if speed < MIN_SPEED_MPS:
        return 1.0
    ne, nn = -vel_mps[1] / speed, vel_mps[0] / speed  # across the track, to the left
    return _share(accel[0] * ne + accel[1] * nn, recent[0] * ne + recent[1] * nn)


def make_motion_filter(kind: str):
    if kind == "imm":
        return ImmFilter()
    if kind == "window":
        return WindowFilter()
    raise ValueError(f"motion estimator must be one of {ESTIMATORS}, got {kind!r}")
