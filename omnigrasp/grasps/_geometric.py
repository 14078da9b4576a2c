"""A simple, documented geometric pre-grasp generator: the palm above the object's top centre.

It is a real but weak generator, used until (or where) synthesised grasps are missing: the right palm
faces down over the centre of the object's top, a clearance above it, fingers half closed, with the
fingers pointing in one of ``directions`` horizontal directions (the bank then picks a reachable one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from ..objects import ObjectAsset
from ..rotations import quat_apply, quat_from_yaw
from ..sim import HumanoidKinematics, HumanoidSpec
from ._pregrasp import HAND_SLOTS, PreGrasp, hand_slot_bodies


@dataclass(kw_only=True)
class GeometricPreGraspCfg:
    """Settings of the palm-above-top-centre generator."""

    clearance: float = 0.015
    """Gap between the palm's surface and the object's top [m]."""
    closure: float = 0.5
    """Finger flexion as a fraction of each flexion hinge's upper range (0 open, 1 fully closed)."""
    directions: int = 8
    """Number of finger-pointing directions (yaw variants) per object."""


def palm_frame(spec: HumanoidSpec, side: str) -> np.ndarray:
    """The palm's centre on its inner (palm-side, −z) face, in the wrist's frame [3] [m]."""
    g = spec.bodies[spec.body_index(f"{side}_Wrist")].geom
    return np.array([g.at[0], g.at[1], g.at[2] - g.half[2]])


def half_closed_fingers(spec: HumanoidSpec, side: str, closure: float) -> np.ndarray:
    """Finger hinge angles [45] flexing every non-thumb segment by ``closure`` of its flexion range."""
    q = np.zeros(45)
    lim = spec.dof_limits()
    for i, b in enumerate(spec.hand_bodies(side)):
        name = spec.body_names[b]
        if "Thumb" in name:
            continue
        lo, hi = lim[3 * (b - 1)]
        flex = hi if side == "R" else lo  # right fingers flex with +x, left with -x (palm faces -z)
        q[3 * i] = closure * flex
    return q


def geometric_pregrasps(
    asset: ObjectAsset, spec: HumanoidSpec, cfg: GeometricPreGraspCfg | None = None
) -> list[PreGrasp]:
    """Right-hand top pre-grasps of ``asset`` in its canonical frame, one per finger direction."""
    cfg = cfg or GeometricPreGraspCfg()
    pts = np.concatenate(asset.hulls, axis=0)
    lo, hi = pts.min(0), pts.max(0)
    top = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2]])
    kin = HumanoidKinematics(spec)
    wrist_body = spec.body_index("R_Wrist")
    palm = torch.tensor(palm_frame(spec, "R"), dtype=torch.float32)
    finger_q = half_closed_fingers(spec, "R", cfg.closure)
    slots = hand_slot_bodies(spec)
    out = []
    for k in range(cfg.directions):
        direction = 2 * math.pi * k / cfg.directions
        # right fingers lie along the wrist's -y; rotate about z so they point along `direction`
        rot = quat_from_yaw(torch.tensor(direction + math.pi / 2))
        target = torch.tensor(top + np.array([0.0, 0.0, cfg.clearance]), dtype=torch.float32)
        wrist_pos = target - quat_apply(rot, palm)
        bodies, pos, quat = kin.subtree_forward(
            wrist_body, wrist_pos, rot, torch.tensor(finger_q, dtype=torch.float32)
        )
        body_pos = np.zeros((HAND_SLOTS, 3), np.float32)
        body_rot = np.tile(np.array([0.0, 0.0, 0.0, 1.0], np.float32), (HAND_SLOTS, 1))
        for i, b in enumerate(bodies):
            j = slots.index(b)
            body_pos[j] = pos[i].numpy()
            body_rot[j] = quat[i].numpy()
        wrist_pose = np.zeros((2, 7), np.float32)
        wrist_pose[:, 6] = 1.0
        wrist_pose[1] = np.concatenate([wrist_pos.numpy(), rot.numpy()])
        out.append(
            PreGrasp(
                hands=(False, True),
                body_pos=body_pos,
                body_rot=body_rot,
                wrist_pose=wrist_pose,
                finger_q=np.stack([np.zeros(45), finger_q]).astype(np.float32),
                score=0.0,
                source="geometric",
                meta={"direction_rad": direction},
            )
        )
    return out
