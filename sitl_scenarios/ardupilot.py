"""Real ArduCopter SITL autopilots (and mavlink-routerd) for `--vehicles ardupilot`.

Test tools, not part of the product: the binaries are found, never shipped. An
`Autopilot` is one SITL process: its own instance number (which fixes its TCP
ports), sysid, working directory (eeprom.bin keeps its parameters across a
restart, as on a real drone) and home. Facts this module relies on, measured on
ArduPilot 4.5.5 SITL (../shared/sitl/README.md):

- instance N serves SERIAL0 on TCP 5760 + 10·N, SERIAL1 on 5762 + 10·N;
- it waits for a connection on SERIAL0 before its flight code starts;
- it streams nothing but HEARTBEAT until a ground station asks for rates.
"""

from __future__ import annotations

import logging
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

log = logging.getLogger("uav_stca.sitl")

HERE = Path(__file__).resolve().parent
SHARED_SITL = (HERE.parent.parent / "shared" / "sitl", Path.cwd().parent / "shared" / "sitl")
SERIAL0_BASE, SERIAL1_BASE, SERIAL2_BASE, RC_IN_BASE = 5760, 5762, 5763, 5501
INSTANCE_RANGE = range(1, 60)

BUILD_ARDUPILOT = ("build one from ArduPilot's source: `git clone --recursive "
                   "https://github.com/ArduPilot/ardupilot && cd ardupilot && "
                   "./waf configure --board sitl && ./waf copter` (the binary is "
                   "build/sitl/bin/arducopter)")


class NoSitl(Exception):
    """The requested SITL (or router) is not installed here; the message says what to do."""


def find_tool(name: str, given: str | None, env: str, how: str, flag: str) -> str:
    """A test tool's binary: given path (flag), $ENV, ../shared/sitl/NAME, then PATH."""
    candidates = [given, os.environ.get(env)]
    candidates += [str(d / name) for d in SHARED_SITL]
    candidates.append(shutil.which(name))
    if given:  # an explicit path that does not exist is an error, not a fallback
        candidates = [given]
    for path in candidates:
        if path and Path(path).is_file() and os.access(path, os.X_OK):
            return path
    where = f"{given} does not exist or is not executable" if given else (
        f"none given with {flag} or ${env}, none in ../shared/sitl/, none on PATH")
    raise NoSitl(f"no {name} binary: {where}; {how}")


def find_arducopter(given: str | None = None) -> str:
    return find_tool("arducopter", given, "ARDUPILOT_SITL", BUILD_ARDUPILOT, "--sitl-binary")


def find_router(given: str | None = None) -> str:
    return find_tool("mavlink-routerd", given, "MAVLINK_ROUTERD",
                     "build it from https://github.com/mavlink-router/mavlink-router "
                     "(`meson setup build && ninja -C build`)", "--router-binary")


def default_params() -> str | None:
    """ArduPilot's own SITL copter defaults (copter.parm) beside the binary, if present."""
    for d in SHARED_SITL:
        if (d / "copter.parm").is_file():
            return str(d / "copter.parm")
    return None


