"""Pre-grasps: hand poses just before grasping, per object, which guide the grasp reward.

Synthesised for any mesh without learned weights (:func:`synthesize_pregrasps`), checked in a batched
floating-hand lift test (:func:`lift_test`), cached with the objects and attached to them for the grasp env
(:func:`build_pregrasps`, :func:`attach_pregrasps`); the simple :func:`geometric_pregrasps` stay the fallback.
"""

from ._geometric import GeometricPreGraspCfg, geometric_pregrasps, half_closed_fingers, palm_frame
from ._hand import FINGERS, HandModel
from ._lift import LiftResult, LiftTestCfg, lift_test
from ._pregrasp import HAND_SLOTS, PreGrasp, PreGraspBank, hand_slot_bodies
from ._render import render_pregrasps
from ._sdf import ConvexPartsSDF
from ._store import (
    PreGraspReport,
    attach_pregrasps,
    build_pregrasps,
    cpu_only_children,
    ensure_pregrasps,
    load_pregrasps,
    pregrasp_cache_dir,
    pregrasp_cache_path,
    save_pregrasps,
)
from ._synthesis import SYNTHESIS_VERSION, PreGraspSynthesisCfg, PreGraspSynthesizer, synthesize_pregrasps

__all__ = [
    "FINGERS",
    "HAND_SLOTS",
    "SYNTHESIS_VERSION",
    "ConvexPartsSDF",
    "GeometricPreGraspCfg",
    "HandModel",
    "LiftResult",
    "LiftTestCfg",
    "PreGrasp",
    "PreGraspBank",
    "PreGraspReport",
    "PreGraspSynthesisCfg",
    "PreGraspSynthesizer",
    "attach_pregrasps",
    "build_pregrasps",
    "cpu_only_children",
    "ensure_pregrasps",
    "geometric_pregrasps",
    "half_closed_fingers",
    "hand_slot_bodies",
    "lift_test",
    "load_pregrasps",
    "palm_frame",
    "pregrasp_cache_dir",
    "pregrasp_cache_path",
    "render_pregrasps",
    "save_pregrasps",
    "synthesize_pregrasps",
]
