"""Links in the live service, in-process over loopback: lost and returning
links, reboots, strangers on a link, TCP reconnects, signing."""

import queue
import socket
import threading
import time

import pytest

from daemon.config import DroneConfig
from daemon.mav.dialect import mavlink
from daemon.mav.links import Link
from daemon.mav.signing import signing_key
from daemon.tracking.observations import ModeReport, Plot
from tests.live_helpers import ServiceThread, SyntheticVehicle, free_tcp_port, free_udp_port
from tests.mavlink_fixtures import gpi, heartbeat, packed

pytestmark = pytest.mark.slow  # daemons and vehicles on loopback, in real time


def two_drone_doc(ports, **sections):
    doc = {"drones": [{"name": "alpha", "url": f"udpin:127.0.0.1:{ports[0]}"},
                      {"name": "bravo", "url": f"udpin:127.0.0.1:{ports[1]}"}],
           "scan": {"interval_s": 0.1}, "tracker": {"stale_after_s": 1.0}}
    doc.update(sections)
    return doc


def test_link_loss_and_return_tells_the_other_operator():
    ports = [free_udp_port(), free_udp_port()]
    a = SyntheticVehicle(("127.0.0.1", ports[0]), (0, 0, 10), (0, 0, 0), sysid=1)
    # bravo's radio is dead between 3.5 s and 5.5 s (the link locks on at the third
    # heartbeat, 2 s in).
    b = SyntheticVehicle(("127.0.0.1", ports[1]), (40, 0, 10), (0, 0, 0), sysid=2,
                         send_if=lambda t: not 3.5 <= t < 5.5)
    with ServiceThread(two_drone_doc(ports)) as st:
        a.start(), b.start()
        assert st.wait_for(lambda: any(e.event == "track_restored" for e in st.events()), 10)
        time.sleep(0.5)
        a.stop(), b.stop()
    kinds = [(e.event, e.drones) for e in st.events()]
    assert kinds.index(("track_lost", ("bravo",))) < kinds.index(("track_restored", ("bravo",)))
    texts = a.texts()
    assert "STCA: bravo not tracked, no alerts for it" in texts
    assert "STCA: bravo tracked again" in texts


def test_reboot_mid_flight_resets_the_track_and_keeps_alerting():
    ports = [free_udp_port(), free_udp_port()]
    # alpha reboots at 3.5 s, mid-encounter: time_boot_ms restarts near zero.
    a = SyntheticVehicle(("127.0.0.1", ports[0]), (-50, 0, 10), (5, 0, 0), sysid=1,
                         boot=lambda t: 500 + t if t < 3.5 else 2.0 + (t - 3.5))
    b = SyntheticVehicle(("127.0.0.1", ports[1]), (50, 0, 10), (-5, 0, 0), sysid=2)
    with ServiceThread(two_drone_doc(ports)) as st:
        a.start(), b.start()
        assert st.wait_for(lambda: st.service.loop.rejected["reboot"] == 1, 10)
        time.sleep(1.0)
        a.stop(), b.stop()
        warnings = [e for e in st.events() if e.event == "alert" and e.level == "warning"
                    and e.change != "updated"]  # updated: the advice changed, not the alert
        assert len(warnings) == 1
        # The reset did not end the alert: the encounter is still on.
        assert not [e for e in st.events() if e.event == "clear"]
        assert st.service.loop.active_alerts() == {("alpha", "bravo"): "warning"}
    assert any(t.startswith("CONFLICT bravo") for t in a.texts())


def stranger(port, start_s=0.0):
    """Another vehicle, sysid 9, 3 m from bravo, heartbeating at 10 Hz on alpha's link."""
    def send(t, sock):
        if t >= start_s:
            sock.sendto(packed(heartbeat(), sysid=9), ("127.0.0.1", port))
            sock.sendto(packed(gpi(1000 + t * 1000, east_m=40, north_m=3), sysid=9),
                        ("127.0.0.1", port))
    return send


def run_with_stranger(doc, ports, start_s):
    a = SyntheticVehicle(("127.0.0.1", ports[0]), (0, 0, 10), (0, 0, 0), sysid=1,
                         extra=stranger(ports[0], start_s))
    b = SyntheticVehicle(("127.0.0.1", ports[1]), (40, 0, 10), (0, 0, 0), sysid=2)
    with ServiceThread(doc) as st:
        a.start(), b.start()
        time.sleep(4.5)
        a.stop(), b.stop()
        assert st.service.links["alpha"].counts["other_source"] > 20
        alpha, bravo = st.results[-1].tracks
        # alpha is where sysid 1 says (40 m from bravo), not the stranger (3 m from bravo).
        assert abs(bravo.pos_m[0] - alpha.pos_m[0] - 40.0) < 1.0
    assert not [e for e in st.events() if e.event == "alert"]


