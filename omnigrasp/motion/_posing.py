"""Whole-body posing: task-space channels per frame (feet, centre of mass, posture, hand targets) → hinges.

The generator describes a motion by what a person controls: where the feet stand, where the centre of
mass goes, the trunk posture, where the hands reach, where the eyes look, how the fingers close. This
module turns those channels into the humanoid's root pose and 153 hinge angles. Each frame:

1. pelvis rotation from heading, pitch and roll; spine, collar, neck and head angles from the posture
   and the gaze target;
2. legs by damped least squares (hip 3 hinges + knee flexion, knee pointing along the foot) so each
   ankle sits on its foot target, ankles analytically so each foot lies flat at its yaw; the pelvis is
   lowered (smoothly) wherever a leg would have to stretch beyond 99.7 % of its length;
3. arms by damped least squares (shoulder 3 hinges + elbow flexion, elbow down and out) so the grasp
   point in front of each palm reaches a blend of its idle position (hanging as from an upright
   trunk, whatever the trunk does) and the reach target;
4. the whole-body centre of mass by forward kinematics, the pelvis moved horizontally so it lands on
   its target (over the support feet), and steps 2–3 again.

Frames are solved in time order, many clips side by side, each frame starting from the one before, so
the angles are continuous and a few iterations per frame suffice.

Angles of left-side joints are given in the left convention; right-side ones are their mirror images
((x, y, z) → (−x, y, −z)), so one set of ranges and templates serves both sides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from ..rotations import normalize, quat_from_yaw, quat_mul, quat_to_matrix
from ..sim import HumanoidSpec
from ._geometry import BodyGeometry
from ._ik import MatrixKinematics, chain_forward, matrix_to_euler_xyz, solve_chain_ik, swivel_target, yaw_matrix
from ._synergies import MIRROR_SIGN, hand_dof_indices

_D = math.pi / 180.0

# Natural ranges used by the generator [deg], left convention, per axis (x, y, z). The humanoid's own body
# hinge limits are ±180°; these keep generated poses human. The shoulder's are wide on purpose: its x-y-z
# chart locks at y = ±90° (humeral twist) and tight x / z limits near there make the solution flip
# branches, so x and z are wide, y stays well off the lock, and the elbow swivel target keeps arm poses
# natural.
HIP_RANGE = ((-30.0, 45.0), (-125.0, 25.0), (-35.0, 35.0))
KNEE_RANGE = ((0.0, 0.0), (0.0, 140.0), (0.0, 0.0))
ANKLE_RANGE = ((-35.0, 35.0), (-45.0, 45.0), (-35.0, 35.0))
SHOULDER_RANGE = ((-170.0, 170.0), (-65.0, 65.0), (-130.0, 80.0))
ELBOW_RANGE = ((0.0, 0.0), (0.0, 0.0), (-145.0, -3.0))
WRIST_RANGE = ((-55.0, 55.0), (-110.0, 35.0), (-25.0, 25.0))

SPINE_SHARE = (0.3, 0.3, 0.4)
"""How the trunk's lateral bend, flexion and twist divide over Torso, Spine and Chest."""
NECK_SHARE = 0.4
"""Share of the gaze yaw / pitch taken by the neck (the head takes the rest)."""
LEG_STRETCH = 0.997
"""Largest hip-to-ankle distance the pelvis height allows, as a fraction of the straight leg."""


@dataclass
class PoseChannels:
    """Task-space description of frames (world frame unless noted; left-convention angles [rad]).

    Shapes below are per frame batch [F, ...]; :meth:`Poser.solve` takes [C, T, ...] (clips × frames).
    """

    base_yaw: torch.Tensor
    """Heading of the body [F] [rad]."""
    foot_pos: torch.Tensor
    """Ankle body origin targets [F, 2, 3] (left, right) [m]."""
    foot_yaw: torch.Tensor
    """Foot headings [F, 2] [rad] (feet stay flat)."""
    com_target: torch.Tensor
    """Where the centre of mass should project on the floor [F, 2] [m]."""
    pelvis_height: torch.Tensor
    """Desired pelvis height [F] [m] (lowered where the legs cannot reach)."""
    pelvis_tilt: torch.Tensor
    """Pelvis yaw offset from the heading, pitch (forward +), roll [F, 3] [rad]."""
    spine: torch.Tensor
    """Trunk lateral bend (x), flexion (y, forward +) and twist (z) in total over three joints [F, 3] [rad]."""
    gaze: torch.Tensor
    """Point the eyes look at [F, 3] [m]."""
    thorax: torch.Tensor
    """Collar angles [F, 2, 3] [rad]."""
    arm_idle: torch.Tensor
    """Idle shoulder (x, y, z) and elbow flexion (z) angles [F, 2, 4] [rad]."""
    wrist: torch.Tensor
    """Wrist angles [F, 2, 3] [rad]."""
    reach: torch.Tensor
    """Reach weights [F, 2]: 0 keeps the idle arm, 1 puts the grasp point on the target."""
    reach_target: torch.Tensor
    """Grasp-point targets [F, 2, 3] [m]."""
    hands: torch.Tensor
    """Finger angles [F, 2, 45] [rad] (hand-body order)."""


