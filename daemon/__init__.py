"""uav-stca: short-term conflict alert for drones over MAVLink.

The rooms, bottom up (each may use those below it, never one above; tests/test_layers.py
holds this): `model` (the EM model, pure numpy), `config`, `tracking` (observations to
tracks), `mav` (the MAVLink edge), `scan` (one scan: tracks -> predictions -> alerts),
`service` (the live daemon), `offline` (replay, evaluate, reports, demo), `dashboard`
and `cli`. `alerts/` (words and levels) uses nothing of these. Public: `daemon.em` and
the command line (`uav-stca`, `python -m daemon`).
"""

import importlib
import sys
import warnings
from importlib.machinery import ModuleSpec

__version__ = "0.1.0"
__uav_stca__ = True  # tells this package from python-daemon's (daemon.cli checks it)

# Modules that moved into subpackages, under their old names, so that code written
# against them goes on working (with a DeprecationWarning). New code imports the new name.
MOVED = {f"daemon.{old}": f"daemon.{new}" for old, new in {
    "em_scalar": "model.em_scalar", "paths": "model.paths", "predict": "model.motion_models",
    "motions": "model.motions",
    "tracker": "tracking.tracker", "velocity": "tracking.velocity",
    "motion": "tracking.motion", "intent": "tracking.intent", "geodesy": "tracking.geodesy",
    "observations": "tracking.observations",
    "mavlink_io": "mav.dialect", "mavlink_units": "mav.units", "decode": "mav.decode",
    "links": "mav.links", "source": "mav.source", "outbound": "mav.outbound",
    "tlog": "mav.tlog",
    "events": "service.events", "eventlog": "service.eventlog", "notify": "service.notify",
    "logsetup": "service.logsetup",
    "replay": "offline.replay", "evaluate": "offline.evaluate", "truth": "offline.truth",
    "sweep": "offline.sweep", "report": "offline.report", "player": "offline.player",
    "demo": "offline.demo",
}.items()}


class _MovedModule:
    """Imports an old module name as the module it moved to (one module object): a meta
    path finder and its loader (the protocols need no base class; importlib.abc costs
    every start 15 ms of imports)."""

    def find_spec(self, name, path=None, target=None):
        if name not in MOVED:
            return None
        return ModuleSpec(name, self)

    def create_module(self, spec):
        warnings.warn(f"{spec.name} moved to {MOVED[spec.name]}", DeprecationWarning,
                      stacklevel=2)
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module):
        pass  # the module it moved to is already executed


if not any(isinstance(f, _MovedModule) for f in sys.meta_path):
    sys.meta_path.append(_MovedModule())
