"""The alert levels, as one table: what each level looks ahead, what raises it, how
urgent its notice is. The scan, the alert engine, the operator's words and the docs all
read these rows (as DAIDALUS keeps its alert thresholds), and a new kind of threat (a
zone) reuses them.

A level's look-ahead and the constant-velocity rule name configuration keys
("section.key", daemon.config): alerts/ holds no settings of its own.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Level:
    """One alert level.

    rank: higher is more urgent (0 is no alert). lookahead: the configuration key of
    its look-ahead (s). constant_velocity: the key of the look-ahead (s) within which
    the paper's constant-velocity prediction raises this level whatever the motion model
    predicts (no model may delay it). severity: the notice's urgency in words
    ("critical" pops up in a ground station, "warning" is shown). prefix: how its
    notice starts. raised_by: what raises it, for the operator's manual.
    """

    name: str
    rank: int
    lookahead: str
    constant_velocity: str
    severity: str
    prefix: str
    raised_by: str


CAUTION = Level(
    "caution", 1, lookahead="alerts.caution_lookahead_s",
    constant_velocity="alerts.caution_lookahead_s", severity="warning", prefix="CAUTION",
    raised_by="a conflict predicted within the caution look-ahead, along the predicted "
              "paths or by constant velocity (a heads-up is cheap)")
WARNING = Level(
    "warning", 2, lookahead="model.lookahead_s", constant_velocity="model.reaction_s",
    severity="critical", prefix="CONFLICT",
    raised_by="a conflict predicted within the warning look-ahead p along the predicted "
              "paths, or by constant velocity within reaction_s (within p where a drone is "
              "in a lone turn, which it may end at any moment, or where the predicted paths "
              "foresee the conflict too, by p + 2 s), or separation lost now")

TABLE = (CAUTION, WARNING)
"""Every level, least urgent first."""
BY_NAME = {level.name: level for level in TABLE}
NAMES = ("none",) + tuple(level.name for level in TABLE)
"""Level names by rank: NAMES[0] is no alert."""


def grade(outlook) -> int:
    """The rank of the most urgent level whose prediction foresees a conflict, or 0: the
    outlook (daemon.model.pipeline.Outlook, a pair's or a drone-and-zone's) holds one
    prediction per level of the table in its order (`by_level`), each with its
    `conflict`."""
    by_level = outlook.by_level
    for k in range(len(TABLE) - 1, -1, -1):  # most urgent first (once per pair per scan)
        if by_level[k].conflict:
            return TABLE[k].rank
    return 0
