"""The EM model: pure functions over numpy arrays (ENU, SI units, no I/O, no clocks):
conflict volumes and their exact intervals, predicted paths, the pair pipeline."""
