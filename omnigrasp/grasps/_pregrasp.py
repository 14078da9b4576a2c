"""The pre-grasp interface: hand poses just before grasping, per object, in the object's canonical frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from ..rotations import quat_apply, quat_mul
from ..sim import HumanoidSpec

HAND_SLOTS = 32
"""Hand bodies of a pre-grasp: 15 left fingers, 15 right fingers (table order), left wrist, right wrist."""


def hand_slot_bodies(spec: HumanoidSpec) -> list[int]:
    """Humanoid body index of each of the 32 hand slots."""
    return [*spec.hand_bodies("L"), *spec.hand_bodies("R"), spec.body_index("L_Wrist"), spec.body_index("R_Wrist")]


@dataclass(kw_only=True)
class PreGrasp:
    """One pre-grasp of one object, expressed in the object's canonical frame (origin at its centre of mass)."""

    hands: tuple[bool, bool]
    """Which hands the grasp uses (left, right)."""
    body_pos: np.ndarray
    """Positions of the 32 hand bodies [32, 3] [m] (slots as :data:`HAND_SLOTS`)."""
    body_rot: np.ndarray
    """Rotations of the 32 hand bodies [32, 4] (xyzw)."""
    wrist_pose: np.ndarray
    """Wrist poses (left, right) [2, 7] (position, xyzw)."""
    finger_q: np.ndarray
    """Finger hinge angles (left, right) [2, 45] [rad]."""
    score: float = 0.0
    """Quality score (higher is better)."""
    source: str = "geometric"
    """Where it came from: "geometric", "synthesized", "mocap"."""
    meta: dict = field(default_factory=dict)

    def to_array(self) -> np.ndarray:
        """Packed form [32, 7] (position, rotation) for the device bank."""
        return np.concatenate([self.body_pos, self.body_rot], axis=1).astype(np.float32)


class PreGraspBank:
    """All objects' pre-grasps as device tensors, and the per-episode choice the reward uses.

    ``poses`` [O, K, 32, 7], ``hands`` [O, K, 2] and ``valid`` [O, K] for O objects with at most K grasps.
    """

    def __init__(self, grasps_per_object: list[list[PreGrasp]], device: torch.device | str):
        if any(len(g) == 0 for g in grasps_per_object):
            empty = [i for i, g in enumerate(grasps_per_object) if not g]
            raise ValueError(f"objects {empty[:10]} have no pre-grasp; every object needs at least one")
        k = max(len(g) for g in grasps_per_object)
        o = len(grasps_per_object)
        poses = np.zeros((o, k, HAND_SLOTS, 7), np.float32)
        poses[..., 6] = 1.0
        hands = np.zeros((o, k, 2), bool)
        valid = np.zeros((o, k), bool)
        scores = np.full((o, k), -np.inf, np.float32)
        for i, grasps in enumerate(grasps_per_object):
            for j, g in enumerate(grasps):
                poses[i, j] = g.to_array()
                hands[i, j] = g.hands
                valid[i, j] = True
                scores[i, j] = g.score
        self.device = torch.device(device)
        self.poses = torch.from_numpy(poses).to(self.device)
        self.hands = torch.from_numpy(hands).to(self.device)
        self.valid = torch.from_numpy(valid).to(self.device)
        self.scores = torch.from_numpy(scores).to(self.device)

    def place(
        self, object_ids: torch.Tensor, grasp_ids: torch.Tensor, object_pos: torch.Tensor, object_rot: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Given grasps (``grasp_ids`` [N] into each object's list) placed at the objects' poses [N, 3], [N, 4].

        Returns:
            world-frame hand body positions [N, 32, 3], rotations [N, 32, 4] and the used-hands mask [N, 2].
        """
        poses = self.poses[object_ids, grasp_ids]  # [N, 32, 7]
        q = object_rot[:, None, :].expand(*poses.shape[:2], 4)
        pos = object_pos[:, None, :] + quat_apply(q, poses[..., :3])
        return pos, quat_mul(q, poses[..., 3:]), self.hands[object_ids, grasp_ids]

    def choose(
        self, object_ids: torch.Tensor, object_pos: torch.Tensor, object_rot: torch.Tensor, root_pos: torch.Tensor,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Pick one good grasp per world at random and place it at the object's start pose.

        A grasp counts as reachable when the used hands' wrists lie on the humanoid's side of the object
        or beside it (not behind it); among reachable grasps one is drawn uniformly. Device-only work.

        Returns:
            world-frame hand body positions [N, 32, 3], rotations [N, 32, 4] and the used-hands mask [N, 2].
        """
        poses = self.poses[object_ids]  # [N, K, 32, 7]
        valid = self.valid[object_ids]
        hands = self.hands[object_ids]
        q = object_rot[:, None, None, :].expand(*poses.shape[:3], 4)
        pos = object_pos[:, None, None, :] + quat_apply(q, poses[..., :3])
        rot = quat_mul(q, poses[..., 3:])
        wrists = pos[:, :, 30:32]  # [N, K, 2, 3]
        to_root = (root_pos[:, None, None, :2] - object_pos[:, None, None, :2])
        offset = wrists[..., :2] - object_pos[:, None, None, :2]
        behind = (offset * to_root).sum(-1) < -0.5 * offset.norm(dim=-1) * to_root.norm(dim=-1)
        reachable = valid & ~(behind & hands).any(-1)
        allowed = torch.where(reachable.any(-1, keepdim=True), reachable, valid)
        # uniform choice among the allowed grasps by the Gumbel-max trick (no host sync, unlike multinomial)
        noise = torch.rand(allowed.shape, generator=generator, device=self.device).clamp_min(1e-12)
        pick = torch.where(allowed, -torch.log(-torch.log(noise)), torch.full_like(noise, -torch.inf)).argmax(-1)
        idx = torch.arange(len(object_ids), device=self.device)
        return pos[idx, pick], rot[idx, pick], hands[idx, pick]
