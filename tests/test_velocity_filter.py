"""The filtered estimator (daemon.tracking.velocity) on the two kinds of position it gets:
an autopilot's EKF output, smooth from plot to plot but off by up to its stated accuracy,
with a reported velocity that disagrees with it for seconds at a time (PX4); and positions
that scatter (GPS noise put into the telemetry). ENU m, m/s; 10 Hz plots."""

import math

import numpy as np

from daemon.tracking.velocity import FilteredEstimator

RATE_HZ = 10.0


def run(positions, velocities, pos_sigma_m=(0.9, 0.9, 1.78), vel_sigma_mps=0.4):
    est = FilteredEstimator(accel_sigma_mps2=5.0)
    out = []
    for k, (p, v) in enumerate(zip(positions, velocities)):
        e = est.update(k / RATE_HZ, tuple(p), tuple(v), pos_sigma_m=pos_sigma_m,
                       vel_sigma_mps=vel_sigma_mps)
        out.append(e.pos_m)
    return np.array(out)


def test_smooth_positions_are_followed_when_the_reported_velocity_disagrees():
    """Found on PX4 SITL: its GLOBAL_POSITION_INT climbs while its vz says it sinks at
    0.1 m/s, and v_acc says 1.78 m. Taken as each plot's own noise, the filter followed the
    velocity and was 1.3 m under the drone's reported height within a minute; the alert
    texts said 4 m below where the ground stations showed 2.8 m."""
    t = np.arange(0.0, 60.0, 1 / RATE_HZ)
    up = 5.0 + 0.08 * t  # a slow climb, as reported position...
    vz = np.full_like(t, -0.1)  # ...and the velocity that disagrees with it
    east = 4.0 * t + 0.3 * np.sin(t / 3.0)  # along track: a velocity off by up to 0.1 m/s
    ve = np.full_like(t, 4.0)
    pos = np.stack([east, np.zeros_like(t), up], axis=1)
    vel = np.stack([ve, np.zeros_like(t), vz], axis=1)
    got = run(pos, vel)
    settled = t > 10.0  # the plots' scatter is learnt over about 5 s
    assert np.max(np.abs(got[settled] - pos[settled])) < 0.1  # 0.79 m before
    assert np.max(np.abs(got - pos)) < 0.5


def test_scattered_positions_are_still_smoothed():
    """GPS noise of 0.5 m on each plot, the reported velocity right: the estimate is
    nearer the true path than the plots are."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 60.0, 1 / RATE_HZ)
    truth = np.stack([3.0 * t, 1.0 * t, np.full_like(t, 10.0)], axis=1)
    plots = truth + rng.normal(0.0, 0.5, truth.shape)
    vel = np.tile([3.0, 1.0, 0.0], (len(t), 1)) + rng.normal(0.0, 0.1, truth.shape)
    got = run(plots, vel, pos_sigma_m=(1.0, 1.0, 1.5), vel_sigma_mps=0.3)
    later = t > 5.0

    def rms(x):
        return math.sqrt(float(np.mean(np.sum((x[later] - truth[later]) ** 2, axis=1))))

    assert rms(got) < 0.5 * rms(plots)
