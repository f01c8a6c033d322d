"""Replay's scans in batches: begun at their time as the tlogs are read, finished
together, the pairs of many scans predicted in one call (pipeline.predict_scans: the same
numbers as each scan's own). Live, nothing waits for a batch: the service scans one at a
time (ScanLoop.scan).
"""

from __future__ import annotations

from daemon.model import motion_models, paths, pipeline
from daemon.scan import ScanLoop, ScanPrediction, ScanStart
from daemon.tracking.observations import FenceReport, PlanReport

DEFERRED_SCANS = 256  # scans replay predicts in one call (DeferredScans)
LOOP_INPUT = (FenceReport, PlanReport)  # input the scan loop keeps, not (only) its tracker


def batches(loop: ScanLoop) -> bool:
    """Whether the loop's scans are predicted together: not when drawing paths (which a
    scan draws as it predicts), with margins or areas (whose look-aheads are each pair's
    own) or with constant velocity (straight lines, predicted on plain floats)."""
    return not (loop.motion == "constant-velocity" or loop.draw_paths
                or loop.areas or loop.config.margins.enabled)


def predict_scans(loop: ScanLoop, begun: list[ScanStart]) -> list[ScanPrediction | None]:
    """The motion model's paths and the pair pipeline's outlooks of several begun scans
    at once, or None for a scan finish_scan must predict itself: all of them unless the
    loop `batches`."""
    if not batches(loop):
        return [None] * len(begun)
    mc = loop.config.model
    chosen = [k for k, b in enumerate(begun) if len(b.predicted) >= 2]
    out: list[ScanPrediction | None] = [None] * len(begun)
    if not chosen:
        return out
    tracks = [t for k in chosen for t in begun[k].predicted]
    made, _ = motion_models.drone_paths(tracks, loop.motion, mc.manoeuvre_s, mc.brake_mps2,
                                        loop.looks.warning_s)
    sizes = [len(begun[k].predicted) for k in chosen]
    outlooks = pipeline.predict_scans([t.pos_m for t in tracks], [t.vel_mps for t in tracks],
                                      made, sizes, loop.volume, loop.looks)
    bent, lo = paths.bent_rows(made), 0
    for k, size, scan_outlooks in zip(chosen, sizes, outlooks):
        out[k] = ScanPrediction(scan_outlooks, made, slice(lo, lo + size),
                                not any(bent[lo:lo + size]))
        lo += size
    return out


class DeferredScans:
    """A ScanLoop's scans begun at their time and finished in batches, their pairs
    predicted in one call (`predict`, predict_scans): replay's, where nothing waits on a
    scan's result. Results come out in scan order, to emit(ScanResult), at the latest
    at flush(); input the loop keeps itself (a fence, a mission: LOOP_INPUT) finishes
    every begun scan first, as each was finished before it came."""

    def __init__(self, loop: ScanLoop, emit, size: int = DEFERRED_SCANS):
        self.loop, self.emit, self.size = loop, emit, size
        self.begun: list[ScanStart] = []
        self.predict = lambda begun: predict_scans(self.loop, begun)

    def feed(self, name: str, obs, arrival_s: float) -> str | None:
        """ScanLoop.feed, after the begun scans where the input is not the tracker's."""
        if type(obs) in LOOP_INPUT:
            self.flush()
        return self.loop.feed(name, obs, arrival_s)

    def scan(self, now_s: float):
        """Begin the scan of now_s (finished with its batch; at once where the loop does
        not predict scans in batches: a paced replay shows each scan as it comes)."""
        self.begun.append(self.loop.begin_scan(now_s))
        if len(self.begun) >= self.size or not batches(self.loop):
            self.flush()

    def flush(self):
        """Finish every begun scan."""
        begun, self.begun = self.begun, []
        for start, predicted in zip(begun, self.predict(begun)):
            self.emit(self.loop.finish_scan(start, predicted))
