"""What GLOBAL_POSITION_INT rate reaches the daemon on a real ArduCopter SITL link.

For each wiring a site might use, one SITL instance boots with a ground-station
stand-in on SERIAL0 that asks for streams as Mission Planner / QGroundControl
do (REQUEST_DATA_STREAM all at 2 Hz, GLOBAL_POSITION_INT at 10 Hz by
SET_MESSAGE_INTERVAL), and a daemon stand-in listens on SERIAL1. Measured over
20 s once the autopilot has a position: GLOBAL_POSITION_INT per second on each
port.

    python bench/sitl_stream_rates.py [--sitl-binary PATH]

Cases: nothing set for SERIAL1; the daemon's `position_rate_hz = 10` (one
SET_MESSAGE_INTERVAL on its own link); the site parameter SR1_POSITION = 10.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from daemon.mav.dialect import mavlink, mavutil  # noqa: E402
from sitl_scenarios.ardupilot import (  # noqa: E402
    Autopilot,
    Home,
    default_params,
    find_arducopter,
    free_instances,  # noqa: E402
)

MEASURE_S = 20.0


def heartbeat(kind):
    return mavlink.MAVLink_heartbeat_message(kind, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)


def case(binary: str, name: str, extra_params: str | None, daemon_asks: bool) -> dict:
    work = Path(tempfile.mkdtemp(prefix="stream-rates-"))
    params = [default_params()]
    if extra_params:
        (work / "site.parm").write_text(extra_params)
        params.append(str(work / "site.parm"))
    ap = Autopilot(binary, free_instances(1)[0], 1, Home(-35.3632, 149.1652, 584.0), work,
                   params=params).start()
    try:
        gcs = mavutil.mavlink_connection(f"tcp:127.0.0.1:{ap.serial0_port}", source_system=245,
                                         source_component=190)
        daemon = mavutil.mavlink_connection(f"tcp:127.0.0.1:{ap.serial1_port}",
                                            source_system=1, source_component=196)
        asked = False
        counts = {"gcs": 0, "daemon": 0}
        start = None
        last_beat = 0.0
        end = time.monotonic() + 120
        while time.monotonic() < end:
            now = time.monotonic()
            if now - last_beat > 1.0:
                gcs.mav.send(heartbeat(mavlink.MAV_TYPE_GCS))
                daemon.mav.send(heartbeat(mavlink.MAV_TYPE_ONBOARD_CONTROLLER))
                last_beat = now
                if not asked:
                    gcs.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_ALL, 2, 1)
                    gcs.mav.command_long_send(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                              33, 100000, 0, 0, 0, 0, 0)
                    if daemon_asks:
                        daemon.mav.command_long_send(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                                     0, 33, 100000, 0, 0, 0, 0, 0)
                    asked = True
            for who, conn in (("gcs", gcs), ("daemon", daemon)):
                while (msg := conn.recv_match(type="GLOBAL_POSITION_INT", blocking=False)):
                    if start is None and who == "gcs" and msg.lat != 0:
                        start = time.monotonic()
                        counts = {"gcs": 0, "daemon": 0}
                    counts[who] += 1
            if start is not None and time.monotonic() - start >= MEASURE_S:
                break
            time.sleep(0.005)
        return {"case": name, "serial0_hz": counts["gcs"] / MEASURE_S,
                "serial1_hz": counts["daemon"] / MEASURE_S}
    finally:
        ap.stop()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sitl-binary")
    args = parser.parse_args(argv)
    binary = find_arducopter(args.sitl_binary)
    rows = [case(binary, "nothing set for SERIAL1", None, False),
            case(binary, "daemon position_rate_hz = 10", None, True),
            case(binary, "SR1_POSITION = 10", "SR1_POSITION 10\n", False)]
    print("| case | GLOBAL_POSITION_INT on SERIAL0 (ground station) | on SERIAL1 (daemon) |")
    print("|---|---:|---:|")
    for r in rows:
        print(f"| {r['case']} | {r['serial0_hz']:.1f} Hz | {r['serial1_hz']:.1f} Hz |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
