"""How many datagrams the kernel dropped for a link's UDP socket because the daemon did not
read them in time (its receive buffer was full): the "drops" column of Linux's
/proc/net/udp (and udp6), found by the socket's inode. Elsewhere, or for a socket not
listed: None, not known.

A reader that falls behind loses datagrams without any error on the socket; this makes
that loss a counted, logged event (daemon.mav.links).
"""

from __future__ import annotations

import os

PROC_FILES = ("/proc/net/udp", "/proc/net/udp6")
INODE, DROPS = 9, 12  # the columns of a socket's line


def drops_in(text: str, inode: int) -> int | None:
    """The drops of the socket with `inode` in the text of /proc/net/udp, if listed."""
    wanted = str(inode)
    for line in text.splitlines()[1:]:
        fields = line.split()
        if len(fields) > DROPS and fields[INODE] == wanted:
            return int(fields[DROPS]) if fields[DROPS].isdigit() else None
    return None


def socket_drops(sock) -> int | None:
    """The datagrams dropped so far for a UDP socket (anything with fileno()), if known."""
    try:
        inode = os.fstat(sock.fileno()).st_ino
    except (OSError, ValueError, AttributeError):
        return None
    for path in PROC_FILES:
        try:
            with open(path, encoding="ascii", errors="replace") as f:
                found = drops_in(f.read(), inode)
        except OSError:
            continue
        if found is not None:
            return found
    return None
