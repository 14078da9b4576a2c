"""Observations of the grasp task (docs/task.md): sizes in one place, computed by Warp kernels.

Every value is in the humanoid's heading frame (root yaw removed), so rotating the whole world about z
leaves the observation unchanged. No body pose, grasp or phase variable enters the policy group.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import warp as wp

from ..kernels.observations import (
    compute_contact_obs_kernel,
    compute_goal_obs_kernel,
    compute_object_obs_kernel,
    compute_proprioception_kernel,
)
from ..rotations import quat_apply_inverse, quat_from_yaw, quat_yaw


@dataclass(frozen=True)
class ObsLayout:
    """Sizes of the observation parts (ref impl numbers for the SMPL-X humanoid)."""

    num_bodies: int = 52
    contact_bodies: int = 30
    future_frames: int = 20
    frame_stride: int = 2
    """Future frames are every ``frame_stride`` policy steps (30 Hz / 2 = 15 Hz)."""
    fingertips: int = 10
    bps: int = 512
    pd_offsets: int = 0
    """PD target minus joint angle per DoF (153 with delta joint actions, whose targets are state; else 0)."""

    @property
    def proprio(self) -> int:
        """Root height + relative positions + 6D rotations + linear and angular velocities: 1 + 52·15 − 3 = 778."""
        return 1 + 3 * (self.num_bodies - 1) + 6 * self.num_bodies + 6 * self.num_bodies

    @property
    def contact(self) -> int:
        """Finger contact forces: 30 · 3 = 90."""
        return 3 * self.contact_bodies

    @property
    def future(self) -> int:
        """Δp, Δrot(6D), Δv, Δω of the future frames: 15 · 20 = 300."""
        return 15 * self.future_frames

    @property
    def object(self) -> int:
        """Object position (3) and rotation (6D) plus fingertip-to-object vectors (10 · 3): 39."""
        return 9 + 3 * self.fingertips

    @property
    def self_obs(self) -> int:
        """s_p: proprioception with hand contact forces (868)."""
        return self.proprio + self.contact

    @property
    def goal(self) -> int:
        """s_g: future differences, object state, shape code and hand-to-object vectors (300 + 39 + 512)."""
        return self.future + self.object + self.bps

    @property
    def policy(self) -> int:
        return self.self_obs + self.goal + self.pd_offsets

    def describe(self) -> dict[str, int]:
        return {
            "proprioception": self.proprio,
            "hand_contact_forces": self.contact,
            "future_reference_differences": self.future,
            "object_state_and_fingertip_vectors": self.object,
            "bps_shape_code": self.bps,
            **({"pd_target_offsets": self.pd_offsets} if self.pd_offsets else {}),
            "policy_total": self.policy,
        }


def compute_policy_obs(
    *,
    layout: ObsLayout,
    body_q: wp.array,
    body_qd: wp.array,
    object_body: int,
    finger_force: torch.Tensor,
    ref_pos: torch.Tensor,
    ref_rot: torch.Tensor,
    ref_vel: torch.Tensor,
    ref_ang_vel: torch.Tensor,
    frame: torch.Tensor,
    fingertips: wp.array,
    bps: torch.Tensor,
    pd_offsets: torch.Tensor | None = None,
    device,
) -> torch.Tensor:
    """The policy observation [N, layout.policy] as a fresh tensor.

    Args:
        body_q, body_qd: Warp [N, B] transforms / spatial vectors of every body of each world (humanoid
            bodies first, the object at ``object_body``).
        finger_force: [N, 30, 3] net contact forces on the finger bodies [N].
        ref_*: dense reference [N, T, 3|4] and velocities; frame: [N] int32 current step index.
        fingertips: Warp int32 indices of the fingertip bodies.
        bps: [N, 512] shape codes.
        pd_offsets: [N, layout.pd_offsets] PD targets minus joint angles [rad], appended last (None when 0).
    """
    n = bps.shape[0]
    dev = bps.device
    proprio = torch.empty((n, layout.proprio), dtype=torch.float32, device=dev)
    contact = torch.empty((n, layout.contact), dtype=torch.float32, device=dev)
    future = torch.empty((n, layout.future), dtype=torch.float32, device=dev)
    obj = torch.empty((n, layout.object), dtype=torch.float32, device=dev)
    wp.launch(
        compute_proprioception_kernel,
        dim=(n, layout.num_bodies),
        inputs=[body_q, body_qd, layout.num_bodies],
        outputs=[wp.from_torch(proprio)],
        device=device,
    )
    wp.launch(
        compute_contact_obs_kernel,
        dim=(n, layout.contact_bodies),
        inputs=[body_q, wp.from_torch(finger_force.contiguous(), dtype=wp.vec3)],
        outputs=[wp.from_torch(contact)],
        device=device,
    )
    wp.launch(
        compute_goal_obs_kernel,
        dim=(n, layout.future_frames),
        inputs=[
            body_q,
            body_qd,
            object_body,
            wp.from_torch(ref_pos),
            wp.from_torch(ref_rot),
            wp.from_torch(ref_vel),
            wp.from_torch(ref_ang_vel),
            wp.from_torch(frame),
            layout.frame_stride,
        ],
        outputs=[wp.from_torch(future)],
        device=device,
    )
    wp.launch(
        compute_object_obs_kernel,
        dim=n,
        inputs=[body_q, object_body, fingertips],
        outputs=[wp.from_torch(obj)],
        device=device,
    )
    parts = [proprio, contact, future, obj, bps]
    if layout.pd_offsets:
        if pd_offsets is None or pd_offsets.shape != (n, layout.pd_offsets):
            raise ValueError(f"ObsLayout.pd_offsets is {layout.pd_offsets}: pass pd_offsets [{n}, {layout.pd_offsets}]")
        parts.append(pd_offsets.to(torch.float32))
    return torch.cat(parts, dim=-1)


def heading_frame_vectors(root_rot: torch.Tensor, vectors: torch.Tensor) -> torch.Tensor:
    """World vectors [N, ..., 3] expressed in each world's heading frame (root yaw removed)."""
    h = quat_from_yaw(quat_yaw(root_rot))
    h = h.reshape(h.shape[0], *([1] * (vectors.dim() - 2)), 4).expand(*vectors.shape[:-1], 4)
    return quat_apply_inverse(h, vectors)
