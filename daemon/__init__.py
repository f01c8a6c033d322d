"""uav-stca: short-term conflict alert for drones over MAVLink."""

__version__ = "0.1.0"
