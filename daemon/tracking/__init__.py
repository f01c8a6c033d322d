"""From observations (SI units, WGS-84) to tracks in the site's ENU frame: the tracker,
velocity and manoeuvre estimators, intent, geodesy."""
