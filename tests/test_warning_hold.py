"""A warning up is not lowered while its two drones still close on each other (issue 18:
a warning that drops while the drones converge is worse than a late one), and is
lowered as usual once they no longer do, or when all that is left is GPS noise."""

import numpy as np

from daemon.mav.decode import decode
from daemon.scan import CLOSING_MPS, ScanLoop
from tests.flown import config
from tests.mavlink_fixtures import gpi

T0_S = 0.25


def warning_spans(b_velocity, seconds: float = 14.0, seed: int = 3):
    """Drone a hovers at the origin; b starts 40 m west of it at 6 m height and flies
    at b_velocity(t) (ENU m/s; positions integrated at 10 Hz; 0.05 m/s of noise on
    both drones' reported velocities). Returns each warning's (raised s, lowered s or
    None), with the constant-velocity model (the paper's: no curve to bend away)."""
    loop = ScanLoop(["a", "b"], config("constant-velocity"))
    rng = np.random.default_rng(seed)
    pos_b = np.array([-40.0, 0.0, 6.0])
    spans: list[list] = []
    next_scan_s = T0_S
    for k in range(int(seconds * 10)):
        t = k * 0.1
        vel_b = np.asarray(b_velocity(t), dtype=float)
        for name, pos, vel in (("a", np.array([0.0, 0.0, 6.0]), np.zeros(3)),
                               ("b", pos_b, vel_b)):
            noisy = tuple(vel + rng.normal(0.0, 0.05, 3))
            loop.feed(name, decode(gpi(1000 * t + 1000, *pos, vel_enu=noisy)), t + 0.05)
        pos_b = pos_b + 0.1 * vel_b
        while next_scan_s <= t + 0.1 + 1e-9:
            for e in loop.scan(next_scan_s + 0.05).events:
                if e.event == "alert" and e.level == "warning":
                    spans.append([e.time_s - 0.05, None])
                elif spans and spans[-1][1] is None and (
                        e.event == "clear" or (e.event == "alert" and e.level != "warning")):
                    spans[-1][1] = e.time_s - 0.05
            next_scan_s += T0_S
    return [tuple(s) for s in spans]


def test_a_warning_holds_while_the_drones_still_close_after_a_sidestep():
    """b flies straight at a, then at 4 s turns off its collision course: it now passes
    8 m abeam (outside the 5 m volume: no prediction calls for a warning any more) but
    still closes on a at 4.6 m/s until about 7.6 s. The warning raised on the collision
    course stays up all that while, and is lowered after it (hold_s later)."""
    spans = warning_spans(lambda t: (5.0, 0.0, 0.0) if t < 4.0 else (4.6, 2.0, 0.0))
    assert len(spans) == 1, spans
    raised, lowered = spans[0]
    assert raised < 4.0
    assert lowered is not None and lowered > 7.5  # not lowered before the closest approach
    assert lowered < 7.6 + 2.0 + 1.0  # ... and soon after it (hold_s 2 s, scans, noise)


def test_a_warning_is_lowered_when_the_drones_hold_apart_despite_gps_noise():
    """b flies at a and stops 10 m short at 6 s, then hovers; both drones' velocities
    carry noise well below CLOSING_MPS: the warning is lowered hold_s after the stop, as
    before this rule (noise never keeps it up)."""
    assert CLOSING_MPS >= 5 * 0.05 * 2 ** 0.5  # the noise is far below the closing rate
    spans = warning_spans(lambda t: (5.0, 0.0, 0.0) if t < 6.0 else (0.0, 0.0, 0.0))
    assert len(spans) == 1, spans
    raised, lowered = spans[0]
    assert raised < 6.0
    assert lowered is not None and lowered <= 6.0 + 2.0 + 1.0
