"""Canaries: one test for each pymavlink internal uav-stca relies on. pymavlink is pinned
below its next minor version (pyproject.toml) and constraints.txt pins the exact release
CI and the Docker image install; when a new pymavlink is let in, these say at once which
internal moved, before the behaviour that rests on it quietly changes."""

import socket

from daemon.mav import links, tlog
from daemon.mav.dialect import mavlink, mavutil
from tests.mavlink_fixtures import gpi, heartbeat, packed


def test_the_parser_state_that_parse_datagram_resets_is_where_it_was():
    # links._reset_parser forgets a partial frame at a datagram's end through these.
    for name in ("buf", "buf_index", "expected_length", "have_prefix_error"):
        assert hasattr(mavlink.MAVLink(None), name), name
    assert mavlink.HEADER_LEN_V1 == 6
    truncated, whole = packed(gpi(1000))[:-5], packed(heartbeat())
    plain = mavlink.MAVLink(None)
    plain.robust_parsing = True
    plain.parse_buffer(bytearray(truncated))
    swallowed = plain.parse_buffer(bytearray(whole)) or []
    assert "HEARTBEAT" not in [m.get_type() for m in swallowed]  # what the reset is for
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    assert links.parse_datagram(mav, truncated) == []
    (msg,) = links.parse_datagram(mav, whole)
    assert msg.get_type() == "HEARTBEAT"


def test_check_signature_is_the_hook_the_parser_calls_for_a_signed_frame():
    # links.verify_signature_first replaces MAVLink.check_signature(msgbuf, sysid, compid).
    key = bytes(range(32))
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    sender.signing.secret_key, sender.signing.sign_outgoing = key, True
    sender.signing.timestamp = 1
    data = heartbeat().pack(sender)
    receiver = mavlink.MAVLink(None)
    for name in ("secret_key", "stream_timestamps", "timestamp", "sign_outgoing",
                 "allow_unsigned_callback"):
        assert hasattr(receiver.signing, name), name
    receiver.signing.secret_key = key
    calls = []
    real = receiver.check_signature

    def spy(msgbuf, src_system, src_component):
        calls.append((src_system, src_component))
        return real(msgbuf, src_system, src_component)

    receiver.check_signature = spy
    (msg,) = receiver.parse_buffer(bytearray(data))
    assert msg.get_type() == "HEARTBEAT" and calls == [(1, 1)]


def test_message_classes_describe_their_wire_layout_as_the_tlog_reader_reads_it():
    # daemon.mav.tlog builds numpy layouts from these class attributes.
    msgtype = mavlink.mavlink_map[mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT]
    assert msgtype.unpacker.size == 28 and msgtype.crc_extra == 104
    assert list(msgtype.ordered_fieldnames)[:2] == ["time_boot_ms", "lat"]
    assert len(msgtype.array_lengths) == len(msgtype.ordered_fieldnames)
    assert tlog.MAX_PAYLOAD[mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT] == 28


def test_mavutil_uses_the_one_dialect_module_and_logs_stamp_timestamp(tmp_path):
    assert mavutil.mavlink is mavlink  # daemon.mav.dialect checks it at import
    path = tmp_path / "one.tlog"
    path.write_bytes((1_800_000_000_000_000).to_bytes(8, "big") + packed(heartbeat()))
    msg = mavutil.mavlogfile(str(path)).recv_match()
    assert msg._timestamp == 1_800_000_000.0  # daemon.offline.player reads it


def test_tcp_connections_keep_their_socket_in_port_and_tcpin_its_listener():
    # links._read_chunk reads TCP from conn.port itself and re-listens on conn.listen.
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = mavutil.mavlink_connection(f"tcpin:127.0.0.1:{port}")
    try:
        assert server.port is None and server.listen.fileno() == server.fd
        client = socket.create_connection(("127.0.0.1", port))
        server.recv(0)  # accepts the waiting client
        assert server.port is not None
        client.close()
    finally:
        server.close()
