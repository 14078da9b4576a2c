"""Batched kinematics with rotation matrices: whole-body and short-chain forward kinematics, and
damped-least-squares inverse kinematics of a chain (a leg, an arm).

Matrices rather than quaternions here because composing 3×3 matrices is one batched matmul, which makes
the generator's many kinematic passes several times cheaper on the CPU; results agree with
:class:`omnigrasp.sim.HumanoidKinematics` to float precision (checked in the tests).
"""

from __future__ import annotations

import torch

from ..sim import HumanoidSpec


def euler_xyz_to_matrix(e: torch.Tensor) -> torch.Tensor:
    """Rotation matrices [..., 3, 3] of hinge angles [..., 3]: R = Rx(a)·Ry(b)·Rz(c) (the humanoid's joints)."""
    ca, cb, cc = torch.cos(e).unbind(-1)
    sa, sb, sc = torch.sin(e).unbind(-1)
    return torch.stack(
        (
            cb * cc, -cb * sc, sb,
            sa * sb * cc + ca * sc, ca * cc - sa * sb * sc, -sa * cb,
            sa * sc - ca * sb * cc, ca * sb * sc + sa * cc, ca * cb,
        ),
        dim=-1,
    ).reshape(*e.shape[:-1], 3, 3)  # fmt: skip


