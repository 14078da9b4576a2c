"""Physical plausibility of motion clips: ground contact, limits, self-penetration, speeds, balance."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch

from ._geometry import BodyGeometry
from ._motion_lib import MotionLib


@dataclass(frozen=True, kw_only=True)
class PlausibilityReport:
    """Statistics of a motion library against physical plausibility (lengths [m], angles [rad], times [s])."""

    clips: int
    frames: int
    hours: float
    foot_lowest_min: float
    """Lowest point of any foot geom over all frames (the floor is z = 0)."""
    ground_lowest_min: float
    """Lowest point of any geom over all frames."""
    support_height_max: float
    """Largest height of the lower foot over all frames (0 means always a foot on the floor)."""
    standing_foot_height_max: float
    """Largest height of the lower foot over the standing frames (feet and root at rest)."""
    limit_violation_max: float
    """Largest excess of any hinge over its limit."""
    self_penetration_max: float
    """Deepest penetration between two checked geoms (capsule proxies) over the checked frames."""
    self_penetration_p99: float
    """99th percentile over checked frames of the deepest penetration in the frame."""
    self_penetration_frac_1cm: float
    """Fraction of checked frames with a penetration deeper than 1 cm."""
    worst_pair: str
    """The two bodies of the deepest penetration."""
    root_height_min: float
    root_height_max: float
    root_speed_max: float
    """Largest pelvis speed [m/s]."""
    body_speed_max: float
    """Largest speed of any body origin [m/s]."""
    body_accel_max: float
    """Largest acceleration of any body origin by second differences [m/s²] (teleports show here)."""
    root_accel_max: float
    """Largest pelvis acceleration by second differences [m/s²]: a body on its feet can push its pelvis around at
    a few m/s², and kinks in a generated path show here."""
    dof_speed_max_body: float
    """Largest hinge speed of the 21 body joints [rad/s]."""
    dof_speed_max_hand: float
    """Largest hinge speed of the finger joints [rad/s]."""
    foot_slide_max: float
    """Largest horizontal speed of a foot whose lowest point is within 5 mm of the floor [m/s]."""
    com_outside_support_static_max: float
    """Largest distance of the centre of mass (floor projection) outside the support polygon of the feet
    on the floor, over frames where the centre of mass moves slower than 0.15 m/s."""
    com_outside_support_p99: float
    """99th percentile of that distance over all frames with a foot on the floor."""
    zmp_outside_support_p99: float
    """99th percentile over all frames with a foot on the floor (a clip's first and last excepted) of the distance of
    the zero-moment point outside that support polygon [m], by the linear inverted pendulum: p = c − c_z·c̈_xy /
    (g + c̈_z), angular momentum left out. Outside, only a force other than the floor's could make the motion."""
    zmp_outside_support_frac_3cm: float
    """Fraction of those frames whose zero-moment point lies more than 3 cm outside the support polygon."""

    def lines(self) -> list[str]:
        """The report as aligned ``name: value`` lines."""
        return [f"{k:34s} {v:.4f}" if isinstance(v, float) else f"{k:34s} {v}" for k, v in asdict(self).items()]


def _support_distance(com_xy: torch.Tensor, pts: torch.Tensor, mask: torch.Tensor, directions: int = 32) -> torch.Tensor:
    """Distance [N] of points [N, 2] outside the convex hull of the masked points [N, P, 2] (0 inside).

    Uses the support function on ``directions`` unit normals: d = max_k (n_k·c − max_i n_k·x_i)⁺.
    """
    ang = torch.arange(directions, dtype=com_xy.dtype, device=com_xy.device) * (2 * math.pi / directions)
    n = torch.stack([torch.cos(ang), torch.sin(ang)], -1)  # [K, 2]
    proj = pts @ n.T  # [N, P, K]
    proj = torch.where(mask[..., None], proj, torch.full_like(proj, -1e9))
    h = proj.amax(1)  # [N, K]
    return ((com_xy @ n.T) - h).amax(-1).clamp_min(0.0)


def check_motion_lib(
    lib: MotionLib, *, penetration_stride: int = 3, chunk: int = 8192, per_frame: dict | None = None
) -> PlausibilityReport:
    """Measure a :class:`MotionLib` against the plausibility criteria (every frame; penetration every
    ``penetration_stride``-th frame). A ``per_frame`` dict receives ``"zmp_outside_support"`` [F], the distance of
    each frame's zero-moment point outside its support polygon [m] (NaN where no foot is on the floor or at a
    clip's first and last frame), e.g. to break the balance down by clip."""
    spec = lib.spec
    geo = BodyGeometry.from_spec(spec, lib.device)
    names = spec.body_names
    feet = [b for pair in geo.foot_bodies for b in pair]
    hands = set(spec.groups()["hands"]["dofs"])
    hand_dofs = torch.tensor(sorted(hands), device=lib.device)
    body_dofs = torch.tensor([d for d in range(spec.dof_count) if d not in hands], device=lib.device)
    lim = torch.as_tensor(spec.dof_limits(), dtype=torch.float32, device=lib.device)

    prev, nxt, dt = lib._neighbours()
    acc = (lib.body_vel[nxt] - lib.body_vel[prev]) / dt[:, None, None]
    acc_max = float(acc.norm(dim=-1).amax())
    root_acc_max = float(acc[:, 0].norm(dim=-1).amax())
    del acc

    stats = {k: [] for k in ("foot_low", "all_low", "support_h", "stand_h", "pen", "pen_pair", "slide", "com_static", "com_all",
                             "zmp")}
    inner = (nxt - prev) == 2  # frames with a frame on either side in their clip
    frame_com = torch.cat([  # whole-body centre of mass of every frame, once (its neighbours' are indexed from it)
        geo.center_of_mass(lib.body_pos[s : s + chunk], lib.body_rot[s : s + chunk])
        for s in range(0, lib.frame_count, chunk)
    ])
    for s in range(0, lib.frame_count, chunk):
        sl = slice(s, s + chunk)
        pos, rot, vel = lib.body_pos[sl], lib.body_rot[sl], lib.body_vel[sl]
        low = geo.lowest_points(pos, rot)  # [n, 52]
        foot_low = low[:, feet]
        stats["foot_low"].append(foot_low.amin())
        stats["all_low"].append(low.amin())
        lower_foot = torch.stack([foot_low[:, :2].amin(-1), foot_low[:, 2:].amin(-1)], -1)  # per foot [n, 2]
        stats["support_h"].append(lower_foot.amin(-1).amax())
        foot_speed = torch.stack([vel[:, [a, b]].norm(dim=-1).amax(-1) for a, b in geo.foot_bodies], -1)  # [n, 2]
        standing = (vel[:, 0].norm(dim=-1) < 0.1) & (foot_speed.amax(-1) < 0.05)
        if standing.any():
            stats["stand_h"].append(lower_foot.amin(-1)[standing].amax())
        contact = lower_foot < 0.005
        slide = torch.stack([vel[:, [a, b], :2].norm(dim=-1).amax(-1) for a, b in geo.foot_bodies], -1)
        stats["slide"].append(torch.where(contact, slide, torch.zeros_like(slide)).amax())
        # balance: CoM floor projection against the hull of the bottom corners of feet on the floor
        prev_c, next_c, dt_c = prev[sl], nxt[sl], dt[sl]
        com, com_prev, com_next = frame_com[sl], frame_com[prev_c], frame_com[next_c]
        com_vel = (com_next - com_prev)[:, :2].norm(dim=-1) / dt_c
        corners = geo.foot_points(pos, rot)  # [n, 2, 16, 3]
        on_floor = (corners[..., 2] < 0.015) & contact[..., None]
        d_out = _support_distance(com[:, :2], corners[..., :2].flatten(1, 2), on_floor.flatten(1, 2))
        any_contact = on_floor.flatten(1, 2).any(-1)
        stats["com_all"].append(d_out[any_contact])
        # dynamic balance: the zero-moment point of the linear inverted pendulum against the same polygon
        com_acc = (com_next - 2.0 * com + com_prev) / (0.5 * dt_c[:, None]) ** 2
        zmp = com[:, :2] - com[:, 2:3] * com_acc[:, :2] / (9.81 + com_acc[:, 2:3])
        z_out = _support_distance(zmp, corners[..., :2].flatten(1, 2), on_floor.flatten(1, 2))
        measured = any_contact & inner[sl]
        stats["zmp"].append(z_out[measured])
        if per_frame is not None:
            per_frame.setdefault("zmp_outside_support", []).append(torch.where(measured, z_out, float("nan")))
        static = any_contact & (com_vel < 0.15)
        if static.any():
            stats["com_static"].append(d_out[static].amax())
        # self-penetration on a stride of frames
        sub = torch.arange(s + (-s) % penetration_stride, min(s + chunk, lib.frame_count), penetration_stride, device=lib.device)
        if len(sub):
            d = geo.pair_distances(lib.body_pos[sub], lib.body_rot[sub])
            dmin, arg = d.min(-1)
            stats["pen"].append((-dmin).clamp_min(0.0))
            k = int(dmin.argmin())
            stats["pen_pair"].append((float(-dmin[k]), int(arg[k])))

    pen = torch.cat(stats["pen"])
    depth, pair = max(stats["pen_pair"])
    worst = f"{names[int(geo.cap_body[geo.pair_a[pair]])]}–{names[int(geo.cap_body[geo.pair_b[pair]])]}"
    com_all = torch.cat(stats["com_all"])
    zmp_all = torch.cat(stats["zmp"])
    if per_frame is not None:
        per_frame["zmp_outside_support"] = torch.cat(per_frame["zmp_outside_support"])
    viol = torch.maximum(lim[:, 0] - lib.dof_pos, lib.dof_pos - lim[:, 1]).clamp_min(0.0)
    return PlausibilityReport(
        clips=lib.clip_count,
        frames=lib.frame_count,
        hours=lib.total_duration / 3600.0,
        foot_lowest_min=float(torch.stack(stats["foot_low"]).amin()),
        ground_lowest_min=float(torch.stack(stats["all_low"]).amin()),
        support_height_max=float(torch.stack(stats["support_h"]).amax()),
        standing_foot_height_max=float(torch.stack(stats["stand_h"]).amax()) if stats["stand_h"] else 0.0,
        limit_violation_max=float(viol.amax()),
        self_penetration_max=max(depth, 0.0),
        self_penetration_p99=float(torch.quantile(pen, 0.99)) if len(pen) else 0.0,
        self_penetration_frac_1cm=float((pen > 0.01).float().mean()) if len(pen) else 0.0,
        worst_pair=worst,
        root_height_min=float(lib.root_pos[:, 2].amin()),
        root_height_max=float(lib.root_pos[:, 2].amax()),
        root_speed_max=float(lib.body_vel[:, 0].norm(dim=-1).amax()),
        body_speed_max=float(lib.body_vel.norm(dim=-1).amax()),
        body_accel_max=acc_max,
        root_accel_max=root_acc_max,
        dof_speed_max_body=float(lib.dof_vel[:, body_dofs].abs().amax()),
        dof_speed_max_hand=float(lib.dof_vel[:, hand_dofs].abs().amax()),
        foot_slide_max=float(torch.stack(stats["slide"]).amax()),
        com_outside_support_static_max=float(torch.stack(stats["com_static"]).amax()) if stats["com_static"] else 0.0,
        com_outside_support_p99=float(torch.quantile(com_all, 0.99)) if len(com_all) else 0.0,
        zmp_outside_support_p99=float(torch.quantile(zmp_all, 0.99)) if len(zmp_all) else 0.0,
        zmp_outside_support_frac_3cm=float((zmp_all > 0.03).float().mean()) if len(zmp_all) else 0.0,
    )
