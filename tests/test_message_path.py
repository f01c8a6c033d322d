"""One GLOBAL_POSITION_INT, followed from its datagram to the STATUSTEXT it causes, in one
process (no threads, no sockets: each piece is called as its thread would call it). Every
project function that runs is recorded with its caller: none calls up a room
(tests/test_layers.py), and the modules it passes through are the ones docs/design/layout.md
lists."""

import sys
import time
from pathlib import Path

from daemon.config import config_from_dict
from daemon.mav.dialect import mavlink
from daemon.mav.links import Link, parse_datagram
from daemon.service.live import Service
from tests.import_graph import PACKAGES, ROOT, layer, module_name
from tests.mavlink_fixtures import ORIGIN, gpi, packed

DOC = {"site": dict(zip(("origin_lat_deg", "origin_lon_deg", "origin_alt_m"), ORIGIN)),
       "alerts": {"raise_scans": 1, "window_scans": 1},
       "drones": [{"name": "a", "url": "udpin:127.0.0.1:9", "sysid": 1, "compid": 1},
                  {"name": "b", "url": "udpin:127.0.0.1:9", "sysid": 2, "compid": 1}]}


def follow_one_position():
    """(calls between project modules, what went out) for drone a's first position, which
    puts it on a head-on course with b: the scan it reaches raises the alert."""
    service = Service(config_from_dict(DOC))
    link = Link(service.config.drones, service.inbox, service.clock)
    service.links = {"a": link, "b": link}
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True

    def datagram(msg, sysid):
        for m in parse_datagram(parser, packed(msg, sysid=sysid)):
            link._handle(m, service.clock())  # the link's reader thread

    datagram(gpi(1000, 60, 0, 10, vel_enu=(-5, 0, 0)), 2)
    service._drain(time.monotonic() + 0.01)
    service._scan()
    calls = set()

    def profile(frame, event, arg):
        if event == "call" and frame.f_back is not None:
            callee, caller = frame.f_code.co_filename, frame.f_back.f_code.co_filename
            if _module(callee) is not None:
                calls.add((_module(caller), _module(callee)))

    sys.setprofile(profile)
    try:
        datagram(gpi(1000, -60, 0, 10, vel_enu=(5, 0, 0)), 1)  # the one position
        service._drain(time.monotonic() + 0.01)  # the scan loop's thread
        service._scan()
    finally:
        sys.setprofile(None)
    sent = [item[0] for item in list(link.writer.outbox.queue)]
    return calls, sent


def _module(filename: str) -> str | None:
    """The project module of a source file, or None: not the tests, nor a package installed
    into a virtual environment inside the checkout (README's .venv)."""
    path = Path(filename)
    inside = any(path.is_relative_to(ROOT / package) for package in PACKAGES)
    return module_name(path) if inside else None


def test_one_position_becomes_a_statustext_for_each_operator():
    _, sent = follow_one_position()
    texts = [m.text for m in sent if m.get_type() == "STATUSTEXT"]
    assert any(t.startswith("CAUTION b ") for t in texts)
    assert any(t.startswith("CAUTION a ") for t in texts)


def test_no_call_goes_back_up_a_room():
    calls, _ = follow_one_position()
    up = sorted((a, b) for a, b in calls if a is not None and layer(b) > layer(a))
    assert up == []


def test_the_modules_it_passes_through_are_the_ones_the_layout_names():
    calls, _ = follow_one_position()
    modules = sorted({b for _, b in calls})
    layout = (ROOT / "docs" / "design" / "layout.md").read_text()
    missing = [m for m in modules if f"`{m}`" not in layout]
    assert not missing, f"docs/design/layout.md does not name {missing}"
    assert f"{len(modules)} modules" in layout
