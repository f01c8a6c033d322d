"""A scenario drone's route as the mission a ground station uploads (MAVSDK MissionRaw)."""

from __future__ import annotations

import pymap3d

from sitl_scenarios.sim_vehicle import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
)

MAV_FRAME_MISSION = 2


def mission_items(plan, site, home_item: bool = False, px4: bool = False):
    """The route as MissionRaw items: takeoff, speed, waypoints (hold in param1).

    home_item: ArduPilot's mission starts with home (item 0, which it overwrites
    with its own home), so the route proper starts at item 1. param4 (yaw) is 0,
    not NaN: MAVSDK's client refuses NaN in an upload to ArduPilot. px4: the takeoff
    item has home's position (ArduPilot takes 0, 0 as "where it is") and the speed
    change is in MAV_FRAME_MISSION (PX4 refuses a DO_ command in a global frame with
    MAV_MISSION_UNSUPPORTED; ArduPilot takes either).
    """
    from mavsdk.plugins.mission_raw import MissionItem

    def item(seq, command, p1=0.0, p2=0.0, lat=0, lon=0, z=0.0):
        frame = MAV_FRAME_MISSION if px4 and command == MAV_CMD_DO_CHANGE_SPEED \
            else MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        return MissionItem(seq, frame, command, 1 if seq == 0 else 0,
                           1, p1, p2, 0.0, 0.0, lat, lon, z, 0)

    def position(east_m, north_m):
        lat, lon, _ = pymap3d.enu2geodetic(east_m, north_m, 0.0, *site)
        return {"lat": round(lat * 1e7), "lon": round(lon * 1e7)}

    items = [item(0, MAV_CMD_NAV_WAYPOINT, **position(*plan.home_en_m))] if home_item else []
    at = position(*plan.home_en_m) if px4 else {}
    items += [item(len(items), MAV_CMD_NAV_TAKEOFF, z=plan.route[0].height_m, **at),
              item(len(items) + 1, MAV_CMD_DO_CHANGE_SPEED, 1.0, plan.speed_mps)]
    for w in plan.route:
        items.append(item(len(items), MAV_CMD_NAV_WAYPOINT, w.hold_s,
                          **position(w.east_m, w.north_m), z=w.height_m))
    return items
