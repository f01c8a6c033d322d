"""The live service (`uav-stca run`): links in, scan loop, alerts out; the event schema
and file, systemd notification, logging.

`Service`, `SteadyClock` and `link_groups` (daemon.service.live) are named here too,
loaded on first use: replay imports the event schema without the links.
"""

_LIVE = ("Service", "SteadyClock", "link_groups", "daemon_heartbeat")


def __getattr__(name):
    if name in _LIVE:
        from daemon.service import live

        return getattr(live, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
