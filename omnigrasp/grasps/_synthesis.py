"""Pre-grasp synthesis for any object, without learned weights: sampled approaches, finger closure, ranking.

For an object resting upright on a table (canonical frame, table plane at ``z = −rest_height``):

1. **Approaches.** Palm normals from above (fingers level or pitched down by ``top_pitch_deg``), oblique
   (45° down) and from the side (horizontal), in ``yaws`` headings starting at the object's longest
   horizontal principal axis; side and oblique ones with the thumb up and rolled by ``rolls_deg``. The
   hand's grasp centre (between thumb and index/middle tips half closed) is aimed at the centre of mass plus
   lateral ``offsets_m``, with seeded jitter. The open hand (thumb hanging opposite the fingers, see
   :class:`HandModel`) slides in along its palm normal by sphere tracing on the object's distance grid until
   a geom comes within ``open_clearance`` of the object, or, coming from above, of the table.
2. **Closure.** Each finger closes along its synergy at ``closure_levels`` steps with the wrist fixed; where
   it first reaches the object is its contact closure (a finger stopped by the table, or closing fully
   without touching, is free). The pre-grasp opens every touching finger back to ``pre_gap`` from the
   surface; free fingers rest at ``free_closure``. The validation's closing targets add ``squeeze``.
3. **Score.** Contacts (touching fingers; the palm within ``palm_contact``) give force directions (into the
   surface, from the grid's gradient) and points. ``opposition`` is the cosine between the thumb's force and
   the touching fingers' mean force reversed; the force-closure ``residual`` is the norm of the summed unit
   wrenches over the contact count (0: the forces can balance, 1: all push one way); ``com_axis`` is the
   distance from the centre of mass to the thumb–fingers contact axis. ``score = opposition
   + 0.5·(1 − residual) + 0.5·fingers/4 + 0.3·palm facing·exp(−palm gap/2 cm) + exp(−com_axis/2 cm)``.
   Valid one-hand grasps touch with the thumb and the index or middle finger, have ``min_contacts``
   contacts, opposition ≥ ``min_opposition``, residual ≤ ``max_residual``, the palm within
   ``palm_max_gap`` and facing the object (cosine ≥ ``palm_min_facing``), touching fingertips within
   ``tip_range``, no overlap beyond ``max_penetration`` (exact plane tests, both ways) and the table cleared.
4. **Refinement.** The best ``refine_keep`` candidates are perturbed (``refine_deg``, ``refine_m``) and
   re-evaluated for ``refine_rounds`` rounds.
5. **Bimanual.** Along horizontal axes where the object is at least ``bimanual_min_width`` wide, both palms
   face each other across the centre of mass (flat hands, thumbs up or rolled towards fingers-up, at heights
   the hands clear the table), each slid in and closed as above; scored by the palms' force closure, their
   facing and the centre of mass's distance from the palm-to-palm line.
6. **Selection.** Per kind (right, left, bimanual) best first with non-maximum suppression (``nms_m``,
   ``nms_deg``), at most ``max_per_kind`` each, the kinds interleaved up to ``max_grasps``.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field

import numpy as np
import torch

from ..objects import ObjectAsset
from ..rotations import axis_angle_to_quat, quat_angle, quat_apply, quat_mul
from ..sim import HumanoidSpec
from ._hand import HandModel
from ._pregrasp import HAND_SLOTS, PreGrasp, hand_slot_bodies
from ._sdf import ConvexPartsSDF, point_segment_distance

_S_MIN = -0.06
"""Deepest slide-in [m]: the hand's reference point at most this far past the object's centre of mass."""
SYNTHESIS_VERSION = 3
"""Bumped whenever synthesis changes its output (part of the pre-grasp cache key)."""


@dataclass(kw_only=True)
class PreGraspSynthesisCfg:
    """Settings of :func:`synthesize_pregrasps`."""

    seed: int = 0
    """Seed of the jitter and refinement samples (combined with the object's name)."""
    max_grasps: int = 16
    """Most pre-grasps kept per object; the lift test keeps those that hold (docs/pregrasps.md)."""
    max_per_kind: int = 8
    """Most kept per kind (right hand, left hand, bimanual)."""
    hands: tuple[str, ...] = ("R", "L")
    """Hands that get one-hand grasps ("R", "L")."""
    bimanual: bool = True
    """Also synthesise two-hand grasps for wide objects."""
    yaws: int = 8
    """Approach headings around the object (and finger headings of top grasps)."""
    elevations_deg: tuple[float, ...] = (90.0, 45.0, 0.0)
    """Palm-normal angles below the horizontal [deg]: 90 from above, 0 from the side."""
    top_pitch_deg: tuple[float, ...] = (0.0, 35.0, 60.0, 75.0, 85.0)
    """Finger pitches below the horizontal of approaches from above [deg] (pitched hands pinch low objects;
    85° fingers nearly vertical reach the sides of flat ones)."""
    rolls_deg: tuple[float, ...] = (-30.0, 0.0, 30.0)
    """Thumb rolls about the palm normal of side and oblique approaches, from thumb-up [deg]."""
    offsets_m: tuple[float, ...] = (-0.03, 0.0, 0.03)
    """Lateral offsets of the grasp centre from the centre of mass, along fingers and thumb [m]."""
    jitter_deg: float = 6.0
    """Random rotation added to every sampled approach [deg]."""
    jitter_m: float = 0.008
    """Random lateral shift added to every sampled approach [m]."""
    open_clearance: float = 0.010
    """Gap the open hand keeps from the object while sliding in [m]."""
    table_clearance: float = 0.001
    """Gap every hand geom keeps above the table plane [m] (low, for flat objects; docs/pregrasps.md)."""
    standoff_iterations: int = 24
    """Most sphere-tracing steps of the slide-in along the palm normal."""
    standoff_tol: float = 0.0015
    """The slide-in stops when the smallest gap is within this of ``open_clearance`` [m]."""
    closure_levels: int = 17
    """Closure steps from open to closed per finger."""
    contact_tol: float = 0.001
    """A finger touches when within this of the surface [m]."""
    pre_gap: float = 0.012
    """Surface gap of touching fingers in the pre-grasp [m]."""
    free_closure: float = 0.3
    """Closure of fingers that touch nothing, in the pre-grasp (0 open, 1 closed)."""
    squeeze: float = 0.25
    """Closure beyond contact that the validation's PD targets ask for (0.25 ≈ 22° on the first finger
    segment). Measured on 14 procedural objects × 8 grasps: 0.03 held 2 objects, 0.09 8, 0.18 9, 0.3 11
    (0.48 fewer again: fingers start to flick the object away), with a 0.5 s lift."""
    free_squeeze: float = 0.25
    """Closure that fingers touching nothing add when the validation closes the hand."""
    palm_contact: float = 0.02
    """The palm counts as a contact within this gap of the surface [m]."""
    palm_max_gap: float = 0.06
    """Largest palm-centre gap to the surface of a valid grasp [m] (the palm faces the surface)."""
    palm_min_facing: float = 0.5
    """Least cosine between the palm normal and the direction into the surface at its nearest point."""
    tip_range: tuple[float, float] = (0.005, 0.03)
    """Allowed gap of touching fingertips to the surface in one-hand pre-grasps [m] (two-hand grasps: at
    least the lower end)."""
    max_penetration: float = 0.001
    """Deepest allowed overlap of any hand geom with the object's parts [m]."""
    min_contacts: int = 2
    """Fewest contacts (fingers, palm) of a valid one-hand grasp."""
    max_residual: float = 0.6
    """Largest force-closure residual of a valid grasp."""
    min_opposition: float = 0.3
    """Least cosine between the thumb's force and the touching fingers' mean force (one-hand grasps)."""
    refine_rounds: int = 2
    """Local refinement rounds."""
    refine_keep: int = 16
    """Candidates perturbed per refinement round and hand."""
    refine_samples: int = 6
    """Perturbations per kept candidate."""
    refine_deg: float = 8.0
    """Rotation scale of the perturbations [deg]."""
    refine_m: float = 0.01
    """Shift scale of the perturbations [m]."""
    bimanual_min_width: float = 0.10
    """Least object width along the palm-to-palm axis for two-hand grasps [m]."""
    bimanual_tilt_deg: tuple[float, ...] = (0.0,)
    """Upward tilts of the palms of two-hand grasps [deg] (tilted palms squeezing hard push the object up
    and out: on a 1 kg cylinder 20° made it pop 4 cm above the hands)."""
    bimanual_rolls_deg: tuple[float, ...] = (0.0, -60.0)
    """Thumb rolls of two-hand grasps about the palm axis, from thumb-up (fingers forward) towards fingers-up
    [deg]: the flat hand then reaches 5 cm instead of 7.6 cm below its palm centre, so the palms also fit
    objects too low for thumb-up hands."""
    bimanual_heights_m: tuple[float, ...] = (-0.02, 0.0, 0.02)
    """Heights of the palm centres relative to the centre of mass in two-hand grasps [m]."""
    nms_m: float = 0.03
    """Wrist distance that makes two grasps of a kind distinct [m]."""
    nms_deg: float = 30.0
    """Wrist rotation that makes two grasps of a kind distinct [deg]."""
    grid_cell: float = 0.003
    """Finest cell of the object's distance grid [m]."""
    grid_max_cells: int = 80
    """Most grid cells along one axis."""


@dataclass
class _Eval:
    """Per-candidate results of one hand (tensors with leading dim K)."""

    rot: torch.Tensor
    pos: torch.Tensor
    c_pre: torch.Tensor
    c_contact: torch.Tensor
    c_close: torch.Tensor
    touching: torch.Tensor
    points: torch.Tensor
    forces: torch.Tensor
    palm_gap: torch.Tensor
    palm_facing: torch.Tensor
    palm_point: torch.Tensor
    palm_force: torch.Tensor
    tip_gap: torch.Tensor
    table_ok: torch.Tensor
    approach: torch.Tensor
    meta: dict = field(default_factory=dict)


class PreGraspSynthesizer:
    """Synthesises pre-grasps of objects for one humanoid (hand models built once, reused per object)."""

    def __init__(self, spec: HumanoidSpec, cfg: PreGraspSynthesisCfg | None = None, device: str | torch.device = "cpu"):
        self.spec = spec
        self.cfg = cfg or PreGraspSynthesisCfg()
        bad = [h for h in self.cfg.hands if h not in ("L", "R")]
        if bad:
            raise ValueError(f"PreGraspSynthesisCfg.hands has {bad}; use 'L' and/or 'R'")
        self.device = torch.device(device)
        self.hands = {s: HandModel(spec, s, self.device) for s in ("L", "R")}
        self.slots = hand_slot_bodies(spec)

    # ------------------------------------------------------------------------------------------------
    def synthesize(self, asset: ObjectAsset) -> list[PreGrasp]:
        """Ranked, valid pre-grasps of ``asset`` (best first; may be empty for objects no hand fits)."""
        cfg = self.cfg
        sdf = ConvexPartsSDF(asset, device=self.device, cell=cfg.grid_cell, max_cells=cfg.grid_max_cells)
        gen = torch.Generator(device="cpu").manual_seed(cfg.seed * 1_000_003 + zlib.crc32(asset.name.encode()))
        table_z = -asset.rest_height
        pts = np.concatenate(asset.hulls)
        scale = float(np.linalg.norm(pts, axis=1).max())
        yaw0 = _principal_yaw(pts)
        candidates = []
        for side in cfg.hands:
            candidates += self._one_hand(side, sdf, table_z, scale, gen, yaw0)
        if cfg.bimanual:
            candidates += self._bimanual(sdf, pts, table_z, scale, yaw0)
        candidates.sort(key=lambda g: -g.score)
        return self._select(candidates)

    # ---- one hand ---------------------------------------------------------------------------------------
    def _approaches(self, hand: HandModel, gen: torch.Generator, yaw0: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Sampled wrist rotations [K, 4], line points of the grasp centre [K, 3] and approach kinds [K]."""
        cfg, dev = self.cfg, self.device
        normals, fingers, kinds = [], [], []
        for k in range(cfg.yaws):
            psi = yaw0 + 2 * math.pi * k / cfg.yaws
            for elev in cfg.elevations_deg:
                e = math.radians(elev)
                n = torch.tensor([math.cos(e) * math.cos(psi), math.cos(e) * math.sin(psi), -math.sin(e)])
                if elev >= 89.9:
                    for pitch in cfg.top_pitch_deg:
                        # pitch the fingers down about the thumb axis: the palm then faces down and back
                        b = math.radians(pitch)
                        f0 = torch.tensor([math.cos(psi), math.sin(psi), 0.0])
                        n0 = torch.tensor([0.0, 0.0, -1.0])
                        normals.append(math.cos(b) * n0 - math.sin(b) * f0)
                        fingers.append(math.cos(b) * f0 + math.sin(b) * n0)
                        kinds.append(0)
                    continue
                up = torch.tensor([0.0, 0.0, 1.0])
                for roll in cfg.rolls_deg:
                    t = quat_apply(axis_angle_to_quat(n * math.radians(roll)), up - (up @ n) * n)
                    normals.append(n)
                    fingers.append(hand.fingers_for_thumb(n.to(dev), t.to(dev)).cpu())
                    kinds.append(1 if elev > 1.0 else 2)
        n = torch.stack(normals)
        f = torch.stack(fingers)
        rot = hand.wrist_rotation(n.to(dev), f.to(dev)).cpu()
        offs = torch.tensor([(u, v) for u in cfg.offsets_m for v in cfg.offsets_m], dtype=torch.float32)
        k_o, k_u = len(rot), len(offs)
        rot = rot.repeat_interleave(k_u, 0)
        kinds = torch.tensor(kinds).repeat_interleave(k_u)
        offs = offs.repeat(k_o, 1)
        jitter = torch.randn(len(rot), 3, generator=gen) * math.radians(cfg.jitter_deg) / math.sqrt(3)
        rot = quat_mul(axis_angle_to_quat(jitter), rot)
        shift = torch.randn(len(rot), 2, generator=gen) * cfg.jitter_m / math.sqrt(2)
        fdir = quat_apply(rot, hand.finger_dir.cpu().expand(len(rot), 3))
        tdir = quat_apply(rot, hand.thumb_dir.cpu().expand(len(rot), 3))
        line = (offs[:, :1] + shift[:, :1]) * fdir + (offs[:, 1:] + shift[:, 1:]) * tdir
        return rot.to(dev), line.to(dev), kinds.to(dev)

    def _one_hand(
        self, side: str, sdf: ConvexPartsSDF, table_z: float, scale: float, gen: torch.Generator, yaw0: float
    ) -> list[PreGrasp]:
        cfg = self.cfg
        hand = self.hands[side]
        rot, line, kinds = self._approaches(hand, gen, yaw0)
        ev = self._evaluate(hand, sdf, rot, line, hand.grasp_centre, table_z, scale, kinds)
        score, valid = self._score(ev, sdf, scale)
        for _ in range(cfg.refine_rounds):
            order = torch.argsort(torch.where(valid, score, score - 10.0), descending=True)[: cfg.refine_keep]
            m = cfg.refine_samples
            base_rot = ev.rot[order].repeat_interleave(m, 0)
            base_line = ev.meta["line"][order].repeat_interleave(m, 0)
            noise = torch.randn(len(base_rot), 3, generator=gen).to(self.device) * math.radians(cfg.refine_deg) / math.sqrt(3)
            r2 = quat_mul(axis_angle_to_quat(noise), base_rot)
            n2 = quat_apply(r2, hand.palm_normal.expand(len(r2), 3))
            shift = torch.randn(len(r2), 3, generator=gen).to(self.device) * cfg.refine_m / math.sqrt(3)
            shift = shift - (shift * n2).sum(-1, keepdim=True) * n2
            ev2 = self._evaluate(hand, sdf, r2, base_line + shift, hand.grasp_centre, table_z, scale,
                                 ev.approach[order].repeat_interleave(m, 0))
            s2, v2 = self._score(ev2, sdf, scale)
            ev = _cat(ev, ev2)
            score, valid = torch.cat([score, s2]), torch.cat([valid, v2])
        keep = torch.nonzero(valid).flatten()
        keep = keep[torch.argsort(score[keep], descending=True)][: 4 * cfg.max_per_kind]
        return [self._pregrasp({side: (ev, int(i))}, float(score[i])) for i in keep.tolist()]

    # ---- two hands -----------------------------------------------------------------------------------
    def _bimanual(self, sdf: ConvexPartsSDF, pts: np.ndarray, table_z: float, scale: float, yaw0: float) -> list[PreGrasp]:
        cfg, dev = self.cfg, self.device
        hr = self.hands["R"]
        flat_local, _ = hr.forward_local(hr.closure_q(torch.zeros(5, device=dev), True))
        rel = flat_local - hr.palm_centre  # flat-hand samples around the palm centre, wrist frame
        z_lo, z_hi = float(pts[:, 2].min()), float(pts[:, 2].max())
        up = torch.tensor([0.0, 0.0, 1.0], device=dev)
        rows = []  # (palm normal of the right hand, thumb direction, palm-centre height)
        for k in range(cfg.yaws):
            psi = yaw0 + 2 * math.pi * k / cfg.yaws
            axis = torch.tensor([math.cos(psi), math.sin(psi), 0.0], device=dev)  # right palm → left palm
            proj = pts @ axis.cpu().numpy()
            if float(proj.max() - proj.min()) < cfg.bimanual_min_width:
                continue
            for tilt in cfg.bimanual_tilt_deg:
                t_r = math.radians(tilt)
                n_r = math.cos(t_r) * axis + math.sin(t_r) * up  # palms tilted up scoop
                for roll in cfg.bimanual_rolls_deg:
                    # both thumbs rolled from up about the palm axis: fingers point forward, then forward-down
                    thumb = quat_apply(axis_angle_to_quat(axis * math.radians(roll)), up)
                    rot = hr.wrist_rotation(n_r, hr.fingers_for_thumb(n_r, thumb))
                    # how far the flat hand reaches below its palm centre: the palms sit that high above the
                    # table (and under the object's top)
                    low = float((-quat_apply(rot.expand(len(rel), 4), rel)[:, 2] + hr.sample_radius).max())
                    z_min = table_z + low + cfg.table_clearance + 0.005
                    heights = sorted({round(max(0.5 * (z_lo + z_hi) + h, z_min), 4) for h in cfg.bimanual_heights_m})
                    rows += [(n_r, thumb, z) for z in heights if z <= z_hi - 0.01]
        if not rows:
            return []
        evals = {}
        line = torch.tensor([[0.0, 0.0, z] for _, _, z in rows], dtype=torch.float32, device=dev)
        kinds = torch.full((len(rows),), 3, device=dev)
        thumbs = torch.stack([t for _, t, _ in rows])
        for side, sign in (("R", 1.0), ("L", -1.0)):
            hand = self.hands[side]
            n = torch.stack([n_r for n_r, _, _ in rows])
            n = torch.cat([sign * n[:, :2], n[:, 2:]], -1)  # the left palm faces back across the axis
            rot = hand.wrist_rotation(n, hand.fingers_for_thumb(n, thumbs))
            evals[side] = self._evaluate(hand, sdf, rot, line, hand.palm_centre, table_z, scale, kinds, flat=True)
        score, valid = self._score_bimanual(evals["L"], evals["R"], sdf, scale)
        keep = torch.nonzero(valid).flatten()
        keep = keep[torch.argsort(score[keep], descending=True)][: 4 * cfg.max_per_kind]
        return [self._pregrasp({"L": (evals["L"], int(i)), "R": (evals["R"], int(i))}, float(score[i])) for i in keep.tolist()]

    # ---- evaluation ------------------------------------------------------------------------------------
    def _standoff(self, hand: HandModel, sdf: ConvexPartsSDF, rot, line, ref, table_z: float, scale: float, flat: bool):
        """Wrist positions [K, 3] where the open hand, sliding in along its palm normal, stops: at the object,
        or, coming from above, at the table (other paths may start below the table top, which a floating
        hand can; their end pose is checked against the table later)."""
        cfg = self.cfg
        local, _ = hand.forward_local(hand.closure_q(torch.zeros(5, device=self.device), flat))  # [S, 3]
        k = len(rot)
        n = quat_apply(rot, hand.palm_normal.expand(k, 3))
        world = quat_apply(rot[:, None, :].expand(k, len(local), 4), local.expand(k, *local.shape))  # wrist-relative
        base = line - quat_apply(rot, ref.expand(k, 3))  # wrist position that puts ``ref`` on the line point
        from_above = n[:, 2] < -0.3
        radius = hand.sample_radius

        def gaps(s: torch.Tensor) -> torch.Tensor:  # s [K, M] → smallest gap per (K, M)
            wrist = base[:, None, :] - s[..., None] * n[:, None, :]  # [K, M, 3]
            x = wrist[:, :, None, :] + world[:, None, :, :]
            obj = (sdf.sample(x) - radius).min(-1).values - cfg.open_clearance
            # a hand coming down from above also stops at the table (so a hanging thumb rests above it);
            # along other approaches the table gap does not shrink and is checked at the end pose only
            tab = (x[..., 2] - radius - table_z).min(-1).values - cfg.table_clearance
            return torch.where(from_above[:, None], torch.minimum(obj, tab), obj)

        # sphere tracing from far out: each step moves by the smallest gap, which no sample can cross (the
        # grid is a distance bound), so the path from outside stays clear and the stop is at the first touch
        s = torch.full((k,), scale + 0.3, device=self.device)
        for _ in range(cfg.standoff_iterations):
            g = gaps(s[:, None])[:, 0]
            moving = (g > cfg.standoff_tol) & (s > _S_MIN)
            if not bool(moving.any()):
                break
            s = torch.where(moving, (s - g.clamp_min(0.0)).clamp_min(_S_MIN), s)
        return base - s[:, None] * n, n

    def _evaluate(
        self, hand: HandModel, sdf: ConvexPartsSDF, rot, line, ref, table_z: float, scale: float, kinds, flat: bool = False
    ) -> _Eval:
        cfg, dev = self.cfg, self.device
        k = len(rot)
        pos, normal = self._standoff(hand, sdf, rot, line, ref, table_z, scale, flat)
        levels = torch.linspace(0.0, 1.0, cfg.closure_levels, device=dev)
        lv = len(levels)
        q = hand.closure_q(levels[:, None].expand(lv, 5), flat)  # [L, 45]
        _, _, x = hand.forward(pos[:, None, :], rot[:, None, :], q[None])  # [K, L, S, 3]
        # only finger samples move with closure: look those up, grouped per finger [K, L, 5, P]
        xf = x[..., hand.finger_samples, :]
        rf = hand.sample_radius[hand.finger_samples]
        d_obj = (sdf.sample(xf) - rf).min(-1).values  # [K, L, 5]
        d_tab = (xf[..., 2] - rf - table_z).min(-1).values
        finger = hand.sample_finger
        hit_obj = d_obj <= cfg.contact_tol
        hit_tab = d_tab <= cfg.table_clearance
        hit = hit_obj | hit_tab
        any_hit = hit.any(1)  # [K, 5]
        first = torch.where(any_hit, hit.int().argmax(1), torch.full_like(any_hit, lv, dtype=torch.long))
        touching = any_hit & hit_obj.gather(1, first.clamp(max=lv - 1)[:, None, :])[:, 0] & (first > 0)
        dc = 1.0 / (lv - 1)

        def crossing(d: torch.Tensor, level: float) -> torch.Tensor:
            """Closure [K, 5] where d first drops to ``level`` (linear between steps; 1 if never)."""
            below = d <= level
            j = torch.where(below.any(1), below.int().argmax(1), torch.full_like(below[:, 0], lv, dtype=torch.long))
            jc = j.clamp(1, lv - 1)
            d0 = d.gather(1, (jc - 1)[:, None])[:, 0]
            d1 = d.gather(1, jc[:, None])[:, 0]
            frac = ((d0 - level) / (d0 - d1).clamp_min(1e-9)).clamp(0.0, 1.0)
            c = levels[jc - 1] + frac * dc
            return torch.where(j >= lv, torch.ones_like(c), torch.where(j == 0, torch.zeros_like(c), c))

        c_contact = crossing(d_obj, cfg.contact_tol)
        c_pre_touch = crossing(d_obj, cfg.pre_gap)
        c_tab = crossing(d_tab, cfg.table_clearance + 0.004)
        c_free = torch.minimum(torch.minimum(c_pre_touch, c_tab), torch.full_like(c_tab, cfg.free_closure))
        c_pre = torch.where(touching, torch.minimum(c_pre_touch, c_tab), c_free)
        c_close = torch.where(touching, c_contact + cfg.squeeze, torch.minimum(c_tab, c_pre + cfg.free_squeeze)).clamp(max=1.0)
        # contacts: the nearest sample of each touching finger at its contact closure
        qc = hand.closure_q(torch.where(touching, c_contact, c_pre), flat)
        _, _, xc = hand.forward(pos, rot, qc)
        gc = sdf.sample(xc) - hand.sample_radius
        idx = torch.stack([torch.where(finger == f, gc, torch.full_like(gc, 1e3)).argmin(-1) for f in range(5)], -1)
        cpts = xc.gather(1, idx[..., None].expand(k, 5, 3))
        cn = sdf.normal(cpts)
        # pre-grasp pose: fingertip gaps (exact) and palm
        qp = hand.closure_q(c_pre, flat)
        ppos, prot, xp = hand.forward(pos, rot, qp)
        tips = hand.tips(ppos, prot)
        tip_gap = sdf.exact_sdf(tips) - hand.tip_radius
        palm = pos + quat_apply(rot, hand.palm_centre.expand(k, 3))
        palm_n = sdf.normal(palm)
        palm_gap = sdf.exact_sdf(palm)
        facing = -(normal * palm_n).sum(-1)
        table_ok = (xp[..., 2] - hand.sample_radius - table_z).min(-1).values >= cfg.table_clearance - 1e-4
        ev = _Eval(
            rot=rot, pos=pos, c_pre=c_pre, c_contact=c_contact, c_close=c_close, touching=touching, points=cpts, forces=-cn,
            palm_gap=palm_gap, palm_facing=facing, palm_point=palm, palm_force=-palm_n, tip_gap=tip_gap,
            table_ok=table_ok, approach=kinds,
        )
        ev.meta["line"] = line
        ev.meta["centre"] = pos + quat_apply(rot, hand.grasp_centre.expand(k, 3))
        ev.meta["q_pre"] = qp
        ev.meta["pen"] = self._penetration(hand, sdf, ppos, prot, xp)
        return ev

    def _penetration(self, hand: HandModel, sdf: ConvexPartsSDF, pos, rot, samples) -> torch.Tensor:
        """Deepest overlap [K] of the hand's geoms with the object's parts, tested both ways: hand samples
        inside parts, and part vertices inside finger capsules or the palm box."""
        depth = (hand.sample_radius - sdf.plane_sdf(samples)[0]).clamp_min(0.0)
        # only capsule samples carry a radius; palm samples are on the box surface (radius 0)
        worst = depth.max(-1).values
        verts = sdf.vertices  # [V, 3]
        spec = self.spec
        for i, b in enumerate(hand.bodies):
            g = spec.bodies[b].geom
            if g.type == "capsule":
                a = pos[:, i] + quat_apply(rot[:, i], torch.tensor(g.fromto[:3], device=self.device).expand(len(pos), 3))
                e = pos[:, i] + quat_apply(rot[:, i], torch.tensor(g.fromto[3:], device=self.device).expand(len(pos), 3))
                d = point_segment_distance(verts[None], a[:, None], e[:, None])
                worst = torch.maximum(worst, (g.radius - d).clamp_min(0.0).max(-1).values)
            else:
                local = quat_apply(
                    rot[:, i, None, :].expand(len(pos), len(verts), 4) * torch.tensor([-1.0, -1.0, -1.0, 1.0], device=self.device),
                    verts[None] - pos[:, i, None, :],
                ) - torch.tensor(g.at, device=self.device)
                inside = (torch.tensor(g.half, device=self.device) - local.abs()).min(-1).values
                worst = torch.maximum(worst, inside.clamp_min(0.0).max(-1).values)
        return worst

    # ---- scoring -----------------------------------------------------------------------------------------
    def _residual(self, points, forces, mask, scale: float) -> torch.Tensor:
        """Force-closure residual [K]: |Σ unit wrenches| / contact count over the masked contacts."""
        torque = torch.linalg.cross(points, forces) / max(scale, 1e-3)  # the COM is the canonical origin
        w = torch.cat([forces, torque], -1) * mask[..., None]
        count = mask.sum(-1).clamp_min(1)
        return w.sum(1).norm(dim=-1) / count

    def _score(self, ev: _Eval, sdf: ConvexPartsSDF, scale: float) -> tuple[torch.Tensor, torch.Tensor]:
        cfg = self.cfg
        palm_touch = ev.palm_gap <= cfg.palm_contact
        points = torch.cat([ev.points, ev.palm_point[:, None]], 1)
        forces = torch.cat([ev.forces, ev.palm_force[:, None]], 1)
        mask = torch.cat([ev.touching, palm_touch[:, None]], 1).float()
        residual = self._residual(points, forces, mask, scale)
        fingers = ev.touching[:, :4].float()
        n_fingers = fingers.sum(-1)
        contacts = n_fingers + ev.touching[:, 4].float() + palm_touch.float()
        # opposition: the thumb's force against the touching fingers' mean force
        f_mean = (ev.forces[:, :4] * fingers[..., None]).sum(1) / n_fingers.clamp_min(1.0)[:, None]
        f_mean = f_mean / f_mean.norm(dim=-1, keepdim=True).clamp_min(1e-9)
        opposition = torch.where(ev.touching[:, 4] & (n_fingers > 0), -(ev.forces[:, 4] * f_mean).sum(-1), torch.full_like(n_fingers, -1.0))
        # centre of mass (the origin) to the thumb–fingers contact axis: its gravity torque about the grasp
        p_mean = (ev.points[:, :4] * fingers[..., None]).sum(1) / n_fingers.clamp_min(1.0)[:, None]
        com_axis = point_segment_distance(torch.zeros_like(p_mean), ev.points[:, 4], p_mean)
        score = (
            opposition
            + 0.5 * (1.0 - residual.clamp(max=1.0))
            + 0.5 * n_fingers / 4.0
            + 0.3 * ev.palm_facing.clamp_min(0.0) * torch.exp(-ev.palm_gap.clamp_min(0.0) / 0.02)
            + 1.0 * torch.exp(-com_axis / 0.02)
        )
        tips_ok = torch.where(ev.touching, (ev.tip_gap >= cfg.tip_range[0]) & (ev.tip_gap <= cfg.tip_range[1]), ev.tip_gap >= cfg.tip_range[0])
        valid = (
            ev.touching[:, 4]
            & (ev.touching[:, 0] | ev.touching[:, 1])
            & (contacts >= cfg.min_contacts)
            & (opposition >= cfg.min_opposition)
            & (residual <= cfg.max_residual)
            & (ev.palm_gap <= cfg.palm_max_gap)
            & (ev.palm_facing >= cfg.palm_min_facing)
            & tips_ok.all(-1)
            & (ev.meta["pen"] <= cfg.max_penetration)
            & ev.table_ok
        )
        ev.meta["residual"] = residual
        ev.meta["contacts"] = contacts.int()
        ev.meta["opposition"] = opposition
        ev.meta["com_axis"] = com_axis
        return score, valid

    def _score_bimanual(self, left: _Eval, right: _Eval, sdf: ConvexPartsSDF, scale: float):
        cfg = self.cfg
        points = torch.cat([left.points, right.points, left.palm_point[:, None], right.palm_point[:, None]], 1)
        forces = torch.cat([left.forces, right.forces, left.palm_force[:, None], right.palm_force[:, None]], 1)
        palms = torch.stack([left.palm_gap <= cfg.palm_contact + 0.01, right.palm_gap <= cfg.palm_contact + 0.01], -1)
        mask = torch.cat([left.touching, right.touching, palms], 1).float()
        residual = self._residual(points, forces, mask, scale)
        # centre of mass (origin) to the palm-to-palm line
        a, b = left.palm_point, right.palm_point
        com_off = point_segment_distance(torch.zeros_like(a), a, b)
        fingers = (left.touching.sum(-1) + right.touching.sum(-1)).float()
        facing = torch.minimum(left.palm_facing, right.palm_facing)
        score = (
            1.0 - residual.clamp(max=1.0)
            + 0.3 * fingers / 10.0
            + 0.3 * facing.clamp_min(0.0) * torch.exp(-torch.maximum(left.palm_gap, right.palm_gap).clamp_min(0.0) / 0.02)
            + 0.2 * torch.exp(-com_off / 0.05)
        )
        # the palms carry two-hand grasps: fingers lie along the surface (a tip may be far from it), only
        # never closer than the near end of ``tip_range``
        tips_ok = torch.cat([ev.tip_gap >= cfg.tip_range[0] for ev in (left, right)], -1)
        valid = (
            palms.all(-1)
            & (facing >= cfg.palm_min_facing)
            & (residual <= cfg.max_residual)
            & tips_ok.all(-1)
            & (left.meta["pen"] <= cfg.max_penetration) & (right.meta["pen"] <= cfg.max_penetration)
            & left.table_ok & right.table_ok
        )
        for ev in (left, right):
            ev.meta["residual"] = residual
            ev.meta["contacts"] = mask.sum(-1).int()
            ev.meta["opposition"] = -(left.palm_force * right.palm_force).sum(-1)
            ev.meta["com_axis"] = com_off
        return score, valid

    # ---- output ----------------------------------------------------------------------------------------
    def _pregrasp(self, parts: dict[str, tuple[_Eval, int]], score: float) -> PreGrasp:
        body_pos = np.zeros((HAND_SLOTS, 3), np.float32)
        body_rot = np.tile(np.array([0.0, 0.0, 0.0, 1.0], np.float32), (HAND_SLOTS, 1))
        wrist_pose = np.zeros((2, 7), np.float32)
        wrist_pose[:, 6] = 1.0
        finger_q = np.zeros((2, 45), np.float32)
        close_q = np.zeros((2, 45), np.float32)
        contact_q = np.zeros((2, 45), np.float32)
        approach = np.zeros(2, np.float32)  # two-hand grasps: how far each palm moves in to touch [m]
        info: dict = {"kind": "bimanual" if len(parts) == 2 else ("right" if "R" in parts else "left")}
        for side, (ev, i) in parts.items():
            hand = self.hands[side]
            h = 0 if side == "L" else 1
            qp = ev.meta["q_pre"][i]
            pos, rot, _ = hand.forward(ev.pos[i], ev.rot[i], qp)
            for j, b in enumerate(hand.bodies):
                body_pos[self.slots.index(b)] = pos[j].cpu().numpy()
                body_rot[self.slots.index(b)] = rot[j].cpu().numpy()
            wrist_pose[h] = torch.cat([ev.pos[i], ev.rot[i]]).cpu().numpy()
            finger_q[h] = qp.cpu().numpy()
            flat = info["kind"] == "bimanual"
            close_q[h] = hand.closure_q(ev.c_close[i], flat).cpu().numpy()
            contact_q[h] = hand.closure_q(torch.where(ev.touching[i], ev.c_contact[i], ev.c_pre[i]), flat).cpu().numpy()
            if info["kind"] == "bimanual":
                approach[h] = float(ev.palm_gap[i].clamp_min(0.0))
            info[f"{side}_touching"] = [bool(t) for t in ev.touching[i].tolist()]
            info[f"{side}_tip_gap_m"] = [round(float(t), 5) for t in ev.tip_gap[i].tolist()]
            info[f"{side}_palm_gap_m"] = round(float(ev.palm_gap[i]), 5)
            info[f"{side}_palm_facing"] = round(float(ev.palm_facing[i]), 4)
            info[f"{side}_penetration_m"] = round(float(ev.meta["pen"][i]), 6)
            info["approach"] = ("top", "oblique", "side", "bimanual")[int(ev.approach[i])]
            info["residual"] = round(float(ev.meta["residual"][i]), 4)
            info["opposition"] = round(float(ev.meta["opposition"][i]), 4)
            info["com_axis_m"] = round(float(ev.meta["com_axis"][i]), 5)
            info["contacts"] = int(ev.meta["contacts"][i])
        info["contact_q"] = contact_q
        info["close_q"] = close_q
        info["palm_approach_m"] = approach
        return PreGrasp(
            hands=("L" in parts, "R" in parts),
            body_pos=body_pos,
            body_rot=body_rot,
            wrist_pose=wrist_pose,
            finger_q=finger_q,
            score=score,
            source="synthesized",
            meta=info,
        )

    def _select(self, ranked: list[PreGrasp]) -> list[PreGrasp]:
        """Best first per kind with non-maximum suppression, then the kinds interleaved (each kind's best
        before any kind's second), so every kind that has a valid grasp is kept."""
        cfg = self.cfg
        per_kind: dict[str, list[PreGrasp]] = {}
        for g in ranked:
            kept = per_kind.setdefault(g.meta["kind"], [])
            if len(kept) >= cfg.max_per_kind:
                continue
            if any(_similar(g, k, cfg.nms_m, math.radians(cfg.nms_deg)) for k in kept):
                continue
            kept.append(g)
        out: list[PreGrasp] = []
        for rank in range(cfg.max_per_kind):
            out += sorted((k[rank] for k in per_kind.values() if len(k) > rank), key=lambda g: -g.score)
        return out[: cfg.max_grasps]


def _principal_yaw(pts: np.ndarray) -> float:
    """Heading [rad] of the longest horizontal principal axis of points [N, 3] (0 when round)."""
    xy = pts[:, :2] - pts[:, :2].mean(0)
    w, v = np.linalg.eigh(xy.T @ xy / len(xy))
    if w[1] < 1.05 * w[0]:
        return 0.0
    return float(math.atan2(v[1, 1], v[0, 1]))


def _similar(a: PreGrasp, b: PreGrasp, dist: float, angle: float) -> bool:
    used = [h for h in range(2) if a.hands[h]]
    pa, pb = torch.from_numpy(a.wrist_pose[used]), torch.from_numpy(b.wrist_pose[used])
    close = (pa[:, :3] - pb[:, :3]).norm(dim=-1).max() < dist
    turned = quat_angle(pa[:, 3:], pb[:, 3:]).max() < angle
    return bool(close and turned)


def _cat(a: _Eval, b: _Eval) -> _Eval:
    out = _Eval(**{k: torch.cat([getattr(a, k), getattr(b, k)]) for k in a.__dataclass_fields__ if k != "meta"})
    out.meta = {k: torch.cat([a.meta[k], b.meta[k]]) for k in a.meta}
    return out


def synthesize_pregrasps(
    asset: ObjectAsset, spec: HumanoidSpec, cfg: PreGraspSynthesisCfg | None = None, device: str | torch.device = "cpu"
) -> list[PreGrasp]:
    """Right-hand, left-hand and two-hand pre-grasps of ``asset`` in its canonical frame, best first.

    See the module docstring for the method. Seeded by ``cfg.seed`` and the object's name, so a call with
    the same object and settings returns the same grasps. Returns an empty list when no valid grasp exists.
    """
    return PreGraspSynthesizer(spec, cfg, device).synthesize(asset)
