"""Several drones on one link (a router endpoint, a shared radio): [[drones]] entries
that give the same url share one connection, told apart by sysid, and each
operator's alert goes back on it as that drone's identity."""

import socket
import threading
import time

import pytest

from daemon.config import ConfigError, config_from_dict
from daemon.mav.dialect import mavlink
from tests.live_helpers import ServiceThread, SyntheticVehicle, free_udp_port


class MiniRouter:
    """A hub with one socket towards the daemon: forwards every vehicle's datagrams
    to it and sends what the daemon says to every vehicle (as a router does with a
    message that has no target)."""

    def __init__(self, daemon_port: int):
        self.daemon = ("127.0.0.1", daemon_port)
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind(("127.0.0.1", 0))
        self.daemon_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.daemon_side.bind(("127.0.0.1", 0))
        for s in (self.vehicle_side, self.daemon_side):
            s.settimeout(0.05)
        self.vehicles: set = set()
        self._stop = threading.Event()
        self.threads = [threading.Thread(target=self._up, daemon=True),
                        threading.Thread(target=self._down, daemon=True)]

    @property
    def address(self):
        return self.vehicle_side.getsockname()

    def start(self):
        for t in self.threads:
            t.start()
        return self

    def _up(self):
        while not self._stop.is_set():
            try:
                data, addr = self.vehicle_side.recvfrom(65535)
            except (TimeoutError, OSError):
                continue
            self.vehicles.add(addr)
            self.daemon_side.sendto(data, self.daemon)

    def _down(self):
        while not self._stop.is_set():
            try:
                data = self.daemon_side.recv(65535)
            except (TimeoutError, OSError):
                continue
            for addr in list(self.vehicles):
                self.vehicle_side.sendto(data, addr)

    def stop(self):
        self._stop.set()
        for t in self.threads:
            t.join(2)
        self.vehicle_side.close()
        self.daemon_side.close()


def statustexts_from(vehicle, sysid):
    return [m.text for _, m in list(vehicle.received)
            if m.get_type() == "STATUSTEXT" and m.get_srcSystem() == sysid
            and m.get_srcComponent() == 196]


@pytest.mark.slow
def test_two_drones_on_one_url_both_lock_and_each_operator_is_warned_as_its_drone():
    port = free_udp_port()
    url = f"udpin:127.0.0.1:{port}"
    doc = {"drones": [{"name": "alpha", "url": url, "sysid": 1},
                      {"name": "bravo", "url": url, "sysid": 2}],
           "scan": {"interval_s": 0.1}}
    router = MiniRouter(port).start()
    alpha = SyntheticVehicle(router.address, (-60, 0, 10), (6, 0, 0), sysid=1)
    bravo = SyntheticVehicle(router.address, (60, 0, 10), (-6, 0, 0), sysid=2)
    try:
        with ServiceThread(doc) as st:
            alpha.start(), bravo.start()
            assert st.wait_for(lambda: any(e.event == "alert" and e.level == "warning"
                                           for e in st.events()), 15)
            time.sleep(1.0)
            alpha.stop(), bravo.stop()
            service = st.service
            assert service.links["alpha"] is service.links["bravo"]  # one connection
            assert service.links["alpha"].sources["alpha"].locked
            assert service.links["alpha"].sources["bravo"].locked
            summary = service.summary()
            plots = {n: t.plots for n, t in service.loop.tracker.tracks.items()}
    finally:
        router.stop()
    assert plots["alpha"] > 10 and plots["bravo"] > 10  # each drone's own telemetry
    assert list(summary["links"]) == ["alpha+bravo"]
    # Everything reaches both vehicles through the hub; what identifies each operator's
    # text is its sysid: alpha's drone's identity carries alpha's alert, and so on.
    assert any(t.startswith("CONFLICT bravo") for t in statustexts_from(alpha, 1))
    assert any(t.startswith("CONFLICT alpha") for t in statustexts_from(alpha, 2))
    assert not any(t.startswith("CONFLICT alpha") for t in statustexts_from(alpha, 1))
    assert not any(t.startswith("CONFLICT bravo") for t in statustexts_from(alpha, 2))
    # The daemon heartbeats once per drone identity, so a router learns both.
    beats = {m.get_srcSystem() for _, m in list(alpha.received)
             if m.get_type() == "HEARTBEAT" and m.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER}
    assert beats == {1, 2}


def test_a_shared_url_without_sysids_is_refused_naming_the_drones():
    url = "udpin:127.0.0.1:14999"
    try:
        config_from_dict({"drones": [{"name": "alpha", "url": url},
                                     {"name": "bravo", "url": url, "sysid": 2}]})
    except ConfigError as exc:
        assert any("shared by alpha, bravo" in p and "sysid" in p and "missing: alpha" in p
                   for p in exc.problems)
    else:
        raise AssertionError("a shared url without sysids was accepted")


def test_two_urls_listening_on_one_port_are_refused():
    try:
        config_from_dict({"drones": [{"name": "alpha", "url": "udpin:0.0.0.0:14999"},
                                     {"name": "bravo", "url": "udpin:127.0.0.1:14999"}]})
    except ConfigError as exc:
        assert any("listen on the same port 14999" in p for p in exc.problems)
    else:
        raise AssertionError("two sockets on one port were accepted")


def test_drones_on_a_shared_url_must_agree_on_the_connection_settings():
    url = "udpin:127.0.0.1:14999"
    try:
        config_from_dict({"drones": [
            {"name": "alpha", "url": url, "sysid": 1, "signing_key": "a" * 64},
            {"name": "bravo", "url": url, "sysid": 2}]})
    except ConfigError as exc:
        assert any("signing_key" in p and "share one connection" in p for p in exc.problems)
    else:
        raise AssertionError("different signing keys on one connection were accepted")
