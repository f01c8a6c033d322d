"""A warning up is not lowered while its two drones still close on each other (issue 18:
a warning that drops while the drones converge is worse than a late one), and is
lowered as usual once they no longer do, or when all that is left is GPS noise; and
is not lowered while the predicted closest approach is near, ahead and fast enough
coming, though they close slowly now."""

import logging
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from alerts import hold
from alerts.hold import CLOSING_MPS
from daemon import scan
from daemon.mav.decode import decode
from daemon.model.em import Ellipsoid
from daemon.model.pipeline import PairPrediction
from daemon.scan import ScanLoop
from tests.flown import config
from tests.mavlink_fixtures import gpi

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))

import alerting_study  # noqa: E402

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
                if e.change == "updated":
                    continue  # the advice changed (daemon.guidance), not the warning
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


def _prediction(t_cpa_s, cpa_horizontal_m, cpa_vertical_m=0.0):
    return PairPrediction(False, math.nan, math.nan, t_cpa_s, cpa_horizontal_m, cpa_vertical_m)


@pytest.mark.parametrize("now_m, prediction, holds", [
    (12.0, _prediction(4.0, 7.0), True),  # 5 m closer in 4 s, to 7 m: held
    (12.0, _prediction(4.0, 11.0), False),  # to 11 m: more than twice the 5 m volume
    (12.0, _prediction(8.0, 9.0), False),  # 3 m in 8 s: slower than CLOSING_MPS
    (10.1, _prediction(0.5, 9.8), False),  # 0.3 m sooner: two hovering drones' GPS noise
    (9.5, _prediction(0.0, 9.5), False),  # the closest approach is now: nothing ahead
    (9.0, _prediction(math.nan, math.nan), False),
])
def test_a_warning_holds_while_the_predicted_closest_approach_is_near_and_ahead(
        now_m, prediction, holds):
    """The second hold (issue 18): drones on curves close slowly now where their paths
    pause (two circles crossing), then close fast: a warning up holds while the predicted
    closest approach is ahead, within twice the volume and that much closer on average
    at CLOSING_MPS or more; not for GPS noise nor once the approach is past."""
    size_h, up_scale = scan._scales(Ellipsoid(5.0, 2.0))
    assert hold.near_ahead((now_m, 0.0, 0.0), prediction.t_cpa_s, prediction.cpa_horizontal_m,
                           prediction.cpa_vertical_m, size_h, up_scale) is holds


def test_a_warning_is_not_lowered_between_two_circles_crossing_where_their_distance_pauses():
    """The study's circle-crossing encounter 56 (a conflict; default model, mission not
    read): the warning raised at 22.25 s was lowered at 24.5 s, the drones 16 m apart
    closing at 0.1 m/s (the first hold needs CLOSING_MPS), and raised again at 25.5 s.
    The paths predicted then close at about 1 m/s to within the volume: now held."""
    logging.disable(logging.WARNING)
    try:
        setting = dict(alerting_study.DEFAULTS,
                       **alerting_study.model_setting("manoeuvre+intent"))
        for k, (enc, noise_rng) in enumerate(
                alerting_study.class_encounters("circle-crossing", 57, 2026)):
            if k == 56:
                first = alerting_study.fly(enc, setting, noise_rng)
    finally:
        logging.disable(logging.NOTSET)
    truth = alerting_study.flown_truth(enc)
    assert truth["conflict"]
    raised = [r for r, _ in first["warnings_s"] if r < truth["t_cpa"]]
    assert len(raised) == 1 and raised[0] < truth["t_entry"], first["warnings_s"]
    assert first["rewarned_s"] == []
