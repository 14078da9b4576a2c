"""Whole-upper-body inverse kinematics that puts one or both wrists at given 6-D poses.

The humanoid stands on its straight legs; the trunk (Torso, Spine, Chest), the collars, shoulders, elbows and
wrists of the reaching arms move; an arm that does not reach hangs relaxed. Damped least squares on the
geometric Jacobian of the two chains pelvis → Torso → Spine → Chest → Thorax → Shoulder → Elbow → Wrist, whose
trunk hinges both chains share, within natural ranges of motion, pulled toward a relaxed standing pose in the
redundant directions. Used to start grasp episodes with the hands at their pre-grasp (``omnigrasp.rl``).
"""

from __future__ import annotations

import math

import torch

from ..sim import HumanoidSpec
from ._ik import chain_forward
from ._synergies import MIRROR_SIGN

_D = math.pi / 180.0

# Natural ranges [deg], left convention, per axis (x, y, z); right-side joints are mirrored.
TRUNK_RANGE = ((-10.0, 10.0), (-5.0, 25.0), (-15.0, 15.0))
"""Each of Torso, Spine and Chest: lateral bend (x), flexion (y, forward +), twist (z)."""
THORAX_RANGE = ((-15.0, 15.0), (-15.0, 15.0), (-20.0, 20.0))
SHOULDER_RANGE = ((-170.0, 170.0), (-65.0, 65.0), (-130.0, 80.0))
ELBOW_RANGE = ((0.0, 0.0), (0.0, 0.0), (-145.0, -3.0))
WRIST_RANGE = ((-70.0, 70.0), (-110.0, 60.0), (-35.0, 35.0))

RELAXED_ARM = (-70.0, 0.0, 3.0, -20.0)
"""Shoulder (x, y, z) and elbow flexion (z) of a relaxed hanging arm [deg], left convention."""

TRUNK = ("Torso", "Spine", "Chest")
ARM = ("Thorax", "Shoulder", "Elbow", "Wrist")


def _mirrored(rng: tuple[tuple[float, float], ...], side: int) -> tuple[list[float], list[float]]:
    lo = [r[0] * _D for r in rng]
    hi = [r[1] * _D for r in rng]
    if side == 1:
        lo, hi = ([min(a * s, b * s) for a, b, s in zip(lo, hi, MIRROR_SIGN)],
                  [max(a * s, b * s) for a, b, s in zip(lo, hi, MIRROR_SIGN)])  # fmt: skip
    return lo, hi


def relaxed_standing_pose(spec: HumanoidSpec) -> torch.Tensor:
    """Hinge angles [153] of standing upright with both arms hanging relaxed (elbows slightly bent)."""
    q = torch.zeros(spec.dof_count)
    for s, side in enumerate("LR"):
        sign = torch.tensor(MIRROR_SIGN) if s else torch.ones(3)
        sh = spec.body_index(f"{side}_Shoulder") - 1
        el = spec.body_index(f"{side}_Elbow") - 1
        q[3 * sh : 3 * sh + 3] = torch.tensor(RELAXED_ARM[:3]) * _D * sign
        q[3 * el + 2] = RELAXED_ARM[3] * _D * sign[2]
    return q


def rotation_log(m: torch.Tensor) -> torch.Tensor:
    """Axis-angle vectors [..., 3] of rotation matrices [..., 3, 3] (angle in [0, π))."""
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    angle = torch.acos(((tr - 1.0) * 0.5).clamp(-1.0 + 1e-6, 1.0 - 1e-6))
    v = torch.stack((m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]), dim=-1)
    scale = torch.where(angle < 1e-4, torch.full_like(angle, 0.5), angle / (2.0 * torch.sin(angle)))
    return v * scale[..., None]


