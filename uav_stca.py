"""MAVProxy's name for uav-stca's module: `module load uav_stca` (alerts/mavproxy_module.py).
MAVProxy imports a module it does not ship by its bare name; this is that name."""

from alerts.mavproxy_module import init

__all__ = ["init"]
