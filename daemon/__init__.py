"""uav-stca: short-term conflict alert for drones over MAVLink.

The rooms, bottom up (each may use those below it, never one above; tests/test_layers.py
holds this): `model` (the EM model, pure numpy), `autopilots` (what each autopilot family
does its own way), `config` and `site` (the configuration and the site's zones),
`tracking` (observations to tracks), `mav` (the MAVLink edge), `scan` (one scan: tracks ->
predictions -> alerts), `service` (the live daemon and its outputs), `offline` (replay,
evaluate, reports, demo), `dashboard` and `cli`. `alerts/` (words and levels) uses nothing
of these. Public: `daemon.em` and the command line (`uav-stca`, `python -m daemon`).
"""

__version__ = "0.1.0"
__uav_stca__ = True  # tells this package from python-daemon's (daemon.cli checks it)