def matrix_to_euler_xyz(m: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`euler_xyz_to_matrix`: angles (a, b, c) with b in [−π/2, π/2]."""
    b = torch.asin(m[..., 0, 2].clamp(-1.0, 1.0))
    a = torch.atan2(-m[..., 1, 2], m[..., 2, 2])
    c = torch.atan2(-m[..., 0, 1], m[..., 0, 0])
    return torch.stack((a, b, c), dim=-1)


def yaw_matrix(yaw: torch.Tensor) -> torch.Tensor:
    """Rotations [..., 3, 3] about z."""
    c, s = torch.cos(yaw), torch.sin(yaw)
    z, o = torch.zeros_like(yaw), torch.ones_like(yaw)
    return torch.stack((c, -s, z, s, c, z, z, z, o), dim=-1).reshape(*yaw.shape, 3, 3)


def matrix_to_quat(m: torch.Tensor) -> torch.Tensor:
    """Unit quaternions [..., 4] (xyzw, w ≥ 0) of rotation matrices [..., 3, 3]."""
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    cand = torch.stack(
        (
            1.0 + m00 + m11 + m22,  # w largest
            1.0 + m00 - m11 - m22,  # x largest
            1.0 - m00 + m11 - m22,  # y largest
            1.0 - m00 - m11 + m22,  # z largest
        ),
        dim=-1,
    )
    k = cand.argmax(-1, keepdim=True)
    r = cand.gather(-1, k).clamp_min(1e-12).sqrt()  # 2·|largest component|
    q_w = torch.stack((m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1], cand[..., 0]), -1)
    q_x = torch.stack((cand[..., 1], m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 2, 1] - m[..., 1, 2]), -1)
    q_y = torch.stack((m[..., 0, 1] + m[..., 1, 0], cand[..., 2], m[..., 1, 2] + m[..., 2, 1], m[..., 0, 2] - m[..., 2, 0]), -1)
    q_z = torch.stack((m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], cand[..., 3], m[..., 1, 0] - m[..., 0, 1]), -1)
    q = torch.stack((q_w, q_x, q_y, q_z), dim=-2).gather(-2, k[..., None].expand(*k.shape[:-1], 1, 4)).squeeze(-2)
    q = q / (2.0 * r)
    q = torch.where(q[..., 3:] < 0, -q, q)
    return q / q.norm(dim=-1, keepdim=True)


class MatrixKinematics:
    """Whole-body forward kinematics of a :class:`HumanoidSpec` with rotation matrices (same result as
    :class:`omnigrasp.sim.HumanoidKinematics`, faster on the CPU)."""

    def __init__(self, spec: HumanoidSpec, device: str | torch.device = "cpu"):
        self.spec = spec
        self.parents = [int(p) for p in spec.parent_indices()]
        self.offsets = torch.tensor([b.pos for b in spec.bodies], dtype=torch.float32, device=device)

    def forward(self, root_pos: torch.Tensor, root_mat: torch.Tensor, dof_q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Body positions [N, 52, 3] and rotation matrices [N, 52, 3, 3] of root poses and hinge angles [N, 153]."""
        local = euler_xyz_to_matrix(dof_q.reshape(dof_q.shape[0], -1, 3))
        pos = [root_pos]
        mat = [root_mat]
        for b in range(1, len(self.parents)):
            p = self.parents[b]
            mat.append(mat[p] @ local[:, b - 1])
            pos.append(pos[p] + mat[p] @ self.offsets[b])
        return torch.stack(pos, 1), torch.stack(mat, 1)


def chain_forward(
    base_pos: torch.Tensor,
    base_mat: torch.Tensor,
    offsets: torch.Tensor,
    q: torch.Tensor,
    end_offset: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Forward kinematics of a serial chain of m 3-hinge joints hanging from a posed base body.

    Args:
        base_pos, base_mat: base body pose [B, 3], [B, 3, 3].
        offsets: joint body origins in their parents' frames [B, m, 3] (the first in the base's frame).
        q: hinge angles [B, m, 3] (x, y, z per joint, as the humanoid's joints).
        end_offset: end point in the last joint body's frame [B, 3].

    Returns:
        joint_pos [B, m, 3], joint rotations [B, m, 3, 3], hinge world axes [B, m, 3, 3] (axis k of
        joint j at [:, j, k]) and the end point [B, 3].
    """
    pos, mats, axes = [], [], []
    p, r = base_pos, base_mat
    ca, sa = torch.cos(q[..., 0]), torch.sin(q[..., 0])
    cb, sb = torch.cos(q[..., 1]), torch.sin(q[..., 1])
    local = euler_xyz_to_matrix(q)
    zero = torch.zeros_like(ca)
    # hinge axes in the parent frame: x; Rx(a)·y; Rx(a)·Ry(b)·z
    ax_y = torch.stack((zero, ca, sa), -1)
    ax_z = torch.stack((sb, -sa * cb, ca * cb), -1)
    for j in range(offsets.shape[1]):
        p = p + (r @ offsets[:, j, :, None])[..., 0]
        ax = torch.stack((r[..., 0], (r @ ax_y[:, j, :, None])[..., 0], (r @ ax_z[:, j, :, None])[..., 0]), dim=1)
        r = r @ local[:, j]
        pos.append(p)
        mats.append(r)
        axes.append(ax)
    end = p + (r @ end_offset[..., None])[..., 0]
    return torch.stack(pos, 1), torch.stack(mats, 1), torch.stack(axes, 1), end


def solve_chain_ik(
    base_pos: torch.Tensor,
    base_mat: torch.Tensor,
    offsets: torch.Tensor,
    end_offset: torch.Tensor,
    target: torch.Tensor,
    q0: torch.Tensor,
    active: list[int],
    lower: torch.Tensor,
    upper: torch.Tensor,
    q_ref: torch.Tensor,
    *,
    iters: int = 10,
    damping: float = 1e-4,
    reg: float = 1e-4,
    max_step: float = 0.35,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Hinge angles that put a chain's end point on ``target`` [B, 3], by damped least squares.

    Each iteration solves (JᵀJ + λ·I)·Δ = Jᵀ·e + reg·(q_ref − q), λ = damping + reg + 0.05·|e|², over the
    ``active`` hinges (flat indices 3·joint + axis), limits each step to ``max_step`` [rad] and clamps to
    [lower, upper] ([B, 3m] [rad]). ``reg`` pulls redundant directions (the knee's or elbow's swivel)
    toward ``q_ref``; the error-dependent damping keeps out-of-reach targets stable. Inactive hinges keep
    their ``q0`` values. Returns the angles [B, m, 3] and the remaining error [B] [m].
    """
    b, m = q0.shape[0], q0.shape[1]
    q = q0.reshape(b, 3 * m).clone()
    idx = torch.tensor(active, device=q.device)
    lo, hi = lower[:, idx], upper[:, idx]
    ref = q_ref.reshape(b, 3 * m)[:, idx]
    eye = torch.eye(len(active), dtype=q.dtype, device=q.device)
    joint_of = torch.tensor([a // 3 for a in active], device=q.device)
    axis_of = torch.tensor([a % 3 for a in active], device=q.device)
    for _ in range(iters):
        jp, _, axes, end = chain_forward(base_pos, base_mat, offsets, q.reshape(b, m, 3), end_offset)
        err = target - end
        cols = torch.cross(axes[:, joint_of, axis_of], (end[:, None] - jp[:, joint_of]), dim=-1)  # [B, n, 3]
        jac = cols.transpose(1, 2)  # [B, 3, n]
        qa = q[:, idx]
        lam = damping + reg + 0.05 * err.square().sum(-1)
        lhs = cols @ jac + lam[:, None, None] * eye
        rhs = (cols @ err[..., None])[..., 0] + reg * (ref - qa)
        step = torch.linalg.solve(lhs, rhs).clamp(-max_step, max_step)
        q[:, idx] = torch.minimum(torch.maximum(qa + step, lo), hi)
    _, _, _, end = chain_forward(base_pos, base_mat, offsets, q.reshape(b, m, 3), end_offset)
    return q.reshape(b, m, 3), (target - end).norm(dim=-1)
