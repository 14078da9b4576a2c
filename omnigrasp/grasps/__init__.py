"""Pre-grasps: hand poses just before grasping, per object, which guide the grasp reward."""

from ._geometric import GeometricPreGraspCfg, geometric_pregrasps, half_closed_fingers, palm_frame
from ._pregrasp import HAND_SLOTS, PreGrasp, PreGraspBank, hand_slot_bodies

__all__ = [
    "HAND_SLOTS",
    "GeometricPreGraspCfg",
    "PreGrasp",
    "PreGraspBank",
    "geometric_pregrasps",
    "half_closed_fingers",
    "hand_slot_bodies",
    "palm_frame",
]
