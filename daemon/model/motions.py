"""The names of the motion models (`[model] motion`), and what each needs.

Only names: no numpy, so that reading a configuration does not load the model.
daemon.model.motion_models builds the paths each name stands for.
"""

from __future__ import annotations

KINEMATIC = ("constant-velocity", "constant-acceleration", "coordinated-turn", "manoeuvre")
MOTIONS = KINEMATIC + tuple(f"{m}+intent" for m in KINEMATIC)


def kinematic(motion: str) -> str:
    """The kinematic part of a motion model's name ("manoeuvre+intent" -> "manoeuvre")."""
    return motion.removesuffix("+intent")


def uses_intent(motion: str) -> bool:
    """Whether a motion model reads the autopilot's intent messages."""
    return motion.endswith("+intent")


def uses_motion(motion: str) -> bool:
    """Whether a motion model needs the manoeuvre estimator's state."""
    return kinematic(motion) != "constant-velocity"
