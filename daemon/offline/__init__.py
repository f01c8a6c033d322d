"""Tools over recordings: replay, evaluate and sweeps, truth from flown tracks, reports,
tlog players and the demo."""
