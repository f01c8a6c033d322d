"""uav-stca: short-term conflict alert for drones over MAVLink.

The rooms, bottom up (each may use those below it, never one above; tests/test_layers.py
holds this): `model` (the EM model, pure numpy), `autopilots` (what each autopilot family
does its own way), `settings` (the configuration's keys and their checks), `site` (the
site's origin and zones, their geometry and zone files), `config` (loading a configuration),
`tracking` (observations to tracks), `mav` (the MAVLink edge), `scan` (one scan: tracks ->
predictions -> alerts), `service` (the live daemon and its outputs), `offline` (replay,
evaluate, reports, demo), `dashboard` and `cli`. `alerts/` (words and levels) uses nothing
of these. Public: `daemon.em` and the command line (`uav-stca`, `python -m daemon`).
"""

__version__ = "0.1.0"
__uav_stca__ = True  # tells this package from python-daemon's (daemon.cli checks it)
