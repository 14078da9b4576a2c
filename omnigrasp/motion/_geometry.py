"""Geometry of the humanoid's geoms for motion checks: mass centres, lowest points, capsule proxies."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..rotations import quat_apply
from ..sim import HumanoidSpec


@dataclass(frozen=True)
class BodyGeometry:
    """Per-body geometry of a :class:`HumanoidSpec` as torch tensors, for batched checks on body poses.

    Boxes become one or two capsules for the self-penetration proxy: a capsule along the box's longest
    axis whose radius is the box's smallest half-size (inscribed, so a proxy never reports contact the
    box would not make), doubled side by side when the box is flat (the palms). Capsules are exact.
    """

    mass: torch.Tensor
    """Body masses [52] [kg]."""
    com_local: torch.Tensor
    """Geom centroid in each body's frame [52, 3] [m]."""
    hull_points: torch.Tensor
    """Points [52, 8, 3] in the body frame whose hull, grown by ``hull_radius``, is the geom [m]."""
    hull_radius: torch.Tensor
    """Capsule radius per body, 0 for boxes [52] [m]."""
    cap_body: torch.Tensor
    """Owner body of each capsule proxy [P] (long)."""
    cap_a: torch.Tensor
    """Capsule proxy segment start in the owner's frame [P, 3] [m]."""
    cap_b: torch.Tensor
    """Capsule proxy segment end in the owner's frame [P, 3] [m]."""
    cap_r: torch.Tensor
    """Capsule proxy radius [P] [m]."""
    pair_a: torch.Tensor
    """First capsule proxy of each checked pair [Q] (long)."""
    pair_b: torch.Tensor
    """Second capsule proxy of each checked pair [Q] (long)."""
    foot_bodies: tuple[tuple[int, int], tuple[int, int]]
    """(ankle, toe) body indices of the left and the right foot."""

    @staticmethod
    def from_spec(spec: HumanoidSpec, device: str | torch.device = "cpu") -> BodyGeometry:
        """Build the tables from the spec's geoms and its self-collision rules."""
        n = spec.body_count
        mass = np.array([b.mass for b in spec.bodies])
        com = np.zeros((n, 3))
        hull = np.zeros((n, 8, 3))
        hull_r = np.zeros(n)
        caps: list[tuple[int, np.ndarray, np.ndarray, float]] = []
        for i, body in enumerate(spec.bodies):
            g = body.geom
            if g.type == "capsule":
                a, b = np.asarray(g.fromto[:3]), np.asarray(g.fromto[3:])
                com[i] = 0.5 * (a + b)
                hull[i, :4], hull[i, 4:] = a, b
                hull_r[i] = g.radius
                caps.append((i, a, b, g.radius))
                continue
            centre, half = np.asarray(g.at), np.asarray(g.half)
            com[i] = centre
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
            hull[i] = centre + signs * half
            order = np.argsort(half)  # smallest, middle, longest
            r = half[order[0]]
            axis = np.zeros(3)
            axis[order[2]] = max(half[order[2]] - r, 0.0)
            if half[order[1]] > 1.5 * r:
                side = np.zeros(3)
                side[order[1]] = half[order[1]] - r
                offsets = (side, -side)
            else:
                offsets = (np.zeros(3),)
            for off in offsets:
                caps.append((i, centre + off - axis, centre + off + axis, r))
        parents = spec.parent_indices()
        names = spec.body_names
        skip = {(min(i, int(p)), max(i, int(p))) for i, p in enumerate(parents) if p >= 0}
        for a, b in spec.self_collision_exclude:
            ia, ib = names.index(a), names.index(b)
            skip.add((min(ia, ib), max(ia, ib)))
        owners = [c[0] for c in caps]
        pa, pb = [], []
        for x in range(len(caps)):
            for y in range(x + 1, len(caps)):
                i, j = sorted((owners[x], owners[y]))
                if i != j and (i, j) not in skip:
                    pa.append(x)
                    pb.append(y)

        def t(v, dtype=torch.float32):
            return torch.as_tensor(np.asarray(v), dtype=dtype, device=device)

        feet = tuple((names.index(f"{s}_Ankle"), names.index(f"{s}_Toe")) for s in ("L", "R"))
        return BodyGeometry(
            mass=t(mass),
            com_local=t(com),
            hull_points=t(hull),
            hull_radius=t(hull_r),
            cap_body=t(owners, torch.long),
            cap_a=t([c[1] for c in caps]),
            cap_b=t([c[2] for c in caps]),
            cap_r=t([c[3] for c in caps]),
            pair_a=t(pa, torch.long),
            pair_b=t(pb, torch.long),
            foot_bodies=feet,  # type: ignore[arg-type]
        )

    # ---- batched quantities of posed bodies -------------------------------------------------------
    def center_of_mass(self, body_pos: torch.Tensor, body_rot: torch.Tensor) -> torch.Tensor:
        """Whole-body centre of mass [..., 3] of body poses [..., 52, 3] / [..., 52, 4] [m]."""
        c = body_pos + quat_apply(body_rot, self.com_local.expand_as(body_pos))
        return (c * self.mass[:, None]).sum(-2) / self.mass.sum()

    def lowest_points(self, body_pos: torch.Tensor, body_rot: torch.Tensor) -> torch.Tensor:
        """Height of each geom's lowest point [..., 52] [m] (exact for capsules and boxes)."""
        rot = body_rot.unsqueeze(-2).expand(*body_rot.shape[:-1], 8, 4)
        pts = body_pos.unsqueeze(-2) + quat_apply(rot, self.hull_points.expand(*body_pos.shape[:-1], 8, 3))
        return pts[..., 2].amin(-1) - self.hull_radius

    def foot_points(self, body_pos: torch.Tensor, body_rot: torch.Tensor) -> torch.Tensor:
        """World corners [..., 2, 16, 3] of each foot's two boxes (ankle and toe), left then right [m]."""
        idx = torch.tensor([list(f) for f in self.foot_bodies], device=body_pos.device)  # [2, 2]
        pos = body_pos[..., idx, :]  # [..., 2, 2, 3]
        rot = body_rot[..., idx, :]
        local = self.hull_points[idx]  # [2, 2, 8, 3]
        pts = pos.unsqueeze(-2) + quat_apply(rot.unsqueeze(-2).expand(*rot.shape[:-1], 8, 4), local.expand(*pos.shape[:-1], 8, 3))
        return pts.flatten(-3, -2)

    def pair_distances(
        self, body_pos: torch.Tensor, body_rot: torch.Tensor, pairs: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Signed surface distance [..., Q] of the checked capsule-proxy pairs (negative = penetration) [m].

        ``body_rot`` holds quaternions [..., 52, 4] or rotation matrices [..., 52, 3, 3]; ``pairs`` picks
        a subset (indices into ``pair_a`` / ``pair_b``), all pairs by default.
        """
        pa, pb = (self.pair_a, self.pair_b) if pairs is None else (self.pair_a[pairs], self.pair_b[pairs])
        owner_pos = body_pos[..., self.cap_body, :]
        if body_rot.shape[-1] == 4:
            owner_rot = body_rot[..., self.cap_body, :]
            a = owner_pos + quat_apply(owner_rot, self.cap_a.expand_as(owner_pos))
            b = owner_pos + quat_apply(owner_rot, self.cap_b.expand_as(owner_pos))
        else:
            owner_mat = body_rot[..., self.cap_body, :, :]
            a = owner_pos + (owner_mat @ self.cap_a[..., None])[..., 0]
            b = owner_pos + (owner_mat @ self.cap_b[..., None])[..., 0]
        d = segment_distance(a[..., pa, :], b[..., pa, :], a[..., pb, :], b[..., pb, :])
        return d - self.cap_r[pa] - self.cap_r[pb]


def segment_distance(p1: torch.Tensor, q1: torch.Tensor, p2: torch.Tensor, q2: torch.Tensor) -> torch.Tensor:
    """Distance [...] between segments p1–q1 and p2–q2 [..., 3] (closest points, degenerate cases included)."""
    eps = 1e-12
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = (d1 * d1).sum(-1)
    e = (d2 * d2).sum(-1)
    f = (d2 * r).sum(-1)
    c = (d1 * r).sum(-1)
    b = (d1 * d2).sum(-1)
    denom = a * e - b * b
    # parameter on segment 1 of the closest point of the infinite lines (0 when parallel), clamped
    s = torch.where(denom > eps * a * e + eps, (b * f - c * e) / denom.clamp_min(eps), torch.zeros_like(a))
    s = torch.where(a > eps, s.clamp(0.0, 1.0), torch.zeros_like(a))
    t = torch.where(e > eps, (b * s + f) / e.clamp_min(eps), torch.zeros_like(a))
    # t out of range: clamp it and recompute s for the clamped t
    t_c = t.clamp(0.0, 1.0)
    s = torch.where((t != t_c) & (a > eps), ((b * t_c - c) / a.clamp_min(eps)).clamp(0.0, 1.0), s)
    c1 = p1 + d1 * s.unsqueeze(-1)
    c2 = p2 + d2 * t_c.unsqueeze(-1)
    return (c1 - c2).norm(dim=-1)