def _ranges(rng: tuple[tuple[float, float], ...], side: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(lower, upper) [3] [rad] of a left-convention range for side 0 (left) or 1 (right, mirrored)."""
    lo = torch.tensor([r[0] for r in rng]) * _D
    hi = torch.tensor([r[1] for r in rng]) * _D
    if side == 1:
        s = torch.tensor(MIRROR_SIGN)
        lo, hi = torch.minimum(lo * s, hi * s), torch.maximum(lo * s, hi * s)
    return lo, hi


def smooth_min(a: torch.Tensor, b: torch.Tensor, k: float) -> torch.Tensor:
    """min(a, b), rounded over a band of width k (exact where |a − b| ≥ k)."""
    h = (k - (a - b).abs()).clamp_min(0.0) / k
    return torch.minimum(a, b) - h * h * k * 0.25


class Poser:
    """Solves :class:`PoseChannels` into root poses and hinge angles for a :class:`HumanoidSpec`."""

    def __init__(self, spec: HumanoidSpec):
        self.spec = spec
        self.fk = MatrixKinematics(spec)
        self.geo = BodyGeometry.from_spec(spec)
        bi = spec.body_index
        self.idx = {n: bi(n) for n in spec.body_names}
        pos = {b.name: torch.tensor(b.pos, dtype=torch.float32) for b in spec.bodies}
        sides = ("L", "R")
        self.leg_offsets = torch.stack([torch.stack([pos[f"{s}_Hip"], pos[f"{s}_Knee"]]) for s in sides])  # [2, 2, 3]
        self.leg_end = torch.stack([pos[f"{s}_Ankle"] for s in sides])  # [2, 3]
        self.leg_length = (self.leg_offsets[:, 1] + self.leg_end).norm(dim=-1)  # straight leg, hip → ankle [2]
        self.spine_offsets = torch.stack([pos["Torso"], pos["Spine"], pos["Chest"]])
        self.thorax_offsets = torch.stack([pos[f"{s}_Thorax"] for s in sides])
        self.neck_offset = pos["Neck"]
        self.arm_offsets = torch.stack(
            [torch.stack([pos[f"{s}_Shoulder"], pos[f"{s}_Elbow"], pos[f"{s}_Wrist"]]) for s in sides]
        )  # [2, 3, 3]
        self.grasp_point = torch.stack([self.grasp_point_local(s) for s in sides])  # [2, 3]
        self.hand_dofs = [hand_dof_indices(spec, s) for s in sides]
        self.mirror = torch.tensor(MIRROR_SIGN)
        self.leg_lo, self.leg_hi = self._chain_limits((HIP_RANGE, KNEE_RANGE))
        self.arm_lo, self.arm_hi = self._chain_limits((SHOULDER_RANGE, ELBOW_RANGE, WRIST_RANGE))
        self.ankle_lo = torch.stack([_ranges(ANKLE_RANGE, s)[0] for s in (0, 1)])
        self.ankle_hi = torch.stack([_ranges(ANKLE_RANGE, s)[1] for s in (0, 1)])

    def grasp_point_local(self, side: str) -> torch.Tensor:
        """The point a hand reaches with, in its wrist frame: 3 cm off the palm centre on the palm side [m]."""
        g = self.spec.bodies[self.spec.body_index(f"{side}_Wrist")].geom
        return torch.tensor(g.at, dtype=torch.float32) + torch.tensor([0.0, 0.0, -0.03])

    @staticmethod
    def _chain_limits(ranges) -> tuple[torch.Tensor, torch.Tensor]:
        lo = torch.stack([torch.cat([_ranges(r, s)[0] for r in ranges]) for s in (0, 1)])
        hi = torch.stack([torch.cat([_ranges(r, s)[1] for r in ranges]) for s in (0, 1)])
        return lo, hi  # [2, 3·joints]

    def _dof(self, body: str) -> slice:
        b = self.idx[body]
        return slice(3 * (b - 1), 3 * b)

    def center_of_mass(self, root_pos: torch.Tensor, root_mat: torch.Tensor, dof: torch.Tensor) -> torch.Tensor:
        """Whole-body centre of mass [F, 3] [m]."""
        pos, mat = self.fk.forward(root_pos, root_mat, dof)
        c = pos + (mat @ self.geo.com_local[..., None])[..., 0]
        return (c * self.geo.mass[:, None]).sum(1) / self.geo.mass.sum()

    # ---- the solve ------------------------------------------------------------------------------
    FIRST_PASSES = (8, 8, 8, 8)
    """DLS iterations per pass on the first frame (a cold start; centre-of-mass correction between passes)."""
    NEXT_PASSES = (2, 2)
    """DLS iterations per pass on later frames, warm-started from the frame before."""
    RAISE_RELAX = 0.001
    """How fast the pelvis raise for folded legs relaxes, per pass [m]."""

    def solve(
        self, ch: PoseChannels, lengths: torch.Tensor, root_pos: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Root positions [C, T, 3], rotations [C, T, 4] and hinge angles [C, T, 153] of C clips.

        ``ch`` holds [C, T, ...] channels, ``lengths`` [C] the frame count of each clip, in descending order
        (frames past a clip's length are ignored). Frames are solved in time order, all clips side by side:
        each frame starts from the previous frame's solution, so joint angles stay continuous (no jumps
        between equivalent inverse-kinematics solutions) and a couple of iterations per frame suffice.
        ``root_pos`` [C, T, 3], if given, is the pelvis's path: the limbs are solved for it, and the pelvis is not
        placed from the centre-of-mass target and the legs' reach (see :func:`smooth_root_path`).
        """
        c_count, t_count = ch.base_yaw.shape
        if bool((lengths[1:] > lengths[:-1]).any()):
            raise ValueError("Poser.solve needs clips sorted by descending length")
        tilt = ch.pelvis_tilt
        root_rot = normalize(
            quat_mul(
                quat_mul(quat_from_yaw(ch.base_yaw + tilt[..., 0]), axis_quat(tilt[..., 1], 1)), axis_quat(tilt[..., 2], 0)
            )
        )
        root_mat = quat_to_matrix(root_rot)
        dof = torch.zeros(c_count, t_count, self.spec.dof_count)
        for k, name in enumerate(("Torso", "Spine", "Chest")):
            dof[..., self._dof(name)] = ch.spine * SPINE_SHARE[k]
        for s, side in enumerate("LR"):
            dof[..., self._dof(f"{side}_Thorax")] = ch.thorax[:, :, s] * (self.mirror if s else 1.0)
            dof[..., self.hand_dofs[s]] = ch.hands[:, :, s] * (self.mirror.repeat(15) if s else 1.0)
        given = root_pos
        root_pos = torch.zeros(c_count, t_count, 3) if given is None else given.clone()
        # state carried from frame to frame (clip-major): leg and arm angles, pelvis offset from the CoM target
        leg_q = torch.zeros(c_count, 2, 2, 3)
        leg_q[..., 1, 1] = 0.3
        arm_q = torch.zeros(c_count, 2, 3, 3)
        offset = torch.tensor([0.027, 0.003]).expand(c_count, 2).clone()  # pelvis − CoM in the rest pose
        raise_z = torch.zeros(c_count)
        fields = PoseChannels.__dataclass_fields__
        for t in range(t_count):
            n = int((lengths > t).sum())
            c = PoseChannels(**{k: getattr(ch, k)[:n, t] for k in fields})
            rm, d = root_mat[:n, t], dof[:n, t]
            lq = leg_q[:n].transpose(0, 1).reshape(2 * n, 2, 3)
            aq = None if t == 0 else arm_q[:n].transpose(0, 1).reshape(2 * n, 3, 3)
            off, rz = offset[:n], raise_z[:n]
            passes = self.FIRST_PASSES if t == 0 else self.NEXT_PASSES
            for p, iters in enumerate(passes):
                if given is None:
                    rp = self._cap_height(torch.cat([c.com_target + off, c.pelvis_height[:, None]], -1), rm, c, rz)
                else:
                    rp = given[:n, t]
                lq, sunk = self._legs(rp, rm, c, lq, d, iters)
                chest_pos, chest_mat = self._chest(rp, rm, d)
                self._gaze(chest_pos, chest_mat, c, d)
                aq = self._arms(chest_pos, chest_mat, c, d, aq, iters)
                if given is None and p < len(passes) - 1:
                    com = self.center_of_mass(rp, rm, d)
                    off = off + c.com_target - com[:, :2]
                    # a leg at its hip limit leaves its foot below the target: raise the pelvis by that much
                    rz = (rz + sunk - self.RAISE_RELAX).clamp_min(0.0)
            root_pos[:n, t] = rp
            leg_q[:n] = lq.reshape(2, n, 2, 3).transpose(0, 1)
            arm_q[:n] = aq.reshape(2, n, 3, 3).transpose(0, 1)
            offset[:n], raise_z[:n] = off, rz
        return root_pos, root_rot, dof

    def _cap_height(self, root_pos: torch.Tensor, root_mat: torch.Tensor, ch: PoseChannels, raise_z: torch.Tensor) -> torch.Tensor:
        """Lower the pelvis where a leg could not reach its foot target with the desired height (and raise it
        by ``raise_z`` where a folded leg could not get its foot down to the target)."""
        z = ch.pelvis_height + raise_z
        for s in range(2):
            hip = root_mat @ self.leg_offsets[s, 0]
            d_xy = (root_pos[:, :2] + hip[:, :2] - ch.foot_pos[:, s, :2]).norm(dim=-1)
            reach = (LEG_STRETCH * self.leg_length[s]) ** 2 - d_xy**2
            cap = ch.foot_pos[:, s, 2] - hip[:, 2] + reach.clamp_min(0.0).sqrt()
            z = smooth_min(z, cap, 0.03)
        return torch.cat([root_pos[:, :2], z[:, None]], dim=-1)

    def _legs(self, root_pos, root_mat, ch: PoseChannels, q0: torch.Tensor, dof: torch.Tensor, iters: int) -> tuple[torch.Tensor, torch.Tensor]:
        f = root_pos.shape[0]
        base_pos = root_pos.repeat(2, 1)
        base_mat = root_mat.repeat(2, 1, 1)
        offsets = self.leg_offsets.repeat_interleave(f, 0)  # [2F, 2, 3]
        end = self.leg_end.repeat_interleave(f, 0)
        target = torch.cat([ch.foot_pos[:, 0], ch.foot_pos[:, 1]])
        lo = self.leg_lo.repeat_interleave(f, 0)
        hi = self.leg_hi.repeat_interleave(f, 0)
        pelvis_yaw = ch.base_yaw + ch.pelvis_tilt[:, 0]
        ref = torch.zeros(2 * f, 2, 3)
        ref[:, 0, 1] = -ch.pelvis_tilt[:, 1].repeat(2)
        ref[:, 0, 2] = wrap_to_pi(torch.cat([ch.foot_yaw[:, 0] - pelvis_yaw, ch.foot_yaw[:, 1] - pelvis_yaw]))
        ref[:, 1, 1] = 0.2
        # knees point along their foot, slightly outward
        hip = base_pos + (base_mat @ offsets[:, 0, :, None])[..., 0]
        yaw = torch.cat([ch.foot_yaw[:, 0], ch.foot_yaw[:, 1]])
        out = torch.cat([torch.ones(f), -torch.ones(f)])
        prefer = torch.stack([torch.cos(yaw) - 0.15 * out * torch.sin(yaw), torch.sin(yaw) + 0.15 * out * torch.cos(yaw), torch.zeros_like(yaw)], -1)
        knee = swivel_target(hip, offsets[:, 1].norm(dim=-1), end.norm(dim=-1), target, prefer)
        q = solve_chain_ik(
            base_pos, base_mat, offsets, end, target, q0, [0, 1, 2, 4], lo, hi, ref, mid_target=knee, mid_weight=0.05, reg=1e-4, iters=iters
        )
        _, jmat, _, ankle_pos = chain_forward(base_pos, base_mat, offsets, q, end)
        sunk = (target[:, 2] - ankle_pos[:, 2]).clamp_min(0.0).reshape(2, f).amax(0)
        flat = yaw_matrix(torch.cat([ch.foot_yaw[:, 0], ch.foot_yaw[:, 1]]))
        ankle = matrix_to_euler_xyz(jmat[:, 1].transpose(1, 2) @ flat)
        ankle = torch.minimum(torch.maximum(ankle, self.ankle_lo.repeat_interleave(f, 0)), self.ankle_hi.repeat_interleave(f, 0))
        for s, side in enumerate("LR"):
            rows = slice(s * f, (s + 1) * f)
            dof[:, self._dof(f"{side}_Hip")] = q[rows, 0]
            dof[:, self._dof(f"{side}_Knee")] = q[rows, 1]
            dof[:, self._dof(f"{side}_Ankle")] = ankle[rows]
        return q, sunk

    def _chest(self, root_pos, root_mat, dof) -> tuple[torch.Tensor, torch.Tensor]:
        f = root_pos.shape[0]
        q = torch.stack([dof[:, self._dof(n)] for n in ("Torso", "Spine", "Chest")], dim=1)
        jp, jm, _, _ = chain_forward(root_pos, root_mat, self.spine_offsets.expand(f, 3, 3), q, torch.zeros(f, 3))
        return jp[:, 2], jm[:, 2]

    def _gaze(self, chest_pos, chest_mat, ch: PoseChannels, dof) -> None:
        eyes = chest_pos + chest_mat @ (self.neck_offset + torch.tensor([0.0, 0.0, 0.2]))
        d = (chest_mat.transpose(1, 2) @ (ch.gaze - eyes)[..., None])[..., 0]
        yaw = torch.atan2(d[:, 1], d[:, 0]).clamp(-70 * _D, 70 * _D)
        pitch = torch.atan2(-d[:, 2], d[:, :2].norm(dim=-1)).clamp(-35 * _D, 55 * _D)
        ang = torch.stack([torch.zeros_like(yaw), pitch, yaw], dim=-1)
        dof[:, self._dof("Neck")] = NECK_SHARE * ang
        dof[:, self._dof("Head")] = (1.0 - NECK_SHARE) * ang

    def _arms(self, chest_pos, chest_mat, ch: PoseChannels, dof, q_prev, iters: int) -> torch.Tensor:
        f = chest_pos.shape[0]
        base_pos, base_mat = [], []
        for s, side in enumerate("LR"):
            q_th = dof[:, self._dof(f"{side}_Thorax")][:, None]
            jp, jm, _, _ = chain_forward(chest_pos, chest_mat, self.thorax_offsets[s].expand(f, 1, 3), q_th, torch.zeros(f, 3))
            base_pos.append(jp[:, 0])
            base_mat.append(jm[:, 0])
        base_pos = torch.cat(base_pos)
        base_mat = torch.cat(base_mat)
        idle = torch.zeros(2 * f, 3, 3)
        for s in range(2):
            rows = slice(s * f, (s + 1) * f)
            sign = self.mirror if s else torch.ones(3)
            idle[rows, 0] = ch.arm_idle[:, s, :3] * sign
            idle[rows, 1, 2] = ch.arm_idle[:, s, 3] * sign[2]
            idle[rows, 2] = ch.wrist[:, s] * sign
        r = torch.cat([ch.reach[:, 0], ch.reach[:, 1]])[:, None]
        offsets = self.arm_offsets.repeat_interleave(f, 0)
        end = self.grasp_point.repeat_interleave(f, 0)
        idle_jp, _, _, idle_end = chain_forward(base_pos, base_mat, offsets, idle, end)
        shoulder, idle_elbow = idle_jp[:, 0], idle_jp[:, 1]
        # idle arms hang as they would from an upright trunk: the idle hand and elbow, relative to the
        # shoulder, turned back from the chest's rotation to the heading's (gravity keeps them down)
        heading = yaw_matrix(ch.base_yaw + ch.pelvis_tilt[:, 0])
        undo = (heading @ chest_mat.transpose(1, 2)).repeat(2, 1, 1)
        hang_end = shoulder + (undo @ (idle_end - shoulder)[..., None])[..., 0]
        hang_elbow = shoulder + (undo @ (idle_elbow - shoulder)[..., None])[..., 0]
        target = torch.lerp(hang_end, torch.cat([ch.reach_target[:, 0], ch.reach_target[:, 1]]), r)
        # reaching elbows go down and out (out = the chest's lateral axis on the arm's side), more out for
        # hands above the shoulder, which keeps the humeral twist away from its lock; link lengths are the
        # idle pose's (the wrist angles are the same)
        out = torch.cat([chest_mat[:, :, 1], -chest_mat[:, :, 1]])
        above = ((target[:, 2] - shoulder[:, 2]) / 0.3).clamp(0.0, 1.0)[:, None]
        prefer = torch.tensor([0.0, 0.0, -1.0]) * (1.0 - 0.7 * above) + (0.6 + 0.9 * above) * out
        swivel = swivel_target(
            shoulder, (idle_elbow - shoulder).norm(dim=-1), (idle_end - idle_elbow).norm(dim=-1), target, prefer
        )
        elbow = torch.lerp(hang_elbow, swivel, r)
        q0 = idle.clone()
        if q_prev is not None:
            q0[:, :2] = q_prev[:, :2]
        lo = self.arm_lo.repeat_interleave(f, 0)
        hi = self.arm_hi.repeat_interleave(f, 0)
        q = solve_chain_ik(
            base_pos, base_mat, offsets, end, target, q0, [0, 1, 2, 5], lo, hi, idle, mid_target=elbow, mid_weight=0.15, reg=1e-3, iters=iters
        )
        for s, side in enumerate("LR"):
            sl = slice(s * f, (s + 1) * f)
            dof[:, self._dof(f"{side}_Shoulder")] = q[sl, 0]
            dof[:, self._dof(f"{side}_Elbow")] = q[sl, 1]
            dof[:, self._dof(f"{side}_Wrist")] = q[sl, 2]
        return q


def wrap_to_pi(a: torch.Tensor) -> torch.Tensor:
    """Angles wrapped to (−π, π]."""
    return torch.remainder(a + math.pi, 2.0 * math.pi) - math.pi


def axis_quat(angle: torch.Tensor, k: int) -> torch.Tensor:
    """Rotations [..., 4] by ``angle`` about coordinate axis ``k`` (0 = x, 1 = y, 2 = z)."""
    h = 0.5 * angle
    z = torch.zeros_like(h)
    parts = [z, z, z]
    parts[k] = torch.sin(h)
    return torch.stack((*parts, torch.cos(h)), dim=-1)


def smooth_root_path(root_pos: torch.Tensor, lengths: torch.Tensor, sigma_frames: float) -> torch.Tensor:
    """The pelvis paths [C, T, 3] low-passed along time by a zero-phase Gaussian of ``sigma_frames``, each clip over
    its own ``lengths`` frames (point-mirrored at both ends: a clip's first and last poses stay where they were).

    :meth:`Poser.solve` places the pelvis frame by frame from the centre-of-mass target and corrects it from the
    frame before (the centre-of-mass offset, the raise of a folded leg): where those corrections change quickly the
    path kinks within a frame or two, accelerations no body can follow (tens of m/s² at a walk's start and stop).
    """
    if sigma_frames <= 0.0:
        return root_pos.clone()
    half = max(1, math.ceil(3.0 * sigma_frames))
    k = torch.arange(-half, half + 1, dtype=root_pos.dtype)
    kernel = torch.exp(-0.5 * (k / sigma_frames) ** 2)
    out = root_pos.clone()
    for c in range(root_pos.shape[0]):
        n = int(lengths[c])
        if n < 2:
            continue
        x = root_pos[c, :n].T[:, None]  # [3, 1, n]
        pad = min(half, n - 1)  # a clip shorter than the kernel takes its middle part
        w = kernel[half - pad : half + pad + 1]
        # point-mirrored about the end frames: a path that moves steadily there is kept, not bent toward a stop
        left = 2.0 * x[..., :1] - x[..., 1 : pad + 1].flip(-1)
        right = 2.0 * x[..., -1:] - x[..., n - 1 - pad : n - 1].flip(-1)
        x = torch.cat([left, x, right], dim=-1)
        out[c, :n] = torch.nn.functional.conv1d(x, (w / w.sum()).view(1, 1, -1))[:, 0].T
    return out
