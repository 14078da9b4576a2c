"""Fit the thumb of each grasp synergy to its contact target and print the templates.

The long-finger templates are set by hand in ``omnigrasp/motion/_synergies.py``; for each closed synergy
this script finds the five thumb angles (base x, y, z; segment 2 z; segment 3 z, left hand, within the
hinge limits) that put the thumb where that grasp puts it, with a penalty on any penetration between the
thumb and the other hand geoms (capsule proxies of the motion checks):

* pinch: thumb tip touching the index tip;
* tripod: thumb tip touching the index and middle tips;
* lateral: the thumb's distal segment against the index's middle segment;
* power: the thumb's distal segment across the middle segments of index and middle.

The index and middle flexions may move by up to 20° from their hand-set values (weakly held back) so the
thumb can reach them; the script prints those changes too.

Run: ``python benchmarks/motion_synergy_fit.py`` (a few seconds on one core). It prints the
``THUMB_TEMPLATES`` table and, per synergy, the contact distance reached and the smallest hand-pair
clearance, so the numbers in the module can be checked or refitted.
"""

from __future__ import annotations

import numpy as np
import torch

from omnigrasp.motion import (
    FINGER_TEMPLATES,
    GRASP_SYNERGIES,
    THUMB_TEMPLATES,
    BodyGeometry,
    hand_dof_indices,
    segment_distance,
    synergy_templates,
)
from omnigrasp.rotations import quat_apply
from omnigrasp.sim import HumanoidKinematics, load_humanoid_spec


