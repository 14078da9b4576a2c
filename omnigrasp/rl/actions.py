"""Actions → PD targets: the reference implementation's absolute mapping and integrated (delta) targets.

* :class:`PDActionMap` ("absolute"): target = scale·a per hinge, a in [−1, 1] (the authors' mapping; the motion
  prior's decoder and the imitation env act in it). A zero action asks for the T-pose, and the paper's fixed
  σ 0.36 moves every target by up to a radian per step, which topples the body.
* :class:`DeltaActionMap` ("delta"): each step moves the PD targets from where they are by step·a [rad], a
  per-DoF step for the body, the arms and the fingers. A zero action holds the current targets, so a policy
  starts from a standing humanoid that keeps its pose (and its grip), and exploration noise is a few
  hundredths of a radian per step instead of one. The targets become state the policy must know: the env
  then adds their offsets from the joint angles to the policy's observation (``ObsLayout.pd_offsets``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from ..motion import GRASP_SYNERGIES, hand_dof_indices, mirror_angles, synergy_templates
from ..sim import HumanoidSpec

JOINT_ACTION_MODES = ("delta", "absolute")
"""Values of :attr:`JointActionCfg.mode`."""


@dataclass(kw_only=True)
class JointActionCfg:
    """How joint-space actions become PD targets (latent actions always decode to absolute ones)."""

    mode: str = "delta"
    """"delta": targets integrate step·a each policy step; "absolute": target = scale·a (the authors' mapping)."""
    step_body: float = 0.02
    """Delta step of the legs, trunk, neck and head per unit action [rad per policy step]."""
    step_arm: float = 0.05
    """Delta step of the collars, shoulders, elbows and wrists per unit action [rad per policy step]."""
    step_finger: float = 0.1
    """Delta step of the finger hinges per unit action [rad per policy step]."""
    hand_synergy: bool = True
    """Delta mode: two more actions, one per hand, that move all 45 finger targets of that hand together along the
    open → power-grasp synergy (``omnigrasp.motion.synergy_templates``), so that closing a hand is one coordinated
    action instead of 45 independent ones (the synergy hypothesis of human grasping)."""
    synergy_step: float = 0.1
    """Share of the open → power path the finger targets move per unit synergy action per policy step."""

    def __post_init__(self):
        if self.mode not in JOINT_ACTION_MODES:
            raise ValueError(f"JointActionCfg.mode must be one of {JOINT_ACTION_MODES}, got {self.mode!r}")
        for name in ("step_body", "step_arm", "step_finger", "synergy_step"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"JointActionCfg.{name} must be > 0 [rad per step], got {getattr(self, name)!r}")


class PDActionMap:
    """Actions in [−1, 1] → PD targets: target = offset + scale·a per hinge (the ref impl's mapping).

    Per 3-DoF joint, scale = min(1.2·max|limit| over its three hinges, π) and offset = 0; targets are
    clipped to the hinge limits.
    """

    def __init__(self, limits: np.ndarray, device):
        lim = np.abs(limits).max(axis=1).reshape(-1, 3).max(axis=1)
        scale = np.minimum(1.2 * lim, math.pi).repeat(3)
        self.scale = torch.tensor(scale, dtype=torch.float32, device=device)
        self.lower = torch.tensor(limits[:, 0], dtype=torch.float32, device=device)
        self.upper = torch.tensor(limits[:, 1], dtype=torch.float32, device=device)

    def __call__(self, actions: torch.Tensor) -> torch.Tensor:
        return torch.clamp(actions * self.scale, self.lower, self.upper)

    def inverse(self, targets: torch.Tensor) -> torch.Tensor:
        return targets / self.scale


class DeltaActionMap:
    """Actions → new PD targets: targets + step·a (+ the hand synergies' columns), clipped to the hinge limits.

    The action has one entry per DoF (``JointActionCfg``'s steps per body group) and, with ``hand_synergy``, one per
    hand whose unit moves that hand's finger targets ``synergy_step`` of the way from the open to the power grasp.

    Args:
        spec: the humanoid (its hinge limits and body groups).
        cfg: the per-group steps and the synergy.
        device: torch device.
    """

    def __init__(self, spec: HumanoidSpec, cfg: JointActionCfg, device):
        limits = spec.dof_limits()
        step = np.full(spec.dof_count, cfg.step_body, dtype=np.float32)
        arm = [spec.body_index(f"{s}_{n}") for s in "LR" for n in ("Thorax", "Shoulder", "Elbow", "Wrist")]
        step[[3 * (b - 1) + k for b in arm for k in range(3)]] = cfg.step_arm
        step[spec.groups()["hands"]["dofs"]] = cfg.step_finger
        self.step = torch.tensor(step, device=device)
        self.lower = torch.tensor(limits[:, 0], dtype=torch.float32, device=device)
        self.upper = torch.tensor(limits[:, 1], dtype=torch.float32, device=device)
        self.dofs = spec.dof_count
        self.synergies = torch.zeros(0, spec.dof_count, device=device)
        """Action columns beyond the DoF [k, 153]: each hand's open → power direction times ``synergy_step``."""
        if cfg.hand_synergy:
            t = synergy_templates()
            closing = t[GRASP_SYNERGIES.index("power")] - t[GRASP_SYNERGIES.index("open")]  # left hand [45]
            basis = torch.zeros(2, spec.dof_count)
            basis[0, hand_dof_indices(spec, "L")] = closing
            basis[1, hand_dof_indices(spec, "R")] = mirror_angles(closing)
            self.synergies = (basis * cfg.synergy_step).to(device)

    @property
    def num_actions(self) -> int:
        """Entries of an action: one per DoF, plus one per synergy."""
        return self.dofs + self.synergies.shape[0]

    def __call__(self, actions: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        """The next targets [N, 153] from the current ones and the actions [N, num_actions]."""
        delta = actions[:, : self.dofs] * self.step
        if self.synergies.shape[0]:
            delta = delta + actions[:, self.dofs :] @ self.synergies
        return torch.clamp(targets + delta, self.lower, self.upper)
