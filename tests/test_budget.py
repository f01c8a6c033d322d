"""The live scan's budget ([scan] budget_share of t0): scans that take too long predict
with constant velocity (warning no later, and much cheaper) instead of falling behind
t0, logged once; the model comes back when a probe scan fits again. Replay never
degrades."""

import logging

from daemon.config import config_from_dict
from daemon.service import budget as budget_mod
from daemon.service.budget import ScanBudget
from daemon.service.live import Service
from tests.flown import approach_to_a_stop, config, fly


def test_three_scans_over_the_budget_degrade_and_a_probe_that_fits_restores_the_model(caplog):
    b = ScanBudget(interval_s=0.25, share=0.8)  # 200 ms
    caplog.set_level(logging.DEBUG, "uav_stca.service")
    over = budget_mod.OVER_IN_A_ROW
    for cost_s in [0.3] * (over - 1) + [0.1] + [0.3] * (over - 1):  # a fit in between
        b.after_scan(cost_s)
    assert not b.degraded
    b.after_scan(0.3)
    assert b.degraded and b.times_degraded == 1
    probes = 0
    for _ in range(2 * budget_mod.PROBE_EVERY):
        probing = b.probing()
        probes += probing
        b.after_scan(0.3 if probing else 0.02, probing)  # the model still too slow
    assert b.degraded and probes == 2
    assert b.degraded_scans == 2 * budget_mod.PROBE_EVERY - 2
    while not b.probing():
        b.after_scan(0.02)
    b.after_scan(0.1, probed=True)  # fits (under 0.8 of the budget)
    assert not b.degraded
    for _ in range(budget_mod.OVER_IN_A_ROW):
        b.after_scan(0.25)
    assert b.degraded and b.times_degraded == 2
    warned = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warned) == 1 and "over their budget of 200 ms" in warned[0].getMessage()
    assert "constant velocity" in warned[0].getMessage()


def test_a_probe_just_over_the_fitting_share_stays_degraded():
    b = ScanBudget(interval_s=0.1, share=0.5)  # 50 ms; fits under 40 ms
    for _ in range(budget_mod.OVER_IN_A_ROW):
        b.after_scan(0.06)
    while not b.probing():
        b.after_scan(0.001)
    b.after_scan(0.041, probed=True)
    assert b.degraded


def test_a_degraded_scan_loop_predicts_with_constant_velocity():
    """A drone stopping 9 m short by plan: the model is quiet, the degraded loop warns
    as constant velocity does (earlier, never later)."""
    drones = approach_to_a_stop(9.0)
    assert fly(drones, config("manoeuvre+intent"), 30.0)[0] is None
    cv = fly(drones, config("constant-velocity"), 30.0)[0]
    degraded = fly(drones, config("manoeuvre+intent"), 30.0, degraded=True)[0]
    assert cv is not None and degraded == cv


def test_the_service_degrades_its_slow_scans_and_says_so_in_its_summary(caplog):
    doc = {"drones": [{"name": "a", "url": "udpin:127.0.0.1:14901"},
                      {"name": "b", "url": "udpin:127.0.0.1:14902"}],
           "scan": {"interval_s": 0.1, "budget_share": 0.5}}
    service = Service(config_from_dict(doc))
    clock = iter(x * 0.06 for x in range(1000))  # every scan costs 60 ms: over 50 ms
    service.scan_timer = lambda: next(clock)
    caplog.set_level(logging.WARNING, "uav_stca.service")
    for _ in range(budget_mod.OVER_IN_A_ROW):
        assert not service.loop.degraded
        service._scan()
    for _ in range(5):
        service._scan()
        assert service.loop.degraded
    assert service.summary()["degraded_scans"] == 5
    assert sum("over their budget of 50 ms" in r.getMessage() for r in caplog.records) == 1


def test_budget_share_out_of_range_is_refused_naming_the_key():
    import pytest

    with pytest.raises(Exception, match=r"\[scan\] budget_share"):
        config_from_dict({"scan": {"budget_share": 1.5}})
