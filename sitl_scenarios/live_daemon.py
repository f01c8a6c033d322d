"""The real live service (daemon.service.live), run in this process for a flown scenario."""

from __future__ import annotations

import json
import threading

from sitl_scenarios.scenario import Scenario, daemon_doc

SIM_SCAN_S = 0.25  # the daemon's scan interval on the sim vehicles


def sim_daemon_doc(scenario: Scenario, ports) -> dict:
    return {"scan": {"interval_s": SIM_SCAN_S}, **daemon_doc(scenario),
            "drones": [{"name": p.name, "url": f"udpin:127.0.0.1:{ports[k]}", "sysid": p.sysid}
                       for k, p in enumerate(scenario.drones)]}


class LiveDaemon:
    """The real live service, in this process, on the links of a config document."""

    def __init__(self, doc: dict):
        from daemon.config import config_from_dict
        from daemon.service.live import Service

        self.events: list[dict] = []
        self.service = Service(config_from_dict(doc), json_out=self)
        self.thread = threading.Thread(target=self.service.run, daemon=True)
        self.thread.start()

    def write(self, text: str):  # json_out: one JSON line per event
        for line in text.splitlines():
            if line.strip():
                self.events.append(json.loads(line))

    def flush(self):
        pass

    def stop(self):
        self.service.request_stop()
        self.thread.join(10)

    def heard(self, name: str) -> bool:
        """Whether the daemon tracks that drone yet."""
        return self.service.heard(name)

    @property
    def plans(self) -> dict[str, str]:
        """Each drone's mission read, as the daemon's last scan had it."""
        return dict(self.service.plans)
