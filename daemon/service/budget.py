"""The live scan's time budget: when scans take longer than their share of t0, predict
with constant velocity (much cheaper, and it warns no later) rather than fall behind.

Pure bookkeeping over the costs the service measures (time is passed in): replay never
degrades, so its answers do not depend on the machine.
"""

from __future__ import annotations

import logging

log = logging.getLogger("uav_stca.service")

OVER_IN_A_ROW = 5  # scans over the budget in a row before degrading (a few slow ones are a
# hiccup: a busy host descheduling the daemon; a site too big for it is over every scan)
PROBE_EVERY = 40  # while degraded, one scan in this many tries the model again
FITS_SHARE = 0.8  # ... and the model is back when that scan takes under this share of it


class ScanBudget:
    """Decides, scan by scan, whether the next one predicts with the configured model or
    degrades to constant velocity. `degraded` is the answer for the next scan; after
    each scan, `after_scan(cost_s, probing)` with what it cost and whether it was a
    probe of the model."""

    def __init__(self, interval_s: float, share: float):
        self.budget_s = interval_s * share
        self.degraded = False
        self.degraded_scans = 0  # scans predicted with constant velocity
        self.times_degraded = 0
        self._over = 0
        self._since_probe = 0
        self._told = False

    def probing(self) -> bool:
        """Whether the next scan, while degraded, tries the model again."""
        return self.degraded and self._since_probe + 1 >= PROBE_EVERY

    def after_scan(self, cost_s: float, probed: bool = False) -> None:
        if self.degraded and not probed:
            self.degraded_scans += 1
            self._since_probe += 1
            return
        if probed:
            self._since_probe = 0
            if cost_s <= FITS_SHARE * self.budget_s:
                self.degraded, self._over = False, 0
                log.info("scans fit their budget again (%.0f ms of %.0f ms): predicting with "
                         "the configured model", cost_s * 1e3, self.budget_s * 1e3)
            return
        self._over = self._over + 1 if cost_s > self.budget_s else 0
        if self._over >= OVER_IN_A_ROW:
            self.degraded, self._since_probe = True, 0
            self.times_degraded += 1
            level = logging.DEBUG if self._told else logging.WARNING
            self._told = True
            log.log(level, "scans take %.0f ms, over their budget of %.0f ms ([scan] "
                    "budget_share of t0): predicting with constant velocity (earlier, more "
                    "warnings) until the model fits again", cost_s * 1e3, self.budget_s * 1e3)