def main() -> None:
    torch.set_num_threads(1)
    spec = load_humanoid_spec()
    fk = HumanoidKinematics(spec)
    geo = BodyGeometry.from_spec(spec)
    names = spec.body_names
    dofs = hand_dof_indices(spec, "L")
    lim = np.rad2deg(spec.dof_limits()[dofs].reshape(15, 3, 2))
    bounds = [tuple(lim[12, 0]), tuple(lim[12, 1]), tuple(lim[12, 2]), tuple(lim[13, 2]), tuple(lim[14, 2])]
    hand = set(spec.hand_bodies("L")) | {names.index("L_Wrist")}
    thumb = {names.index(f"L_Thumb{k}") for k in (1, 2, 3)}
    owner_a, owner_b = geo.cap_body[geo.pair_a], geo.cap_body[geo.pair_b]
    sel = torch.tensor(
        [
            (int(a) in hand and int(b) in hand) and ((int(a) in thumb) != (int(b) in thumb))
            for a, b in zip(owner_a, owner_b)
        ]
    )
    hand_pairs = torch.tensor([(int(a) in hand and int(b) in hand) for a, b in zip(owner_a, owner_b)])

    # float64 copies of the kinematics and the proxy tables, so autograd gives exact gradients
    fk.offsets = fk.offsets.double()
    cap_a, cap_b, cap_r = geo.cap_a.double(), geo.cap_b.double(), geo.cap_r.double()
    pa, pb = geo.pair_a[sel], geo.pair_b[sel]
    lo = torch.tensor([b[0] for b in bounds], dtype=torch.float64)
    hi = torch.tensor([b[1] for b in bounds], dtype=torch.float64)

    def pose(name, x):
        """Body poses of K candidates x [K, 11]: thumb (5) then index and middle flexions (3 + 3) [deg]."""
        k = x.shape[0]
        fingers = FINGER_TEMPLATES[name]
        base = torch.tensor([fingers[0][0], fingers[0][2], fingers[0][3], fingers[1][0], fingers[1][2], fingers[1][3]], dtype=torch.float64)
        flex = base + x[:, 5:]
        hand_q = synergy_templates().double()[GRASP_SYNERGIES.index(name)].expand(k, 45).clone()
        hand_q[:, THUMB_SLOTS] = torch.deg2rad(x[:, :5])
        hand_q[:, FLEX_SLOTS] = -torch.deg2rad(flex)
        q = torch.zeros(k, spec.dof_count, dtype=torch.float64)
        q[:, dofs] = hand_q
        root = torch.tensor([0.0, 0.0, 0.95], dtype=torch.float64).expand(k, 3)
        rot = torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=torch.float64).expand(k, 4)
        return fk.forward(root, rot, q)

    def capsules(pos, rot):
        op, orr = pos[..., geo.cap_body, :], rot[..., geo.cap_body, :]
        return op + quat_apply(orr, cap_a.expand_as(op)), op + quat_apply(orr, cap_b.expand_as(op))

    def gap(a, b, x, y):
        """Surface distance between the capsules of bodies x and y (one proxy each)."""
        i, j = cap_index[x], cap_index[y]
        return segment_distance(a[..., i, :], b[..., i, :], a[..., j, :], b[..., j, :]) - cap_r[i] - cap_r[j]

    def tip_gap(a, b, x, y):
        """Surface distance between the fingertip spheres (segment ends) of bodies x and y."""
        i, j = cap_index[x], cap_index[y]
        return (b[..., i, :] - b[..., j, :]).norm(dim=-1) - cap_r[i] - cap_r[j]

    def contact_error(name, pos, rot):
        a, b = capsules(pos, rot)
        if name == "pinch":
            return tip_gap(a, b, "L_Thumb3", "L_Index3").abs()
        if name == "tripod":
            return 0.5 * (tip_gap(a, b, "L_Thumb3", "L_Index3").abs() + tip_gap(a, b, "L_Thumb3", "L_Middle3").abs())
        if name == "lateral":
            return gap(a, b, "L_Thumb3", "L_Index2").abs()
        return 0.5 * (gap(a, b, "L_Thumb3", "L_Index2").abs() + gap(a, b, "L_Thumb3", "L_Middle2").abs())

    def cost(name, x):
        pos, rot = pose(name, x)
        a, b = capsules(pos, rot)
        d = segment_distance(a[..., pa, :], b[..., pa, :], a[..., pb, :], b[..., pb, :]) - cap_r[pa] - cap_r[pb]
        pen = (-d).clamp_min(0.0).square().sum(-1)
        return contact_error(name, pos, rot).square() + 50.0 * pen + 2e-7 * x[:, 5:].square().sum(-1)

    cap_index = {names[int(o)]: i for i, o in enumerate(geo.cap_body) if names[int(o)].startswith("L_")}
    fitted = {"open": (THUMB_TEMPLATES["open"], (0.0,) * 6)}
    gen = torch.Generator().manual_seed(0)
    for name in GRASP_SYNERGIES[1:]:
        x = torch.zeros(16, 11, dtype=torch.float64)
        x[:, :5] = lo + (hi - lo) * torch.rand(16, 5, generator=gen, dtype=torch.float64)
        x.requires_grad_(True)
        opt = torch.optim.Adam([x], lr=1.0)
        for _ in range(300):
            opt.zero_grad()
            cost(name, x).sum().backward()
            opt.step()
            with torch.no_grad():
                x[:, :5] = torch.minimum(torch.maximum(x[:, :5], lo), hi)
                x[:, 5:] = x[:, 5:].clamp(-FLEX_RANGE, FLEX_RANGE)
        with torch.no_grad():
            best = x[int(cost(name, x).argmin())]
            fitted[name] = (tuple(round(float(v), 1) for v in best[:5]), tuple(round(float(v), 1) for v in best[5:]))

    print("THUMB_TEMPLATES = {")
    for name in GRASP_SYNERGIES:
        print(f'    "{name}": {fitted[name][0]},')
    print("}")
    print("index / middle flexion changes (flex1, flex2, flex3) [deg] to apply to FINGER_TEMPLATES:")
    for name in GRASP_SYNERGIES[1:]:
        print(f"    {name:8s} index {fitted[name][1][:3]}  middle {fitted[name][1][3:]}")
    for name in GRASP_SYNERGIES:
        x = torch.tensor([fitted[name][0] + fitted[name][1]], dtype=torch.float64)
        pos, rot = pose(name, x)
        a, b = capsules(pos, rot)
        d = segment_distance(a[..., geo.pair_a, :], b[..., geo.pair_a, :], a[..., geo.pair_b, :], b[..., geo.pair_b, :])
        clearance = float((d - cap_r[geo.pair_a] - cap_r[geo.pair_b])[0, hand_pairs].min())
        err = float(contact_error(name, pos, rot)[0]) if name != "open" else float("nan")
        print(f"{name:8s} contact error {err * 1000:6.1f} mm   smallest hand clearance {clearance * 1000:6.1f} mm")


THUMB_SLOTS = [36, 37, 38, 41, 44]
"""Thumb base x, y, z; segment-2 z; segment-3 z inside the 45 hand angles."""
FLEX_SLOTS = [0, 3, 6, 9, 12, 15]
"""Index 1-3 and Middle 1-3 flexion (x) inside the 45 hand angles."""
FLEX_RANGE = 20.0
"""Largest change the fit may make to a hand-set index / middle flexion [deg]."""


if __name__ == "__main__":
    main()