def test_a_stranger_after_the_autopilot_is_ignored():
    ports = [free_udp_port(), free_udp_port()]
    run_with_stranger(two_drone_doc(ports), ports, start_s=3.0)


def test_a_stranger_from_the_start_is_ignored_with_a_configured_sysid():
    ports = [free_udp_port(), free_udp_port()]
    doc = two_drone_doc(ports)
    doc["drones"][0]["sysid"] = 1
    run_with_stranger(doc, ports, start_s=0.0)


def test_tcp_link_reconnects_after_the_vehicle_drops_it():
    port = free_tcp_port()
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", port))
    server.listen(1)
    inbox = queue.Queue()
    link = Link(DroneConfig(name="alpha", url=f"tcp:127.0.0.1:{port}", sysid=1, compid=1),
                inbox, time.time, heartbeat_msg=None)
    link.start()
    try:
        for session in range(2):
            server.settimeout(10)
            conn, _ = server.accept()
            conn.sendall(packed(heartbeat()) + packed(gpi(1000 + session)))
            assert isinstance(inbox.get(timeout=5)[1], ModeReport)  # decoded at the link
            assert isinstance(inbox.get(timeout=5)[1], Plot)
            conn.close()  # the vehicle goes away; the link must come back by itself
        assert link.counts["link_failures"] >= 1
    finally:
        link.stop()
        server.close()


def test_a_slow_link_does_not_block_the_others():
    # Sending on a TCP link whose peer never reads fills its queue, not the scan loop.
    port = free_tcp_port()
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", port))
    server.listen(1)
    link = Link(DroneConfig(name="slow", url=f"tcp:127.0.0.1:{port}"), queue.Queue(),
                time.time, identity="daemon")
    link.start()
    conn, _ = server.accept()
    try:
        started = time.monotonic()
        for _ in range(5000):
            link.send(mavlink.MAVLink_statustext_message(4, b"x" * 50))
        assert time.monotonic() - started < 1.0
    finally:
        link.stop()
        conn.close()
        server.close()


def test_signing_signs_output_and_rejects_unsigned_input():
    key_text = "hangar-7 secret"
    key = signing_key(key_text)
    ports = [free_udp_port(), free_udp_port()]
    doc = two_drone_doc(ports)
    doc["drones"][0].update(signing_key=key_text, require_signed=True)
    unsigned = SyntheticVehicle(("127.0.0.1", ports[0]), (0, 0, 10), (0, 0, 0), sysid=1)
    b = SyntheticVehicle(("127.0.0.1", ports[1]), (40, 0, 10), (0, 0, 0), sysid=2)
    with ServiceThread(doc) as st:
        unsigned.start(), b.start()
        time.sleep(2.5)
        unsigned.stop()
        assert st.service.links["alpha"].counts["bad_signature"] > 5
        assert st.service.links["alpha"].messages == 0
        signed = SyntheticVehicle(("127.0.0.1", ports[0]), (0, 0, 10), (0, 0, 0), sysid=1,
                                  signer=key)
        signed.start()
        time.sleep(4.0)  # the third heartbeat locks the link, 2 s in
        signed.stop(), b.stop()
        assert st.service.links["alpha"].messages > 5
    # What the daemon sent back is signed with the key.
    frames = [m for _, m in signed.received]
    assert frames and all(m.get_signed() for m in frames)


def test_signing_key_forms():
    assert signing_key("00" * 32) == bytes(32)
    assert len(signing_key("passphrase")) == 32


def test_threads_stop_cleanly():
    before = threading.active_count()
    port = free_udp_port()
    link = Link(DroneConfig(name="x", url=f"udpin:127.0.0.1:{port}"), queue.Queue(), time.time)
    link.start()
    link.stop()
    assert threading.active_count() <= before


INTENT_INTERVALS = {mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: 500_000,
                    mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: 500_000,
                    mavlink.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: 500_000}


