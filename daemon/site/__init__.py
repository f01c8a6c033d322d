"""The site: its zones (obstacles, restricted areas, the hangar's inside, the safe height)
placed in the local ENU frame, from the configuration."""
