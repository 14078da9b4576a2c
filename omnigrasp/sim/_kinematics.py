"""Batched forward kinematics of the humanoid in torch (no simulator needed)."""

from __future__ import annotations

import torch

from ..rotations import euler_xyz_to_quat, quat_apply, quat_conjugate, quat_mul
from ._humanoid_spec import HumanoidSpec


class HumanoidKinematics:
    """Forward kinematics of a :class:`HumanoidSpec`: hinge angles → body poses, batched on any device.

    Joint ``j`` (body ``b = j + 1``) rotates its body by ``Rx(q[3j])·Ry(q[3j+1])·Rz(q[3j+2])`` relative
    to its parent-aligned rest frame, exactly as the simulated D6 joints do.
    """

    def __init__(self, spec: HumanoidSpec, device: str | torch.device = "cpu"):
        self.spec = spec
        self.device = torch.device(device)
        self.parents = [int(p) for p in spec.parent_indices()]
        self.offsets = torch.tensor([b.pos for b in spec.bodies], dtype=torch.float32, device=self.device)
        self.offsets[0] = 0.0

    def forward(
        self, root_pos: torch.Tensor, root_rot: torch.Tensor, dof_q: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Body positions [..., 52, 3] and rotations [..., 52, 4] (xyzw) in the world frame.

        Args:
            root_pos: pelvis positions [..., 3] [m].
            root_rot: pelvis rotations [..., 4].
            dof_q: hinge angles [..., 153] [rad].
        """
        lead = dof_q.shape[:-1]
        local = euler_xyz_to_quat(dof_q.reshape(*lead, -1, 3))
        pos = [root_pos]
        rot = [root_rot]
        for b in range(1, self.spec.body_count):
            p = self.parents[b]
            rot.append(quat_mul(rot[p], local[..., b - 1, :]))
            pos.append(pos[p] + quat_apply(rot[p], self.offsets[b].expand_as(pos[p])))
        return torch.stack(pos, dim=-2), torch.stack(rot, dim=-2)

    def local_rotations(self, body_rot: torch.Tensor) -> torch.Tensor:
        """Each body's rotation relative to its parent [..., 52, 4] (the root's is its world rotation)."""
        parent_rot = body_rot[..., [max(p, 0) for p in self.parents], :]
        local = quat_mul(quat_conjugate(parent_rot), body_rot)
        return torch.cat((body_rot[..., :1, :], local[..., 1:, :]), dim=-2)

    def subtree_forward(
        self, root_body: int, root_pos: torch.Tensor, root_rot: torch.Tensor, dof_q: torch.Tensor
    ) -> tuple[list[int], torch.Tensor, torch.Tensor]:
        """Poses of ``root_body`` and its descendants, given its world pose and their hinge angles.

        Args:
            root_body: index of the subtree's root (e.g. a wrist).
            root_pos, root_rot: its world pose [..., 3], [..., 4].
            dof_q: hinge angles of the descendants, 3 per body in table order [..., 3·(len(bodies) − 1)].

        Returns:
            the body indices (root first), positions [..., len, 3] and rotations [..., len, 4].
        """
        bodies = [root_body]
        for b in range(root_body + 1, self.spec.body_count):
            if self.parents[b] in bodies:
                bodies.append(b)
        expected = 3 * (len(bodies) - 1)
        if dof_q.shape[-1] != expected:
            raise ValueError(f"subtree of body {root_body} has {len(bodies) - 1} joints: dof_q needs {expected} angles")
        lead = dof_q.shape[:-1]
        local = euler_xyz_to_quat(dof_q.reshape(*lead, -1, 3))
        index = {b: i for i, b in enumerate(bodies)}
        pos, rot = [root_pos], [root_rot]
        for i, b in enumerate(bodies[1:]):
            p = index[self.parents[b]]
            rot.append(quat_mul(rot[p], local[..., i, :]))
            pos.append(pos[p] + quat_apply(rot[p], self.offsets[b].expand_as(pos[p])))
        return bodies, torch.stack(pos, dim=-2), torch.stack(rot, dim=-2)