class ReachSolver:
    """Solves the trunk and arm hinges that put the wrists at target poses, for a batch of problems.

    Args:
        spec: the humanoid.
        device: torch device of the solve.
    """

    def __init__(self, spec: HumanoidSpec, device: str | torch.device = "cpu"):
        self.spec = spec
        self.device = torch.device(device)
        pos = {b.name: torch.tensor(b.pos, dtype=torch.float32) for b in spec.bodies}
        self.offsets = torch.stack(
            [torch.stack([pos[n] for n in TRUNK] + [pos[f"{side}_{n}"] for n in ARM]) for side in "LR"]
        ).to(self.device)  # [2 sides, 7 joints, 3]
        self.trunk_joints = [spec.body_index(n) - 1 for n in TRUNK]
        self.arm_joints = [[spec.body_index(f"{side}_{n}") - 1 for n in ARM] for side in "LR"]
        lo, hi = [], []
        for rng in (TRUNK_RANGE,) * 3:
            a, b = _mirrored(rng, 0)
            lo += a
            hi += b
        for s in range(2):
            for rng in (THORAX_RANGE, SHOULDER_RANGE, ELBOW_RANGE, WRIST_RANGE):
                a, b = _mirrored(rng, s)
                lo += a
                hi += b
        self.lower = torch.tensor(lo, device=self.device)  # [9 + 2·12] trunk, left arm, right arm
        self.upper = torch.tensor(hi, device=self.device)
        self.relaxed = relaxed_standing_pose(spec).to(self.device)

    @property
    def variable_dofs(self) -> list[int]:
        """Humanoid DoF index of each solve variable: trunk (9), left arm (12), right arm (12)."""
        dofs = [3 * j + k for j in self.trunk_joints for k in range(3)]
        for side in range(2):
            dofs += [3 * j + k for j in self.arm_joints[side] for k in range(3)]
        return dofs

    def wrist_poses(self, root_pos: torch.Tensor, root_mat: torch.Tensor, x: torch.Tensor):
        """Wrist positions [B, 2, 3], rotations [B, 2, 3, 3], hinge positions [B, 2, 7, 3] and world hinge axes
        [B, 2, 7, 3, 3] of the solve variables x [B, 33]."""
        b = x.shape[0]
        out = []
        for s in range(2):
            q = torch.cat([x[:, :9], x[:, 9 + 12 * s : 21 + 12 * s]], dim=1).reshape(b, 7, 3)
            jp, jm, axes, end = chain_forward(
                root_pos, root_mat, self.offsets[s].expand(b, 7, 3), q, torch.zeros(b, 3, device=x.device)
            )
            out.append((end, jm[:, -1], jp, axes))
        return tuple(torch.stack(t, dim=1) for t in zip(*out))

    def solve(
        self,
        root_pos: torch.Tensor,
        root_mat: torch.Tensor,
        target_pos: torch.Tensor,
        target_mat: torch.Tensor,
        reach: torch.Tensor,
        *,
        iters: int = 60,
        rot_weight: float = 0.3,
        damping: float = 1e-3,
        reg: float = 2e-3,
        max_step: float = 0.2,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Hinge angles [B, 153] that put the reaching wrists at their targets.

        Args:
            root_pos, root_mat: the pelvis pose [B, 3], [B, 3, 3] (legs straight, as the standing pose).
            target_pos, target_mat: wrist body targets [B, 2, 3], [B, 2, 3, 3] (left, right).
            reach: [B, 2] bool, which wrists have a target (a wrist without one keeps the relaxed arm).
            iters: damped-least-squares iterations.
            rot_weight: weight of a radian of wrist rotation error against a metre of position error.
            damping, reg: Levenberg damping and the pull toward the relaxed pose in redundant directions (it fades
                to 0 over the first 60 % of the iterations).
            max_step: largest change of a hinge per iteration [rad].

        Returns:
            (hinge angles [B, 153] from the relaxed standing pose with the variables solved, wrist position
            errors [B, 2] [m], wrist rotation errors [B, 2] [rad]; both 0 where a wrist does not reach).
        """
        dev = self.device
        b = root_pos.shape[0]
        dofs = torch.tensor(self.variable_dofs, device=dev)
        ref = self.relaxed[dofs].expand(b, -1)
        x = ref.clone()
        reach = reach.to(dev).bool()
        wmask = reach.float()
        # reaching arms start raised forward, which keeps the DLS away from the hanging arm's singular pose
        for s in range(2):
            cols = slice(9 + 12 * s + 3, 9 + 12 * s + 6)  # shoulder: 20° down from horizontal, 60° forward
            start = torch.tensor([-20.0 * _D, 0.0, -60.0 * _D], device=dev)
            start = start * (torch.tensor(MIRROR_SIGN, device=dev) if s else 1.0)
            x[:, cols] = torch.where(reach[:, s : s + 1], start.expand(b, 3), x[:, cols])
        n = x.shape[1]
        eye = torch.eye(n, device=dev)
        for i in range(iters):
            # the pull toward the relaxed pose shapes the solution early and fades out, so the targets are met
            pull = reg * max(0.0, 1.0 - i / (0.6 * iters))
            end, rot, jp, axes = self.wrist_poses(root_pos, root_mat, x)
            e_pos = (target_pos - end) * wmask[..., None]
            e_rot = rotation_log(target_mat @ rot.transpose(-1, -2)) * wmask[..., None] * rot_weight
            rows = []
            for s in range(2):
                ax = axes[:, s].reshape(b, 21, 3)  # [B, 7 joints × 3 hinges, 3]
                lever = end[:, s, None] - jp[:, s].repeat_interleave(3, dim=1)
                jpos = torch.cross(ax, lever, dim=-1)  # [B, 21, 3]
                full_p = torch.zeros(b, n, 3, device=dev)
                full_r = torch.zeros(b, n, 3, device=dev)
                idx = list(range(9)) + list(range(9 + 12 * s, 21 + 12 * s))
                full_p[:, idx] = jpos
                full_r[:, idx] = ax * rot_weight
                w = wmask[:, s, None, None]
                rows += [full_p * w, full_r * w]
            jac = torch.cat(rows, dim=2)  # [B, n, 12]
            err = torch.cat([e_pos[:, 0], e_rot[:, 0], e_pos[:, 1], e_rot[:, 1]], dim=1)  # [B, 12]
            lam = damping + pull + 0.05 * err.square().sum(-1)
            lhs = jac @ jac.transpose(1, 2) + lam[:, None, None] * eye
            rhs = (jac @ err[..., None])[..., 0] + pull * (ref - x)
            step = torch.linalg.solve(lhs, rhs).clamp(-max_step, max_step)
            x = torch.minimum(torch.maximum(x + step, self.lower), self.upper)
        end, rot, _, _ = self.wrist_poses(root_pos, root_mat, x)
        pos_err = (target_pos - end).norm(dim=-1) * wmask
        rot_err = rotation_log(target_mat @ rot.transpose(-1, -2)).norm(dim=-1) * wmask
        q = self.relaxed.expand(b, -1).clone()
        # an arm that does not reach stays relaxed
        for s in range(2):
            cols = torch.arange(9 + 12 * s, 21 + 12 * s, device=dev)
            x[:, cols] = torch.where(reach[:, s : s + 1], x[:, cols], ref[:, cols])
        q[:, dofs] = x
        return q, pos_err, rot_err
