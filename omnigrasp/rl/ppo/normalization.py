"""Observation normalisation clipped to ±clip, as the paper's learning code does it.

rsl-rl normalises each observation dimension by its running mean and standard deviation, ``(x − μ) / (σ + 0.01)``,
and leaves the result unbounded. A dimension that stays zero for millions of samples has σ ≈ 0, so its first
non-zero value comes out in the hundreds: a finger contact force the policy starts to use (log-scaled, up to ~5)
gives ~5 / 0.01 = 500. The paper's implementation (PHC, on rl_games) clamps every normalised observation to ±5
(rl_games' ``RunningMeanStd``). :class:`ClippedNormalization` is rsl-rl's normaliser with that clamp, and
:func:`clip_normalized_observations` swaps it into a built PPO algorithm's actor and critic. The running statistics,
their updates and the checkpoint keys stay rsl-rl's.

The reference implementation also normalises the value targets (rl_games' ``normalize_value``): the critic's head
learns returns normalised by their running statistics, clamped to ±5. :func:`normalize_values` gives an rsl-rl
critic such a normaliser (:class:`ValueNormalization`, in its state dict) and turns its output back into return
units, so that rsl-rl's rollout, bootstrapping and advantages see values as before; the PPO update
(:class:`omnigrasp.rl.ppo.update.HostLightPPO`) computes the value loss in the normalised units.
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


class ValueNormalization(ClippedNormalization):
    """Running mean and standard deviation of the value targets, one dimension: called, it normalises returns
    and clamps them to ±clip (the value loss's targets); :meth:`unclamped` gives the critic head's output from
    values in return units; :meth:`inverse` (rsl-rl's) the values from the head's output."""

    def __init__(self, clip: float = 5.0, eps: float = 1e-5) -> None:
        super().__init__(1, clip, eps=eps)

    def unclamped(self, values: torch.Tensor) -> torch.Tensor:
        return (values - self._mean) / (self._std + self.eps)


def normalize_values(critic: torch.nn.Module) -> ValueNormalization:
    """Give ``critic`` (an rsl-rl model with a one-dimensional output) a :class:`ValueNormalization` as its
    ``value_normalizer`` and outputs in return units: ``inverse(head)`` on every forward pass. Its statistics are
    updated by the caller (:meth:`EmpiricalNormalization.update`, synchronised across torchrun ranks). Two details
    differ from rl_games: it updates the statistics on the rollout's values as well as its returns, and clamps the
    head's output to ±5 before turning it into values; here the returns alone update them, and the output is not
    clamped (the head learns targets within ±5)."""
    if getattr(critic, "value_normalizer", None) is not None:
        raise ValueError("the critic's values are normalised already")
    device = next(critic.parameters()).device
    critic.value_normalizer = ValueNormalization().to(device).train(critic.training)
    critic.register_forward_hook(lambda model, args, head: model.value_normalizer.inverse(head))
    return critic.value_normalizer
