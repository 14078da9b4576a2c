"""One hand of the humanoid as collision geometry in torch: FK from a wrist pose, closure synergies, frames.

Hand frame conventions of the shipped SMPL-X table (rest pose, wrist frame): the palm faces −z, the thumb
sits on the +x side, right fingers point along −y and left fingers along +y; right fingers flex with +x
rotations, left with −x. The left hand is the right one mirrored through the wrist's xz-plane, so a right
hinge angle (x, y, z) reads (−x, y, −z) on the left.
"""

from __future__ import annotations

import numpy as np
import torch

from ..rotations import quat_apply
from ..sim import HumanoidKinematics, HumanoidSpec
from ._geometric import palm_frame

FINGERS = ("Index", "Middle", "Pinky", "Ring", "Thumb")
"""Finger order of a hand's 15 bodies (three segments each), as in the humanoid table."""

THUMB_OPEN_DEG = (45.0, 95.0, 30.0, -40.0, -16.0)
"""Right thumb at the open end of its closure path: hinges (T1 x, T1 y, T1 z, T2 z, T3 z) [deg]. The thumb
hangs below the palm near the wrist, tip at (0.015, −0.037, −0.086) m in the wrist frame."""
THUMB_CLOSED_DEG = (15.0, 105.0, -20.0, -10.0, 0.0)
"""Right thumb at the closed end of its path [deg]: the tip sweeps along −y (towards the fingertips) to
(0.013, −0.100, −0.061) m, where the index and middle tips pass at half closure: thumb and fingers oppose."""


def matrix_to_quat(m: torch.Tensor) -> torch.Tensor:
    """Unit quaternions (xyzw) of rotation matrices [..., 3, 3] (Shepperd's method, branch-free)."""
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    cands = torch.stack(
        (
            torch.stack((1 + m00 - m11 - m22, m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 2, 1] - m[..., 1, 2]), -1),
            torch.stack((m[..., 0, 1] + m[..., 1, 0], 1 - m00 + m11 - m22, m[..., 1, 2] + m[..., 2, 1], m[..., 0, 2] - m[..., 2, 0]), -1),
            torch.stack((m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], 1 - m00 - m11 + m22, m[..., 1, 0] - m[..., 0, 1]), -1),
            torch.stack((m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1], 1 + m00 + m11 + m22), -1),
        ),
        dim=-2,
    )  # [..., 4 candidates, 4]; candidate k has component k equal to 4·q_k²
    k = torch.stack((m00 - m11 - m22, -m00 + m11 - m22, -m00 - m11 + m22, m00 + m11 + m22), -1).argmax(-1)
    q = cands.gather(-2, k[..., None, None].expand(*k.shape, 1, 4))[..., 0, :]
    q = q / q.norm(dim=-1, keepdim=True)
    return torch.where(q[..., 3:] < 0, -q, q)


