"""The connection-string grammar the daemon accepts for a drone's `url` (pymavlink's):
udpin/udpout/udp/udpbcast/tcp/tcpin:HOST:PORT, or a serial device. The one copy, read by
the configuration's checks and by the links; it imports nothing of the project (its room
is below the configuration's: tests/import_graph.py)."""

from __future__ import annotations

UDP_SCHEMES = ("udpin:", "udpout:", "udp:", "udpbcast:")
URL_SCHEMES = UDP_SCHEMES + ("tcp:", "tcpin:")
LISTENING = (("udpin:", "udp"), ("udp:", "udp"), ("tcpin:", "tcp"))
ACCEPTED = ("udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or a serial "
            "device path")


def url_ok(url: str) -> bool:
    """Whether url is a connection string of the grammar above (a port in 1-65535)."""
    if url.startswith(URL_SCHEMES):
        host, _, port = url.split(":", 1)[1].rpartition(":")
        return bool(host) and port.isdigit() and 0 < int(port) < 65536
    return url.startswith("/") or url.upper().startswith("COM")


def listen_port(url: str) -> tuple[str, int] | None:
    """("udp" | "tcp", port) for a url the daemon listens on, else None."""
    for prefix, proto in LISTENING:
        if url.startswith(prefix) and url_ok(url):
            return proto, int(url.rpartition(":")[2])
    return None


def link_kind(url: str) -> str:
    """udp, tcp, tcpin or serial, from a connection string."""
    if url.startswith(UDP_SCHEMES):
        return "udp"
    if url.startswith("tcpin:"):
        return "tcpin"
    if url.startswith("tcp:"):
        return "tcp"
    return "serial"
