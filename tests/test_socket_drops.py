"""Datagrams the kernel dropped for a UDP socket the daemon did not read in time: read
from /proc/net/udp (daemon.mav.socket_drops), so that a link falling behind is a counted,
logged loss rather than a silent one."""

import socket

import pytest

from daemon.mav.socket_drops import drops_in, socket_drops

PROC = "\n".join([  # as Linux lists them (the spacing shortened)
    "sl local_address rem_address st tx_queue rx_queue tr tm->when retrnsmt uid timeout "
    "inode ref pointer drops",
    "14445: 0100007F:B02C 00000000:0000 07 00000000:00034000 00:00000000 00000000 0 0 "
    "215728 2 00000000e45f797b 2744",
    "14446: 0100007F:B02D 00000000:0000 07 00000000:00000000 00:00000000 00000000 0 0 "
    "215729 2 00000000e45f797c 0"])


def test_the_drops_of_the_socket_with_that_inode():
    assert drops_in(PROC, 215728) == 2744
    assert drops_in(PROC, 215729) == 0
    assert drops_in(PROC, 1) is None  # not listed: not known
    assert drops_in("garbage\n1: 2 3\n", 215728) is None


def test_a_socket_not_read_in_time_reports_what_it_lost():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        rx.bind(("127.0.0.1", 0))
        if socket_drops(rx) is None:
            pytest.skip("this system does not list its UDP sockets' drops (/proc/net/udp)")
        assert socket_drops(rx) == 0
        for _ in range(5000):  # far more than its receive buffer holds, never read
            tx.sendto(b"x" * 60, rx.getsockname())
        assert socket_drops(rx) > 0
    finally:
        rx.close()
        tx.close()


def test_a_closed_or_foreign_object_is_not_known():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.close()
    assert socket_drops(s) is None
    assert socket_drops(object()) is None