class HandModel:
    """Geometry and kinematics of one hand (``side`` "L" or "R") of a humanoid table.

    Sample spheres stand for the collision geoms: points along each finger capsule's segment with its
    radius, and a grid over the palm box's surface with radius 0. Closure synergies interpolate each
    finger's hinges from open (0) to closed (1): the four fingers flex all three segments to their limits,
    the thumb moves along :data:`THUMB_OPEN_DEG` → :data:`THUMB_CLOSED_DEG`.
    """

    def __init__(self, spec: HumanoidSpec, side: str, device: str | torch.device = "cpu", capsule_points: int = 5):
        if side not in ("L", "R"):
            raise ValueError(f"side must be 'L' or 'R', got {side!r}")
        self.spec, self.side = spec, side
        self.device = torch.device(device)
        self.kin = HumanoidKinematics(spec, self.device)
        self.wrist = spec.body_index(f"{side}_Wrist")
        self.bodies, _, _ = self.kin.subtree_forward(
            self.wrist, torch.zeros(3, device=self.device), torch.tensor([0.0, 0.0, 0.0, 1.0], device=self.device),
            torch.zeros(45, device=self.device),
        )
        """Humanoid body indices, wrist first, then the 15 finger bodies in table order."""
        names = [spec.body_names[b] for b in self.bodies[1:]]
        self.finger_of_body = [FINGERS.index(n[2:-1]) for n in names]
        """Finger index (0..4, see :data:`FINGERS`) of each of the 15 finger bodies."""
        lim = spec.dof_limits()
        self.q_lo = torch.tensor(np.concatenate([lim[3 * (b - 1) : 3 * b, 0] for b in self.bodies[1:]]), dtype=torch.float32)
        self.q_hi = torch.tensor(np.concatenate([lim[3 * (b - 1) : 3 * b, 1] for b in self.bodies[1:]]), dtype=torch.float32)
        self.q_lo, self.q_hi = self.q_lo.to(self.device), self.q_hi.to(self.device)
        self.q_open, self.q_closed = self._synergy()
        self._dof_finger = torch.tensor(self.finger_of_body, device=self.device).repeat_interleave(3)
        # sample spheres: (body slot 0..15, local point, radius)
        slots, points, radii = [], [], []
        for i, b in enumerate(self.bodies):
            g = spec.bodies[b].geom
            if g.type == "capsule":
                a, e = np.asarray(g.fromto[:3]), np.asarray(g.fromto[3:])
                for t in np.linspace(0.0, 1.0, capsule_points):
                    slots.append(i)
                    points.append(a + t * (e - a))
                    radii.append(g.radius)
            else:
                for p in _box_surface_points(np.asarray(g.at), np.asarray(g.half)):
                    slots.append(i)
                    points.append(p)
                    radii.append(0.0)
        self.sample_slot = torch.tensor(slots, device=self.device)
        """Body slot (0 = wrist) of each sample sphere [S]."""
        self.sample_local = torch.tensor(np.array(points), dtype=torch.float32, device=self.device)
        """Sample centres in their body frames [S, 3] [m]."""
        self.sample_radius = torch.tensor(radii, dtype=torch.float32, device=self.device)
        """Sample radii [S] [m]."""
        self.sample_finger = torch.tensor(
            [-1 if s == 0 else self.finger_of_body[s - 1] for s in slots], device=self.device
        )
        """Finger (0..4) of each sample, −1 for the palm [S]."""
        self.finger_samples = torch.stack([torch.nonzero(self.sample_finger == f).flatten() for f in range(5)])
        """Sample indices of each finger [5, P] (every finger has three capsules)."""
        self.tip_slots = [1 + i for i, n in enumerate(names) if n.endswith("3")]
        """Body slots of the five fingertip segments, in :data:`FINGERS` order."""
        tip_ends = []
        for s in self.tip_slots:
            g = spec.bodies[self.bodies[s]].geom
            tip_ends.append(g.fromto[3:])
        self.tip_local = torch.tensor(tip_ends, dtype=torch.float32, device=self.device)
        """Far end of each fingertip capsule's segment in its body frame [5, 3] [m]."""
        self.tip_radius = torch.tensor([spec.bodies[self.bodies[s]].geom.radius for s in self.tip_slots], device=self.device)
        self.palm_centre = torch.tensor(palm_frame(spec, side), dtype=torch.float32, device=self.device)
        """Centre of the palm's inner face in the wrist frame [3] [m]."""
        g = spec.bodies[self.wrist].geom
        self.palm_half = torch.tensor(g.half, dtype=torch.float32, device=self.device)
        self.palm_at = torch.tensor(g.at, dtype=torch.float32, device=self.device)
        sign = -1.0 if side == "R" else 1.0
        self.palm_normal = torch.tensor([0.0, 0.0, -1.0], device=self.device)
        """Palm normal (out of the palm face) in the wrist frame."""
        self.finger_dir = torch.tensor([0.0, sign, 0.0], device=self.device)
        """Direction the straight fingers point in the wrist frame."""
        self.thumb_dir = torch.tensor([1.0, 0.0, 0.0], device=self.device)
        """Side of the palm the thumb sits on, in the wrist frame."""
        # grasp centre: between the thumb tip and the index/middle tips, half closed
        _, tips = self.forward_local(self.closure_q(torch.full((5,), 0.5, device=self.device)))
        self.grasp_centre = tips[[0, 1, 4]].mean(0)
        """Point the half-closed thumb and index/middle fingers surround, in the wrist frame [3] [m]."""

    def _synergy(self) -> tuple[torch.Tensor, torch.Tensor]:
        q_open = torch.zeros(45, device=self.device)
        q_closed = torch.zeros(45, device=self.device)
        flex_hi = self.q_hi if self.side == "R" else self.q_lo
        for i, f in enumerate(self.finger_of_body):
            if FINGERS[f] != "Thumb":
                q_closed[3 * i] = flex_hi[3 * i]
        mirror = np.array([1.0, 1.0, 1.0, 1.0, 1.0]) if self.side == "R" else np.array([-1.0, 1.0, -1.0, -1.0, -1.0])
        thumb = [i for i, f in enumerate(self.finger_of_body) if FINGERS[f] == "Thumb"]
        dofs = [3 * thumb[0], 3 * thumb[0] + 1, 3 * thumb[0] + 2, 3 * thumb[1] + 2, 3 * thumb[2] + 2]
        for values, q in ((THUMB_OPEN_DEG, q_open), (THUMB_CLOSED_DEG, q_closed)):
            q[dofs] = torch.tensor(np.deg2rad(np.asarray(values) * mirror), dtype=torch.float32, device=self.device)
        return q_open.clamp(self.q_lo, self.q_hi), q_closed.clamp(self.q_lo, self.q_hi)

    # ---- kinematics ----------------------------------------------------------------------------------
    def closure_q(self, closure: torch.Tensor, flat: bool = False) -> torch.Tensor:
        """Hinge angles [..., 45] of per-finger closures [..., 5] (0 open, 1 closed).

        ``flat`` starts from the flat hand (every hinge at 0, the thumb in the palm's plane) instead of
        the open hand with the thumb opposed; two-hand grasps use it so the palm can reach the surface.
        """
        per_dof = closure[..., self._dof_finger]
        start = torch.zeros_like(self.q_open) if flat else self.q_open
        return start + per_dof * (self.q_closed - start)

    def forward(self, wrist_pos: torch.Tensor, wrist_rot: torch.Tensor, q: torch.Tensor):
        """Body poses and sample spheres of the hand.

        Args:
            wrist_pos, wrist_rot: wrist poses [..., 3], [..., 4] (xyzw).
            q: finger hinge angles [..., 45].

        Returns:
            body positions [..., 16, 3], rotations [..., 16, 4] (wrist first), sample centres [..., S, 3].
        """
        lead = torch.broadcast_shapes(wrist_pos.shape[:-1], wrist_rot.shape[:-1], q.shape[:-1])
        _, pos, rot = self.kin.subtree_forward(
            self.wrist, wrist_pos.expand(*lead, 3), wrist_rot.expand(*lead, 4), q.expand(*lead, 45)
        )
        bp, br = pos[..., self.sample_slot, :], rot[..., self.sample_slot, :]
        return pos, rot, bp + quat_apply(br, self.sample_local.expand_as(bp))

    def forward_local(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Sample centres [..., S, 3] and fingertip ends [..., 5, 3] in the wrist frame for angles [..., 45]."""
        zero = torch.zeros(*q.shape[:-1], 3, device=self.device)
        ident = torch.zeros(*q.shape[:-1], 4, device=self.device)
        ident[..., 3] = 1.0
        pos, rot, samples = self.forward(zero, ident, q)
        tp, tr = pos[..., self.tip_slots, :], rot[..., self.tip_slots, :]
        return samples, tp + quat_apply(tr, self.tip_local.expand_as(tp))

    def tips(self, pos: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
        """Fingertip ends [..., 5, 3] from body poses [..., 16, 3/4]."""
        tp, tr = pos[..., self.tip_slots, :], rot[..., self.tip_slots, :]
        return tp + quat_apply(tr, self.tip_local.expand_as(tp))

    def wrist_rotation(self, normal: torch.Tensor, fingers: torch.Tensor) -> torch.Tensor:
        """Wrist rotations (xyzw) [..., 4] that point the palm normal along ``normal`` and the straight
        fingers along ``fingers`` [..., 3] (made orthogonal to ``normal``)."""
        n = normal / normal.norm(dim=-1, keepdim=True)
        f = fingers - (fingers * n).sum(-1, keepdim=True) * n
        f = f / f.norm(dim=-1, keepdim=True).clamp_min(1e-9)
        t = torch.linalg.cross(f, n) if self.side == "R" else torch.linalg.cross(n, f)
        world = torch.stack((f, n, t), dim=-1)
        local = torch.stack((self.finger_dir, self.palm_normal, self.thumb_dir), dim=-1)
        return matrix_to_quat(world @ local.T)

    def fingers_for_thumb(self, normal: torch.Tensor, thumb: torch.Tensor) -> torch.Tensor:
        """Finger direction [..., 3] that puts the thumb side along ``thumb`` for a palm normal ``normal``."""
        n = normal / normal.norm(dim=-1, keepdim=True)
        t = thumb - (thumb * n).sum(-1, keepdim=True) * n
        t = t / t.norm(dim=-1, keepdim=True).clamp_min(1e-9)
        return torch.linalg.cross(n, t) if self.side == "R" else torch.linalg.cross(t, n)


def _box_surface_points(at: np.ndarray, half: np.ndarray, per_side: int = 5) -> np.ndarray:
    """A grid of points over a box's six faces (``per_side`` × ``per_side`` on the −z palm face, 3 × 3 on the others)."""
    pts = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            k = per_side if (axis == 2 and sign < 0) else 3
            u, v = [a for a in range(3) if a != axis]
            for su in np.linspace(-1.0, 1.0, k):
                for sv in np.linspace(-1.0, 1.0, k):
                    p = np.zeros(3)
                    p[axis] = sign * half[axis]
                    p[u] = su * half[u]
                    p[v] = sv * half[v]
                    pts.append(at + p)
    return np.unique(np.round(np.array(pts), 9), axis=0)
