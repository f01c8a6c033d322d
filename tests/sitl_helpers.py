"""For tests that fly real ArduCopter (and PX4) SITL: find it or say how to get it, and
run several `python -m sitl_scenarios run ... --vehicles ardupilot` flights at once (a
flight with --vehicles px4 or mixed one at a time: PX4 SITL's ports are fixed)."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from sitl_scenarios.ardupilot import NoSitl, find_arducopter, find_router
from sitl_scenarios.px4 import find_px4

ROOT = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
PARALLEL = 4  # flights at once: at most 8 autopilots and 4 runners on 2 cores (CI time)


def _found(find) -> tuple[str | None, str | None]:
    try:
        return find(), None
    except NoSitl as exc:
        return None, str(exc)


ARDUCOPTER, NO_ARDUCOPTER = _found(find_arducopter)
ROUTER, NO_ROUTER = _found(find_router)
PX4, NO_PX4 = _found(find_px4)

needs_sitl = pytest.mark.skipif(ARDUCOPTER is None, reason=f"needs ArduCopter SITL: "
                                f"{NO_ARDUCOPTER}; or set $ARDUPILOT_SITL")
needs_router = pytest.mark.skipif(ROUTER is None, reason=f"needs mavlink-routerd: {NO_ROUTER}")
needs_px4 = pytest.mark.skipif(PX4 is None, reason=f"needs PX4 SITL: {NO_PX4}; or set "
                               "$PX4_SITL_DIR")


NO_AUTOPILOT = "no autopilot heard on udp port"  # sitl_scenarios.runner's ground station
# A ground station that could not set off (sitl_scenarios.ground_station.retry gave up):
# the flight says nothing of the daemon, and is flown once more.
SET_OFF_FAILED = (NO_AUTOPILOT, ": arm failed", ": mission start failed")


def set_off_failure(stderr: str) -> str | None:
    """Which of SET_OFF_FAILED a flight's stderr shows, None if none."""
    return next((f for f in SET_OFF_FAILED if f in stderr), None)


class Flights:
    """Flights by name, run as subprocesses at most PARALLEL at a time, started
    together; `result(name)` waits for one and returns (exit code, stdout, result)."""

    def __init__(self, plans: dict[str, list[str]], out_dir: Path, timeout_s: float = 420,
                 parallel: int = PARALLEL):
        self.plans = plans
        self.out_dir = out_dir
        self.timeout_s = timeout_s
        self.done = {name: threading.Event() for name in plans}
        self.outcome: dict[str, tuple] = {}
        self._slots = threading.Semaphore(parallel)
        self._px4 = threading.Lock()  # one PX4 flight at a time
        self._procs: list[subprocess.Popen] = []
        self._stopped = threading.Event()
        self._launch = threading.Lock()  # a flight starts wholly before stop() or not at all

    def start(self):
        for name in self.plans:
            threading.Thread(target=self._fly, args=(name,), daemon=True).start()
        return self

    def _fly(self, name: str):
        plan = self.plans[name]
        vehicles = plan[plan.index("--vehicles") + 1] if "--vehicles" in plan else "ardupilot"
        px4 = self._px4 if vehicles in ("px4", "mixed") else contextlib.nullcontext()
        with px4, self._slots:
            record = self.out_dir / name
            result_file = self.out_dir / f"{name}.json"
            cmd = [sys.executable, "-m", "sitl_scenarios", "run", *plan,
                   *(() if "--vehicles" in plan else ("--vehicles", "ardupilot")), "--check",
                   "--record", str(record), "--result", str(result_file)]
            for attempt in range(2):
                with self._launch:
                    if self._stopped.is_set():  # torn down while it waited its turn
                        self.outcome[name] = (None, "not flown: the flights were stopped", None)
                        self.done[name].set()
                        return
                    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                            stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT)
                    self._procs.append(proc)
                try:
                    out, err = proc.communicate(timeout=self.timeout_s)
                except subprocess.TimeoutExpired:
                    proc.terminate()  # the runner stops its autopilots on SIGTERM
                    out, err = proc.communicate()
                # A ground station that never heard its autopilot, or could not arm it
                # or start its mission, flew nothing (MAVSDK's discovery missed it, or a
                # loaded machine held its acks: seen in CI runs of 14 sim flights): once more.
                failed = set_off_failure(err)
                if proc.returncode == 0 or failed is None or attempt:
                    break
                print(f"{name}: {failed.strip(': ')}; flying it once more", file=sys.stderr)
            result = json.loads(result_file.read_text()) if result_file.exists() else None
            self.outcome[name] = (proc.returncode, out + err[-4000:], result)
            self.done[name].set()

    def result(self, name: str):
        assert self.done[name].wait(self.timeout_s * 3), f"flight {name} never finished"
        return self.outcome[name]

    def stop(self):
        """Stop the flights under way, and start no more (a test run that asked for a
        few of the flights only: those still waiting would fly on past its end)."""
        with self._launch:
            self._stopped.set()
            procs = list(self._procs)
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
