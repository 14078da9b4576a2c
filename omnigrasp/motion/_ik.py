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


def swivel_target(
    root: torch.Tensor, a: torch.Tensor, b: torch.Tensor, target: torch.Tensor, prefer: torch.Tensor
) -> torch.Tensor:
    """Where the middle joint (elbow, knee) of a two-link chain should be for the end to reach ``target``.

    The middle joint lies on a circle about the root→target axis (link lengths root–mid ``a`` and mid–end
    ``b`` [B]); of that circle the point nearest the ``prefer`` direction [B, 3] is taken (elbow down
    and out, knee forward). Targets out of reach are pulled in to 99.9 % of the reach.
    """
    axis = target - root
    d = axis.norm(dim=-1).clamp(min=(a - b).abs() + 1e-4, max=0.999 * (a + b))
    u = axis / axis.norm(dim=-1, keepdim=True).clamp_min(1e-9)
    along = (a * a - b * b + d * d) / (2.0 * d)
    radius = (a * a - along * along).clamp_min(0.0).sqrt()
    v = prefer - (prefer * u).sum(-1, keepdim=True) * u
    v = v / v.norm(dim=-1, keepdim=True).clamp_min(1e-6)
    return root + u * along[:, None] + v * radius[:, None]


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
    mid_target: torch.Tensor | None = None,
    mid_weight: float = 0.3,
    iters: int = 10,
    damping: float = 1e-4,
    reg: float = 1e-3,
    max_step: float = 0.35,
) -> torch.Tensor:
    """Hinge angles that put a chain's end point on ``target`` [B, 3], by damped least squares.

    Each iteration solves (JᵀJ + λ·I)·Δ = Jᵀ·e + reg·(q_ref − q), λ = damping + reg + 0.05·|e|², over the
    ``active`` hinges (flat indices 3·joint + axis), limits each step to ``max_step`` [rad] and clamps to
    [lower, upper] ([B, 3m] [rad]). With ``mid_target`` [B, 3] the origin of the second joint (elbow,
    knee) is also pulled there with weight ``mid_weight`` (see :func:`swivel_target`), which fixes the
    chain's swivel; ``reg`` pulls any other redundant direction toward ``q_ref``; the error-dependent
    damping keeps out-of-reach targets stable. Inactive hinges keep their ``q0`` values. Returns the
    angles [B, m, 3].
    """
    b, m = q0.shape[0], q0.shape[1]
    q = q0.reshape(b, 3 * m).clone()
    idx = torch.tensor(active, device=q.device)
    lo, hi = lower[:, idx], upper[:, idx]
    ref = q_ref.reshape(b, 3 * m)[:, idx]
    eye = torch.eye(len(active), dtype=q.dtype, device=q.device)
    joint_of = torch.tensor([a // 3 for a in active], device=q.device)
    axis_of = torch.tensor([a % 3 for a in active], device=q.device)
    moves_mid = (joint_of < 1).to(q.dtype)[None, :, None]  # only hinges of the first joint move the second's origin
    w = mid_weight**0.5
    for _ in range(iters):
        jp, _, axes, end = chain_forward(base_pos, base_mat, offsets, q.reshape(b, m, 3), end_offset)
        err = target - end
        ax = axes[:, joint_of, axis_of]
        cols = torch.cross(ax, end[:, None] - jp[:, joint_of], dim=-1)  # [B, n, 3]
        qa = q[:, idx]
        lam = damping + reg + 0.05 * err.square().sum(-1)
        lhs = cols @ cols.transpose(1, 2)
        rhs = (cols @ err[..., None])[..., 0]
        if mid_target is not None:
            mid_cols = w * moves_mid * torch.cross(ax, jp[:, 1:2] - jp[:, joint_of], dim=-1)
            lhs = lhs + mid_cols @ mid_cols.transpose(1, 2)
            rhs = rhs + (mid_cols @ (w * (mid_target - jp[:, 1]))[..., None])[..., 0]
        lhs = lhs + lam[:, None, None] * eye
        rhs = rhs + reg * (ref - qa)
        step = torch.linalg.solve(lhs, rhs).clamp(-max_step, max_step)
        q[:, idx] = torch.minimum(torch.maximum(qa + step, lo), hi)
    return q.reshape(b, m, 3)
