"""Grasp synergies: per-finger hinge-angle templates of the left hand, mirrored for the right.

A hand pose is 15 joints × 3 hinges = 45 angles in the spec's hand-body order (Index1-3, Middle1-3,
Pinky1-3, Ring1-3, Thumb1-3). Left-hand convention: the long fingers flex about −x (−90..20°, −100..0°,
−80..0° for segments 1..3) and spread about z (index toward −z, ring and pinky toward +z); the thumb's
base turns under the palm about +y (opposition) and toward the fingers about +z, its segments 2 and 3
flex about +z. The right hand mirrors the left across the sagittal plane: (x, y, z) → (−x, y, −z).
"""

from __future__ import annotations

import math

import torch

from ..sim import HumanoidSpec

GRASP_SYNERGIES: tuple[str, ...] = ("open", "power", "pinch", "tripod", "lateral")
"""Names of the synergy templates, in template order."""

# Long fingers, per synergy: (flex1, spread1, flex2, flex3) [deg] of Index, Middle, Pinky, Ring, set by
# hand (index and middle of pinch / tripod refined by benchmarks/motion_synergy_fit.py so the thumb can
# meet them). Spread is abduction away from the middle finger (sign per finger applied below).
FINGER_TEMPLATES: dict[str, tuple[tuple[float, float, float, float], ...]] = {
    "open": ((6.0, 10.0, 6.0, 4.0), (5.0, 0.0, 6.0, 4.0), (8.0, 14.0, 8.0, 5.0), (6.0, 8.0, 6.0, 4.0)),
    "power": ((62.0, 0.0, 82.0, 50.0), (66.0, 0.0, 86.0, 52.0), (72.0, 0.0, 88.0, 55.0), (68.0, 0.0, 88.0, 54.0)),
    "pinch": ((43.5, 0.0, 46.0, 18.5), (32.0, 0.0, 42.0, 22.0), (44.0, 4.0, 55.0, 32.0), (38.0, 2.0, 50.0, 28.0)),
    "tripod": ((47.5, 0.0, 49.0, 21.5), (51.0, 0.0, 47.5, 20.5), (68.0, 4.0, 80.0, 48.0), (62.0, 2.0, 76.0, 45.0)),
    "lateral": ((58.0, 0.0, 62.0, 32.0), (72.0, 0.0, 86.0, 50.0), (80.0, 0.0, 90.0, 55.0), (76.0, 0.0, 90.0, 54.0)),
}
_SPREAD_SIGN = (-1.0, 0.0, 1.0, 1.0)  # Index, Middle, Pinky, Ring: z sign of abduction

# Thumb, per synergy: (base x, base y, base z, segment-2 z, segment-3 z) [deg], left hand. "open" is set by
# hand (abducted, extended); the others were fitted by benchmarks/motion_synergy_fit.py: thumb tip on the
# index tip (pinch, 0.4 mm), on the index and middle tips (tripod, 7 mm), distal segment against the
# index's middle segment (lateral, 0 mm) or across the index and middle middle segments (power, 1 mm),
# with no thumb geom penetrating another hand geom.
THUMB_TEMPLATES: dict[str, tuple[float, float, float, float, float]] = {
    "open": (0.0, 10.0, -20.0, 0.0, 0.0),
    "power": (10.0, 111.7, -12.3, 20.4, 32.2),
    "pinch": (-1.7, 81.9, 11.4, 4.4, -7.0),
    "tripod": (-10.8, 101.7, 28.8, -18.9, 1.2),
    "lateral": (-45.0, 125.5, 55.2, 16.0, 16.0),
}

MIRROR_SIGN = (-1.0, 1.0, -1.0)
"""Per-axis sign that maps a left-side joint's (x, y, z) hinge angles to the right side."""


def hand_dof_indices(spec: HumanoidSpec, side: str) -> list[int]:
    """The 45 hinge indices of one hand (``side`` ``"L"`` or ``"R"``) in hand-body order."""
    return [3 * (b - 1) + k for b in spec.hand_bodies(side) for k in range(3)]


def synergy_templates(
    fingers: dict[str, tuple[tuple[float, float, float, float], ...]] | None = None,
    thumbs: dict[str, tuple[float, float, float, float, float]] | None = None,
) -> torch.Tensor:
    """Left-hand templates [5, 45] [rad] of :data:`GRASP_SYNERGIES` (defaults: the module's tables)."""
    fingers = fingers or FINGER_TEMPLATES
    thumbs = thumbs or THUMB_TEMPLATES
    out = torch.zeros(len(GRASP_SYNERGIES), 15, 3, dtype=torch.float64)
    for s, name in enumerate(GRASP_SYNERGIES):
        for f, (f1, spread, f2, f3) in enumerate(fingers[name]):
            out[s, 3 * f] = torch.tensor([-f1, 0.0, _SPREAD_SIGN[f] * spread])
            out[s, 3 * f + 1, 0] = -f2
            out[s, 3 * f + 2, 0] = -f3
        tx, ty, tz, t2, t3 = thumbs[name]
        out[s, 12] = torch.tensor([tx, ty, tz])
        out[s, 13, 2] = t2
        out[s, 14, 2] = t3
    return (out * (math.pi / 180.0)).reshape(len(GRASP_SYNERGIES), 45).float()


def mirror_angles(angles: torch.Tensor) -> torch.Tensor:
    """Left-side joint angles [..., 3k] as the mirrored right side's (and back): x and z change sign."""
    sign = torch.tensor(MIRROR_SIGN, dtype=angles.dtype, device=angles.device)
    return (angles.reshape(*angles.shape[:-1], -1, 3) * sign).reshape(angles.shape)