def _die_with_parent():  # pragma: no cover - runs in the child before exec
    """Linux: the child gets SIGTERM when the process that started it dies, so a runner
    killed by a timeout leaves no autopilot behind."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _tcp_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("0.0.0.0", port))
            return True
        except OSError:
            return False


def _udp_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("0.0.0.0", port))
            return True
        except OSError:
            return False


def free_instances(n: int, start: int | None = None) -> list[int]:
    """n SITL instance numbers whose ports are free now (several runs may share a host)."""
    first = start if start is not None else 1 + (os.getpid() % 20) * 2
    order = [i for i in INSTANCE_RANGE if i >= first] + [i for i in INSTANCE_RANGE if i < first]
    found = []
    for i in order:
        base = 10 * i
        if (all(_tcp_free(p + base) for p in (SERIAL0_BASE, SERIAL1_BASE, SERIAL2_BASE))
                and _udp_free(RC_IN_BASE + base)):
            found.append(i)
            if len(found) == n:
                return found
    raise NoSitl(f"no {n} free SITL instance numbers in {INSTANCE_RANGE}")


@dataclass(frozen=True)
class Home:
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    heading_deg: float = 0.0

    def arg(self) -> str:
        return f"{self.lat_deg:.7f},{self.lon_deg:.7f},{self.alt_msl_m:.2f},{self.heading_deg:g}"


class SitlProcess:
    """A SITL process started in its own session (`proc`): whether it runs, and a signal
    to its whole process group, SIGKILL if it does not end within wait_s."""

    proc: subprocess.Popen | None = None

    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def _signal(self, sig, wait_s: float):
        if not self.running():
            return
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            self.proc.wait(wait_s)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(5)


class Autopilot(SitlProcess):
    """One ArduCopter SITL process. `start()`, `stop()` (SIGTERM), `kill()` (SIGKILL,
    a crash), `restart()` (same directory and parameters: a reboot)."""

    kind = "ardupilot"

    def __init__(self, binary: str, instance: int, sysid: int, home: Home,
                 workdir: Path | None = None, params: list[str] | None = None,
                 name: str = ""):
        self.binary = binary
        self.instance = instance
        self.sysid = sysid
        self.home = home
        self.name = name or f"sysid{sysid}"
        self.workdir = Path(workdir or tempfile.mkdtemp(prefix=f"uav-stca-sitl{instance}-"))
        self.params = [p for p in (params or [default_params()]) if p]
        self.proc: subprocess.Popen | None = None
        self.starts = 0

    @property
    def serial0_port(self) -> int:
        return SERIAL0_BASE + 10 * self.instance

    @property
    def serial1_port(self) -> int:
        return SERIAL1_BASE + 10 * self.instance

    def command(self) -> list[str]:
        cmd = [self.binary, "--model", "quad", "--speedup", "1", "-I", str(self.instance),
               "--home", self.home.arg(), "--sysid", str(self.sysid)]
        if self.params:
            cmd += ["--defaults", ",".join(self.params)]
        return cmd

    def start(self, timeout_s: float = 10.0) -> Autopilot:
        self.workdir.mkdir(parents=True, exist_ok=True)
        out = open(self.workdir / "sitl.log", "ab")
        self.proc = subprocess.Popen(self.command(), cwd=self.workdir, stdout=out,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True, preexec_fn=_die_with_parent)
        out.close()
        self.starts += 1
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:  # until SERIAL0 listens
            if self.proc.poll() is not None:
                raise RuntimeError(f"{self.name}: SITL exited at start ({self.proc.returncode}); "
                                   f"see {self.workdir / 'sitl.log'}")
            if not _tcp_free(self.serial0_port):
                log.info("%s: SITL instance %d up (SERIAL0 tcp %d, SERIAL1 tcp %d)", self.name,
                         self.instance, self.serial0_port, self.serial1_port)
                return self
            time.sleep(0.05)
        raise RuntimeError(f"{self.name}: SITL did not listen on {self.serial0_port}")

    def stop(self):
        self._signal(signal.SIGTERM, 5.0)

    def kill(self):
        """The autopilot dies at once, mid-flight (its links close)."""
        self._signal(signal.SIGKILL, 5.0)

    def restart(self):
        self.stop()
        return self.start()


class Router:
    """mavlink-routerd with a generated configuration file."""

    def __init__(self, binary: str, conf_text: str, workdir: Path):
        self.binary = binary
        self.workdir = Path(workdir)
        self.conf = self.workdir / "router.conf"
        self.conf.write_text(conf_text)
        self.proc: subprocess.Popen | None = None

    def start(self) -> Router:
        out = open(self.workdir / "router.log", "ab")
        self.proc = subprocess.Popen([self.binary, "-c", str(self.conf)], cwd=self.workdir,
                                     stdout=out, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     preexec_fn=_die_with_parent)
        out.close()
        time.sleep(0.3)
        if self.proc.poll() is not None:
            raise RuntimeError(f"mavlink-routerd exited at start; see {self.workdir}/router.log")
        return self

    def stop(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
