"""Real PX4 SITL autopilots (PX4's built-in SIH quadrotor) for `--vehicles px4` and `mixed`.

Test tools, not part of the product: the bundle is found (`--px4-dir`, $PX4_SITL_DIR,
../shared/sitl/px4), never shipped. A `Px4Autopilot` is one PX4 process with its own
instance number, working directory (parameters, dataman) and home. Facts this module
relies on, measured on the bundle (../shared/sitl/px4/README.md):

- instance N is sysid N + 1: a scenario drone's sysid fixes its instance;
- instance N's GCS link binds UDP 18570 + N and sends to 14550 until a ground station
  talks to it (then only to that ground station: the first sender wins); its API
  (onboard) link binds 14580 + N and sends to 14540 + N from start; both forward what
  they receive to the other links (`-f`);
- these ports, and the px4-sock-N / px4_lock-N files in the temp folder, are fixed: one
  run of instance N at a time on a host;
- arming is refused until the health checks pass, about 4-5 s after start; stop with
  SIGINT.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import time
from pathlib import Path

from sitl_scenarios.ardupilot import (
    SHARED_SITL,
    Home,
    NoSitl,
    SitlProcess,
    _die_with_parent,
    _udp_free,
)

log = logging.getLogger("uav_stca.px4")

GCS_LINK_BASE, API_LINK_BASE, API_REMOTE_BASE = 18570, 14580, 14540
MAX_INSTANCE = 9  # 14540 + N collides with the 14549 PX4 uses above 9
HOW = ("a PX4 SITL bundle with the SIH quadrotor (run-sih.sh, bin/px4, etc/), as "
       "../shared/sitl/px4 holds: build PX4-Autopilot's px4_sitl_sih target (see that "
       "bundle's README.md)")


def find_px4(given: str | None = None) -> Path:
    """The PX4 SITL bundle: --px4-dir, $PX4_SITL_DIR, then ../shared/sitl/px4."""
    candidates = [given] if given else [os.environ.get("PX4_SITL_DIR")] + [
        str(d / "px4") for d in SHARED_SITL]
    for c in candidates:
        if c and (Path(c) / "run-sih.sh").is_file() and (Path(c) / "bin" / "px4").is_file():
            return Path(c).resolve()
    where = f"{given} holds no run-sih.sh and bin/px4" if given else (
        "none given with --px4-dir or $PX4_SITL_DIR, none in ../shared/sitl/px4")
    raise NoSitl(f"no PX4 SITL: {where}; {HOW}")


def runnable(bundle: Path, view: Path) -> Path:
    """The bundle, or where its bin/px4-<module> client links were copied as plain files
    (a copy that does not keep symbolic links, as ../shared is laid out here: each holds
    the text "px4" and cannot be run), a view of it in `view` with the links made again;
    its px4, etc/ and run-sih.sh stay the bundle's (linked, not copied)."""
    probe = bundle / "bin" / "px4-param"
    if probe.is_symlink() or not probe.exists() or os.access(probe, os.X_OK):
        return bundle
    (view / "bin").mkdir(parents=True, exist_ok=True)
    for entry in (bundle / "bin").iterdir():
        link = view / "bin" / entry.name
        if link.is_symlink() or link.exists():
            continue
        flattened = entry.name.startswith("px4-") and entry.name != "px4-alias.sh"
        link.symlink_to("px4" if flattened else entry.resolve())
    for name in ("etc", "run-sih.sh"):
        if not (view / name).is_symlink():
            (view / name).symlink_to((bundle / name).resolve())
    return view


def instance_for(sysid: int) -> int:
    """PX4 SITL's instance for a sysid (instance N is sysid N + 1)."""
    if not 1 <= sysid <= MAX_INSTANCE + 1:
        raise ValueError(f"a PX4 SITL drone's sysid must be 1..{MAX_INSTANCE + 1} (instance "
                         f"N is sysid N + 1), got {sysid}")
    return sysid - 1


class Px4Autopilot(SitlProcess):
    """One PX4 SIH process. `start()`, `stop()` (SIGINT), `kill()` (SIGKILL, a crash);
    a restart keeps its parameters (the same working directory)."""

    kind = "px4"

    def __init__(self, bundle: Path, sysid: int, home: Home, workdir: Path, name: str = ""):
        self.bundle = Path(bundle)
        self.sysid = sysid
        self.instance = instance_for(sysid)
        self.home = home
        self.name = name or f"sysid{sysid}"
        self.workdir = Path(workdir)
        self.proc: subprocess.Popen | None = None
        self.starts = 0

    @property
    def gcs_port(self) -> int:
        return GCS_LINK_BASE + self.instance

    @property
    def api_port(self) -> int:
        return API_LINK_BASE + self.instance

    @property
    def api_remote_port(self) -> int:
        """Where the API link sends (a companion listens here)."""
        return API_REMOTE_BASE + self.instance

    def ports_free(self) -> bool:
        """Whether the ports PX4 binds are free (the API link's remote port is the
        listener's: the daemon's, across a restart)."""
        return all(_udp_free(p) for p in (self.gcs_port, self.api_port))

    def start(self, timeout_s: float = 15.0) -> Px4Autopilot:
        if not self.ports_free():
            raise RuntimeError(f"{self.name}: PX4 instance {self.instance}'s ports "
                               f"({self.gcs_port}, {self.api_port}) are in use: another PX4 "
                               "SITL (or program) holds them")
        self.workdir.mkdir(parents=True, exist_ok=True)
        env = dict(os.environ, PX4_SIH_WORKDIR=str(self.workdir),
                   PX4_HOME_LAT=f"{self.home.lat_deg:.7f}",
                   PX4_HOME_LON=f"{self.home.lon_deg:.7f}",
                   PX4_HOME_ALT=f"{self.home.alt_msl_m:.2f}", PX4_PARAM_SDLOG_MODE="-1")
        if self.starts == 0:
            env["PX4_SIH_CLEAN"] = "1"
        out = open(self.workdir / f"px4-{self.instance}.log", "ab")
        bundle = runnable(self.bundle, self.workdir / "bundle")
        self.proc = subprocess.Popen(["sh", str(bundle / "run-sih.sh"), str(self.instance)],
                                     cwd=self.workdir, env=env, stdout=out,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True, preexec_fn=_die_with_parent)
        out.close()
        self.starts += 1
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:  # until its GCS link is bound
            if self.proc.poll() is not None:
                raise RuntimeError(f"{self.name}: PX4 exited at start ({self.proc.returncode}); "
                                   f"see {self.workdir}/px4-{self.instance}.log")
            if not _udp_free(self.gcs_port):
                log.info("%s: PX4 instance %d up (GCS link udp %d, API link udp %d)", self.name,
                         self.instance, self.gcs_port, self.api_port)
                return self
            time.sleep(0.05)
        raise RuntimeError(f"{self.name}: PX4 did not bind {self.gcs_port}")

    def stop(self):
        self._signal(signal.SIGINT, 10.0)

    def kill(self):
        """The autopilot dies at once, mid-flight."""
        self._signal(signal.SIGKILL, 5.0)
