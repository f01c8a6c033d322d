"""The EM model's public API: exact conflict prediction for pairs of drones.

    from daemon.em import Ellipsoid, predict
    p = predict([30.0, 0.0, 0.0], [-5.0, 0.0, 0.0], Ellipsoid(5.0, 2.0), 10.0)
    p.conflict, p.t_in_s  # True, 5.0

Novák, Novák Sedláčková, Pecho (2022): drone M moves relative to drone L with the
relative velocity R = V_M - V_L; a conflict is predicted when the segment
M -> M + p·R enters the pair's conflict space within the look-ahead p. Frame: local
ENU, metres, seconds, m/s. The implementation lives in daemon.model.em; this module
names what users call (`__all__`), and keeps its import path.
"""

from daemon.model.em import (  # noqa: F401 (beyond __all__: importable as before)
    Cylinder,
    Ellipsoid,
    Margins,
    Prediction,
    candidate_pairs,
    entries_graded,
    grown,
    predict,
    predict_graded,
    predict_pairs,
    predict_pairs_few,
    predict_pairs_graded,
    predict_polyline,
    predict_polyline_graded,
    predict_sampled,
)

__all__ = ["Cylinder", "Ellipsoid", "Margins", "Prediction", "predict", "predict_pairs"]
