"""Observation normalisation clipped to ±clip, as the paper's learning code does it.

rsl-rl normalises each observation dimension by its running mean and standard deviation, ``(x − μ) / (σ + 0.01)``,
and leaves the result unbounded. A dimension that stays zero for millions of samples has σ ≈ 0, so its first
non-zero value comes out in the hundreds: a finger contact force the policy starts to use (log-scaled, up to ~5)
gives ~5 / 0.01 = 500. The paper's implementation (PHC, on rl_games) clamps every normalised observation to ±5
(rl_games' ``RunningMeanStd``). :class:`ClippedNormalization` is rsl-rl's normaliser with that clamp, and
:func:`clip_normalized_observations` swaps it into a built PPO algorithm's actor and critic. The running statistics,
their updates and the checkpoint keys stay rsl-rl's.
"""

from __future__ import annotations

import torch
from rsl_rl.modules import EmpiricalNormalization


class ClippedNormalization(EmpiricalNormalization):
    """rsl-rl's :class:`EmpiricalNormalization` whose output is clamped to ``[−clip, clip]``."""

    def __init__(self, shape, clip: float, eps: float = 1e-2, until: int | None = None) -> None:
        if not clip > 0:
            raise ValueError(f"the normalised-observation clip must be positive, got {clip}")
        super().__init__(shape, eps=eps, until=until)
        self.clip = float(clip)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # written out rather than through super(): TorchScript export scripts this module
        return ((x - self._mean) / (self._std + self.eps)).clamp(-self.clip, self.clip)


def clip_normalized_observations(alg, clip: float) -> None:
    """Replace the running normalisers of ``alg``'s actor and critic (rsl-rl's PPO) by clipped ones holding the
    same statistics; models without observation normalisation are left alone."""
    for model in (alg._raw_actor, alg._raw_critic):
        norm = model.obs_normalizer
        if not isinstance(norm, EmpiricalNormalization) or isinstance(norm, ClippedNormalization):
            continue
        clipped = ClippedNormalization(norm._mean.shape[-1], clip, eps=norm.eps, until=norm.until)
        clipped.load_state_dict(norm.state_dict())
        model.obs_normalizer = clipped.to(norm._mean.device).train(norm.training)