@pytest.mark.parametrize("motion,intervals", [
    ("constant-velocity", {}),
    # An ArduPilot port streams nothing unasked: the intent messages are asked for too,
    # or a daemon on a second port never sees them (stop_short_8m on SITL needs them).
    ("manoeuvre+intent", INTENT_INTERVALS),
])
def test_position_rate_is_requested_from_the_locked_autopilot_only(motion, intervals):
    ports = [free_udp_port(), free_udp_port()]
    doc = two_drone_doc(ports)
    doc["model"] = {"motion": motion}
    doc["drones"][0]["position_rate_hz"] = 20.0
    a = SyntheticVehicle(("127.0.0.1", ports[0]), (0, 0, 10), (0, 0, 0), sysid=3)
    b = SyntheticVehicle(("127.0.0.1", ports[1]), (40, 0, 10), (0, 0, 0), sysid=4)
    with ServiceThread(doc):
        a.start(), b.start()
        time.sleep(4.5)  # the lock comes with the third heartbeat, 2 s in
        a.stop(), b.stop()
    commands = [m for _, m in a.received if m.get_type() == "COMMAND_LONG"]
    for cmd in commands:
        assert (cmd.command, cmd.target_system, cmd.target_component) == (
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 3, 1)
    asked = {int(cmd.param1): cmd.param2 for cmd in commands}
    assert len(commands) == len(asked)  # each asked once
    assert asked == {mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50_000, **intervals}
    assert not [m for _, m in b.received if m.get_type() == "COMMAND_LONG"]


def test_a_badly_signed_frame_from_the_future_does_not_deafen_a_signed_link():
    """pymavlink records a stream's timestamp before checking the signature; one
    forged frame with a late timestamp then makes every genuine frame "old"."""
    from daemon.mav.links import parse_datagram
    from daemon.mav.signing import verify_signature_first

    key, forged_key = signing_key("hangar-7 secret"), bytes(32)

    def signer(secret, timestamp):
        enc = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        enc.signing.secret_key, enc.signing.sign_outgoing = secret, True
        enc.signing.timestamp = timestamp
        return enc

    now = int((time.time() - 1_420_070_400) * 1e5)
    forged = gpi(1000).pack(signer(forged_key, now + 10**9))  # ~3 hours ahead
    genuine = gpi(1100).pack(signer(key, now))

    def receiver(fixed):
        mav = mavlink.MAVLink(None)
        mav.robust_parsing = True
        mav.signing.secret_key = key
        mav.signing.timestamp = now
        mav.signing.allow_unsigned_callback = lambda _mav, _msgid: False
        if fixed:
            verify_signature_first(mav)
        return mav

    def kinds(mav):
        return [m.get_type() for m in parse_datagram(mav, forged) + parse_datagram(mav, genuine)]

    assert kinds(receiver(fixed=True)) == ["BAD_DATA", "GLOBAL_POSITION_INT"]
    # pymavlink 2.4.50 alone gives ["BAD_DATA", "BAD_DATA"] here.


class _CountingQueue(queue.Queue):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.gets = 0

    def get(self, *args, **kwargs):
        self.gets += 1
        return super().get(*args, **kwargs)


def test_a_link_without_a_heartbeat_does_not_spin_its_writer():
    """A link that sends no HEARTBEAT of its own (heartbeat_msg None, as a library user
    or a test opens one) waited 0 s for its outbox, in a loop: its writer spun and,
    through the GIL, starved the reader, which then read half of a PX4's API link (about
    400 datagrams a second) and lost the answers to the daemon's fence and mission
    requests. Idle, the writer now wakes twice a second."""
    link = Link(DroneConfig(name="alpha", url=f"udpin:127.0.0.1:{free_udp_port()}"),
                queue.Queue(), time.time, heartbeat_msg=None)
    link.writer.outbox = _CountingQueue(maxsize=link.writer.outbox.maxsize)
    link.start()
    try:
        time.sleep(1.0)
    finally:
        link.stop()
    gets = link.writer.outbox.gets
    assert gets <= 10, f"the writer polled its outbox {gets} times"


def test_datagrams_lost_in_a_udp_links_socket_are_counted(monkeypatch, caplog):
    """A reader too slow for its link (here 20 ms a message) loses datagrams in the socket,
    without any error: the link now asks the kernel what it dropped, counts it
    (socket_drops) and warns."""
    import daemon.mav.links as links

    monkeypatch.setattr(links, "DROPS_CHECK_S", 0.2)
    port = free_udp_port()
    link = Link(DroneConfig(name="alpha", url=f"udpin:127.0.0.1:{port}"), queue.Queue(),
                time.time, heartbeat_msg=None)
    slow = link._handle

    def handle(msg, arrival):
        time.sleep(0.02)
        slow(msg, arrival)

    link._handle = handle
    link.start()
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        time.sleep(0.3)  # the link's socket is bound
        frame = packed(gpi(1000))
        for _ in range(5000):
            tx.sendto(frame, ("127.0.0.1", port))
        end = time.monotonic() + 10
        while time.monotonic() < end and not link.counts["socket_drops"]:
            time.sleep(0.1)
    finally:
        link.stop()
        tx.close()
    if not link.counts["socket_drops"] and links.socket_drops(socket.socket()) is None:
        pytest.skip("this system does not list its UDP sockets' drops (/proc/net/udp)")
    assert link.counts["socket_drops"] > 0
    assert "datagrams lost in the socket" in caplog.text
