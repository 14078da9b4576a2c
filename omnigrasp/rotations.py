"""Batched rotation math in torch. Quaternions are (x, y, z, w) everywhere, as in Warp and Newton."""

from __future__ import annotations

import torch

__all__ = [
    "axis_angle_to_quat",
    "euler_xyz_to_quat",
    "normalize",
    "quat_angle",
    "quat_apply",
    "quat_apply_inverse",
    "quat_conjugate",
    "quat_from_yaw",
    "quat_mul",
    "quat_to_axis_angle",
    "quat_to_euler_xyz",
    "quat_to_matrix",
    "quat_to_tan_norm",
    "quat_yaw",
    "slerp",
]


def normalize(q: torch.Tensor, eps: float = 1e-9) -> torch.Tensor:
    return q / q.norm(dim=-1, keepdim=True).clamp_min(eps)


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product a ⊗ b (apply b first, then a)."""
    ax, ay, az, aw = a.unbind(-1)
    bx, by, bz, bw = b.unbind(-1)
    return torch.stack(
        (
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ),
        dim=-1,
    )


def quat_conjugate(q: torch.Tensor) -> torch.Tensor:
    return torch.cat((-q[..., :3], q[..., 3:]), dim=-1)


def quat_apply(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors v [..., 3] by unit quaternions q [..., 4]."""
    xyz, w = q[..., :3], q[..., 3:]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v + w * t + torch.cross(xyz, t, dim=-1)


def quat_apply_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors by the inverse of q."""
    return quat_apply(quat_conjugate(q), v)


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrices [..., 3, 3] of unit quaternions."""
    x, y, z, w = q.unbind(-1)
    return torch.stack(
        (
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ),
        dim=-1,
    ).reshape(*q.shape[:-1], 3, 3)


def quat_to_tan_norm(q: torch.Tensor) -> torch.Tensor:
    """6D rotation representation [..., 6]: the rotated x axis (tangent) and z axis (normal)."""
    ref_t = torch.zeros_like(q[..., :3])
    ref_t[..., 0] = 1.0
    ref_n = torch.zeros_like(q[..., :3])
    ref_n[..., 2] = 1.0
    return torch.cat((quat_apply(q, ref_t), quat_apply(q, ref_n)), dim=-1)


def axis_angle_to_quat(aa: torch.Tensor) -> torch.Tensor:
    """Quaternions of axis-angle vectors [..., 3] (angle = norm)."""
    angle = aa.norm(dim=-1, keepdim=True)
    half = 0.5 * angle
    # sin(h)/angle, with its limit 0.5 at angle → 0
    k = torch.where(angle > 1e-8, torch.sin(half) / angle.clamp_min(1e-8), 0.5 - angle * angle / 48.0)
    return torch.cat((aa * k, torch.cos(half)), dim=-1)


def quat_to_axis_angle(q: torch.Tensor) -> torch.Tensor:
    """Axis-angle vectors [..., 3] of quaternions (shortest rotation, angle in [0, π])."""
    q = torch.where(q[..., 3:] < 0, -q, q)
    s = q[..., :3].norm(dim=-1, keepdim=True)
    angle = 2.0 * torch.atan2(s, q[..., 3:])
    k = torch.where(s > 1e-8, angle / s.clamp_min(1e-8), 2.0 + 0.0 * s)
    return q[..., :3] * k


def quat_angle(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Angle [rad] of the rotation between a and b, in [0, π]."""
    d = (a * b).sum(-1).abs().clamp(max=1.0)
    return 2.0 * torch.acos(d)


def euler_xyz_to_quat(e: torch.Tensor) -> torch.Tensor:
    """Intrinsic x-then-y-then-z Euler angles [..., 3] to quaternions: R = Rx(a)·Ry(b)·Rz(c).

    This is the rotation of the humanoid's 3-hinge joints (Newton D6 / MuJoCo hinge order x, y, z).
    """
    zeros = torch.zeros_like(e[..., 0])

    def axis_quat(angle, k):
        h = 0.5 * angle
        parts = [zeros, zeros, zeros]
        parts[k] = torch.sin(h)
        return torch.stack((*parts, torch.cos(h)), dim=-1)

    return quat_mul(quat_mul(axis_quat(e[..., 0], 0), axis_quat(e[..., 1], 1)), axis_quat(e[..., 2], 2))


def quat_to_euler_xyz(q: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`euler_xyz_to_quat`: angles (a, b, c) with b in [−π/2, π/2]."""
    m = quat_to_matrix(q)
    # R = Rx(a) Ry(b) Rz(c): R[0,2] = sin b, R[1,2] = -sin a cos b, R[2,2] = cos a cos b,
    # R[0,1] = -cos b sin c, R[0,0] = cos b cos c
    b = torch.asin(m[..., 0, 2].clamp(-1.0, 1.0))
    a = torch.atan2(-m[..., 1, 2], m[..., 2, 2])
    c = torch.atan2(-m[..., 0, 1], m[..., 0, 0])
    return torch.stack((a, b, c), dim=-1)


def quat_yaw(q: torch.Tensor) -> torch.Tensor:
    """Heading angle [rad] about z of the rotated x axis."""
    x, y, z, w = q.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_from_yaw(yaw: torch.Tensor) -> torch.Tensor:
    """Rotations about z by ``yaw``."""
    h = 0.5 * yaw
    z = torch.zeros_like(h)
    return torch.stack((z, z, torch.sin(h), torch.cos(h)), dim=-1)


def slerp(a: torch.Tensor, b: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """Spherical interpolation from a (t = 0) to b (t = 1); t broadcasts against [..., 1]."""
    if t.dim() == a.dim() - 1:
        t = t.unsqueeze(-1)
    d = (a * b).sum(-1, keepdim=True)
    b = torch.where(d < 0, -b, b)
    d = d.abs().clamp(max=1.0)
    theta = torch.acos(d)
    s = torch.sin(theta)
    small = s < 1e-6
    wa = torch.where(small, 1.0 - t, torch.sin((1.0 - t) * theta) / s.clamp_min(1e-6))
    wb = torch.where(small, t, torch.sin(t * theta) / s.clamp_min(1e-6))
    return normalize(wa * a + wb * b)
