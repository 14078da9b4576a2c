"""rsl-rl's PPO with an update that does less host work.

rsl-rl 5.5's ``PPO.update`` is bound by the host on the GPU (docs/training.md has the profile): padding the rollout
into trajectories (``split_and_pad_trajectories``) makes one view and one copy kernel per trajectory, and the update
synchronises the host with the device about eight times per minibatch (the logged losses' ``.item()``, and in the
recurrent minibatch generator a trajectory count turned into a slice bound and two boolean gathers of the hidden
states, recomputed for every minibatch); the recurrent models' boolean unpadding of the trajectories synchronises
four times more per minibatch (a forward and a backward pass each of the actor and the critic). Here the
trajectories are padded in one scatter per tensor, the minibatches' bounds and hidden states are gathered once per
update, the recurrent models (:class:`omnigrasp.rl.ppo.rnn.IndexedRNNModel`) drop the padding at indices computed once
per update (:func:`unpad_indices`), and the losses are summed on the device and read once at the end. The loss, the
gradient clipping and the optimizer step are rsl-rl's, in the same order, so an update gives the same parameters
(``tests/test_ppo_update.py``); so is the adaptive learning rate, which reads each minibatch's KL divergence (one
host sync per minibatch). What this update does not cover (RND, symmetry) runs rsl-rl's own. Two terms of the
reference implementation are switches here: the bounds penalty on action means (:func:`bounds_loss`) and the value
loss on normalised returns (``value_normalization``, :func:`omnigrasp.rl.ppo.normalization.normalize_values`).

Besides rsl-rl's three losses the update reports how far the policy moved (:data:`UPDATE_DIAGNOSTICS`, summed on the
device with the losses): the approximate KL divergence and the fraction of samples outside the clip range, over all
minibatches, as rl_games and Stable-Baselines3 log them; and the mean |ratio − 1| of the first minibatch, before any
optimizer step, where the ratio must be 1: a value away from 0 says the update does not see the policy the rollout
ran (recurrent states out of step, or matmul precision that differs between the rollout's and the update's shapes).
"""

from __future__ import annotations

import itertools
from collections.abc import Generator

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict
from torch import nn

from .normalization import ValueNormalization, normalize_values

UPDATE_DIAGNOSTICS = ("approx_kl", "clip_fraction", "initial_ratio_error")
"""What :meth:`HostLightPPO.update` reports besides rsl-rl's losses (``value``, ``surrogate``, ``entropy``)."""


def ratio_statistics(log_ratio: torch.Tensor, clip: float) -> torch.Tensor:
    """[3] of one minibatch's log π_new/π_old: the approximate KL divergence E[(r − 1) − log r] (Schulman's
    unbiased, non-negative estimator), the fraction of samples with |r − 1| > ``clip``, and the mean |r − 1|."""
    ratio = torch.exp(log_ratio)
    return torch.stack([
        ((ratio - 1.0) - log_ratio).mean(),
        ((ratio - 1.0).abs() > clip).float().mean(),
        (ratio - 1.0).abs().mean(),
    ])


def bounds_loss(mean: torch.Tensor, soft_bound: float = 1.1) -> torch.Tensor:
    """[...] per sample: Σ over the action dimensions of the squared excess of the action mean beyond ±soft_bound,
    the reference implementation's penalty (rl_games' ``bounds_loss_coef``, with its soft bound of 1.1)."""
    return (torch.clamp_min(mean - soft_bound, 0.0) ** 2 + torch.clamp_max(mean + soft_bound, 0.0) ** 2).sum(dim=-1)


class HostLightPPO(PPO):
    """:class:`rsl_rl.algorithms.PPO` with the update's host work cut: trajectories padded in one scatter, and with
    :class:`omnigrasp.rl.ppo.rnn.IndexedRNNModel` networks five host syncs per update for a GRU (the trajectory count,
    the minibatches' bounds, the two networks' first hidden states, the losses' read) instead of about twelve per
    minibatch, plus one per minibatch with the adaptive learning rate; its losses carry :data:`UPDATE_DIAGNOSTICS`
    too."""

    bounds_loss_coef: float = 0.0
    """Weight of :func:`bounds_loss` on the action means in the loss (0: none, rsl-rl's loss)."""

    max_learning_rate: float = 1e-2
    """Upper bound of the adaptive learning rate (rsl-rl's, unless the constructor is given another)."""

    def __init__(self, *args, bounds_loss_coef: float = 0.0, value_normalization: bool = False,
                 max_learning_rate: float = 1e-2, **kwargs):
        super().__init__(*args, **kwargs)
        self.max_learning_rate = float(max_learning_rate)
        if (bounds_loss_coef or value_normalization) and (self.rnd or self.symmetry):
            raise ValueError("bounds_loss_coef and value_normalization are not supported with RND or symmetry (they "
                             "run rsl-rl's update)")
        self.bounds_loss_coef = float(bounds_loss_coef)
        if value_normalization:
            normalize_values(self._raw_critic)

    @property
    def value_normalizer(self) -> ValueNormalization | None:
        """The critic's running statistics of the value targets (``value_normalization=True``), or None."""
        return getattr(self._raw_critic, "value_normalizer", None)

    def update(self) -> dict[str, float]:
        if self.rnd or self.symmetry:
            return super().update()
        adaptive = self.desired_kl is not None and self.schedule == "adaptive"
        recurrent = self.actor.is_recurrent or self.critic.is_recurrent
        by_index = all(getattr(m, "unpads_by_index", False) for m in (self.actor, self.critic))
        generator = (
            recurrent_minibatches(self.storage, self.num_mini_batches, self.num_learning_epochs, by_index)
            if recurrent
            else self.storage.mini_batch_generator(self.num_mini_batches, self.num_learning_epochs)
        )
        sums = torch.zeros(5, device=self.device)  # value, surrogate, entropy, approx KL, clip fraction
        value_norm = self.value_normalizer
        if value_norm is not None:  # statistics of this rollout's returns first, as rl_games updates them
            value_norm.update(self.storage.returns.flatten(0, 1))
        initial_ratio_error = None
        for batch in generator:
            if self.normalize_advantage_per_mini_batch:
                with torch.no_grad():
                    batch.advantages = (batch.advantages - batch.advantages.mean()) / (batch.advantages.std() + 1e-8)
            with torch.amp.autocast(
                device_type=torch.device(self.device).type, enabled=self.use_mixed_precision, dtype=torch.bfloat16
            ):
                self.actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0],
                           stochastic_output=True)
                actions_log_prob = self.actor.get_output_log_prob(batch.actions)
                values = self.critic(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[1])
                entropy = self.actor.output_entropy
                if adaptive:
                    self._adapt_learning_rate(batch.old_distribution_params, self.actor.output_distribution_params)
                log_ratio = actions_log_prob - torch.squeeze(batch.old_actions_log_prob)
                ratio = torch.exp(log_ratio)
                surrogate = -torch.squeeze(batch.advantages) * ratio
                surrogate_clipped = -torch.squeeze(batch.advantages) * torch.clamp(
                    ratio, 1.0 - self.clip_param, 1.0 + self.clip_param
                )
                surrogate_loss = torch.max(surrogate, surrogate_clipped).mean()
                returns, old_values = batch.returns, batch.values
                if value_norm is not None:  # the loss in normalised units: the head against clamped targets
                    values, returns, old_values = value_norm.unclamped(values), value_norm(returns), value_norm(old_values)
                if self.use_clipped_value_loss:
                    value_clipped = old_values + (values - old_values).clamp(-self.clip_param, self.clip_param)
                    value_losses = (values - returns).pow(2)
                    value_losses_clipped = (value_clipped - returns).pow(2)
                    value_loss = torch.max(value_losses, value_losses_clipped).mean()
                else:
                    value_loss = (returns - values).pow(2).mean()
                loss = surrogate_loss + self.value_loss_coef * value_loss - self.entropy_coef * entropy.mean()
                if self.bounds_loss_coef:
                    loss = loss + self.bounds_loss_coef * bounds_loss(self.actor.output_mean).mean()
            self.optimizer.zero_grad()
            loss.backward()
            if self.is_multi_gpu:
                self.reduce_parameters()
            nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
            nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
            self.optimizer.step()
            with torch.no_grad():
                kl, clip_fraction, ratio_error = ratio_statistics(log_ratio.float(), self.clip_param)
                if initial_ratio_error is None:
                    initial_ratio_error = ratio_error
                sums += torch.stack([x.detach().float() for x in (value_loss, surrogate_loss, entropy.mean(), kl,
                                                                  clip_fraction)])

        obs = self.storage.observations.flatten(0, 1)
        self.actor.update_normalization(obs)
        self.critic.update_normalization(obs)
        means = sums / (self.num_learning_epochs * self.num_mini_batches)
        value, surrogate, entropy, kl, clip_fraction, ratio_error = torch.cat([means, initial_ratio_error[None]]).tolist()
        self.storage.clear()
        return {"value": value, "surrogate": surrogate, "entropy": entropy,
                **dict(zip(UPDATE_DIAGNOSTICS, (kl, clip_fraction, ratio_error), strict=True))}

    def _adapt_learning_rate(self, old_params: tuple[torch.Tensor, ...], params: tuple[torch.Tensor, ...]) -> None:
        """rsl-rl's adaptive schedule for one minibatch, before its step: the rate divided by 1.5 when the mean KL
        divergence from the rollout's policy exceeds 2·desired_kl, multiplied by 1.5 below desired_kl/2 (bounds
        1e-5 and ``max_learning_rate``). The KL's one read by the host is this update's only sync per minibatch. With several GPUs the
        KL is averaged over them first, so every rank takes the same decision (rsl-rl broadcasts rank 0's)."""
        with torch.no_grad():
            kl_mean = torch.mean(self.actor.get_kl_divergence(old_params, params))
            if self.is_multi_gpu:
                torch.distributed.all_reduce(kl_mean, op=torch.distributed.ReduceOp.SUM)
                kl_mean /= self.gpu_world_size
            kl = float(kl_mean)
        if kl > self.desired_kl * 2.0:
            self.learning_rate = max(1e-5, self.learning_rate / 1.5)
        elif kl < self.desired_kl / 2.0 and kl > 0.0:
            self.learning_rate = min(self.max_learning_rate, self.learning_rate * 1.5)
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate


def trajectory_starts(dones: torch.Tensor) -> torch.Tensor:
    """[T, E] bool: where a trajectory of the rollout starts (its first step, and each step after an episode end)."""
    steps, envs = dones.shape[:2]
    ended = dones.reshape(steps, envs).bool()
    starts = torch.ones_like(ended)
    starts[1:] = ended[:-1]
    return starts


def trajectory_layout(dones: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, int]:
    """Where each step of the rollout [T, E] goes when it is cut at the episode ends into trajectories, ordered
    world by world, then in time: per step, world by world then in time ([E·T]), its place in its trajectory and
    its trajectory; and the number of trajectories (the one host sync: it sizes the padded tensors)."""
    flat_starts = trajectory_starts(dones).transpose(1, 0).reshape(-1)  # world by world, then in time
    trajectory = torch.cumsum(flat_starts, 0) - 1  # [E·T] the trajectory of each step
    index = torch.arange(flat_starts.numel(), device=dones.device)
    first = torch.cummax(torch.where(flat_starts, index, torch.zeros_like(index)), 0).values
    return index - first, trajectory, int(trajectory[-1]) + 1


def pad_trajectories(
    tensor: torch.Tensor | TensorDict, dones: torch.Tensor,
    layout: tuple[torch.Tensor, torch.Tensor, int] | None = None,
) -> tuple[torch.Tensor | TensorDict, torch.Tensor, int]:
    """``rsl_rl.utils.split_and_pad_trajectories`` in one scatter per tensor instead of one copy per trajectory:
    the rollout [T, E, ...] cut at the episode ends into trajectories (``layout``, :func:`trajectory_layout` of
    ``dones`` when None), each zero-padded to T steps: [T, trajectories, ...], with the mask of the valid steps
    [T, trajectories] and the number of trajectories."""
    steps, envs = dones.shape[:2]
    step, trajectory, count = layout or trajectory_layout(dones)
    masks = torch.zeros(steps, count, dtype=torch.bool, device=dones.device)
    masks[step, trajectory] = True

    def pad(x: torch.Tensor) -> torch.Tensor:
        out = x.new_zeros(steps, count, *x.shape[2:])
        out[step, trajectory] = x.transpose(1, 0).reshape(steps * envs, *x.shape[2:])
        return out

    if isinstance(tensor, TensorDict):
        padded = TensorDict({k: pad(v) for k, v in tensor.items()}, batch_size=[steps, count], device=tensor.device)
    else:
        padded = pad(tensor)
    return padded, masks, count


def recurrent_minibatches(
    storage: RolloutStorage, num_mini_batches: int, num_epochs: int, unpad_index: bool = False
) -> Generator[RolloutStorage.Batch, None, None]:
    """The minibatches of ``RolloutStorage.recurrent_mini_batch_generator`` (the same trajectories, hidden states
    and masks, in the same order), with the trajectories padded by :func:`pad_trajectories` and their bounds and
    hidden states gathered once for all minibatches instead of once per minibatch, so no minibatch waits on the
    device. ``unpad_index``: each batch's ``masks`` are the valid steps of its padded trajectories as indices
    (:func:`unpad_indices`, for :class:`omnigrasp.rl.ppo.rnn.IndexedRNNModel`) instead of rsl-rl's boolean mask."""
    layout = trajectory_layout(storage.dones)
    padded_obs, masks, _ = pad_trajectories(storage.observations, storage.dones, layout)
    envs = storage.num_envs // num_mini_batches
    starts = trajectory_starts(storage.dones)
    per_batch = starts[:, : envs * num_mini_batches].sum(dim=0).view(num_mini_batches, envs).sum(dim=1)
    bounds = [0, *torch.cumsum(per_batch, 0).tolist()]
    starts_by_env = starts.permute(1, 0)
    indices = unpad_indices(layout, storage.num_transitions_per_env, envs, bounds) if unpad_index else None

    def first_steps(saved: list[torch.Tensor] | None):
        """Each trajectory's hidden state at its first step, [layers, trajectories, H] (a GRU's alone, an LSTM's
        as a pair), in the generator's order: env by env, then time."""
        if saved is None:
            return None
        states = [s.permute(2, 0, 1, 3)[starts_by_env].transpose(1, 0) for s in saved]
        return states[0] if len(states) == 1 else tuple(states)

    hidden_a, hidden_c = first_steps(storage.saved_hidden_state_a), first_steps(storage.saved_hidden_state_c)

    def take(hidden, a: int, b: int):
        if hidden is None:
            return None
        return hidden[:, a:b].contiguous() if isinstance(hidden, torch.Tensor) else tuple(h[:, a:b].contiguous() for h in hidden)

    for _ in range(num_epochs):
        for i in range(num_mini_batches):
            start, stop, a, b = i * envs, (i + 1) * envs, bounds[i], bounds[i + 1]
            yield RolloutStorage.Batch(
                observations=padded_obs[:, a:b],
                actions=storage.actions[:, start:stop],
                values=storage.values[:, start:stop],
                advantages=storage.advantages[:, start:stop],
                returns=storage.returns[:, start:stop],
                old_actions_log_prob=storage.actions_log_prob[:, start:stop],
                old_distribution_params=tuple(p[:, start:stop] for p in storage.distribution_params),
                hidden_states=(take(hidden_a, a, b), take(hidden_c, a, b)),
                masks=masks[:, a:b] if indices is None else indices[i],
            )


def unpad_indices(
    layout: tuple[torch.Tensor, torch.Tensor, int], steps: int, envs: int, bounds: list[int]
) -> list[torch.Tensor]:
    """Per minibatch (``envs`` worlds each, trajectories ``bounds[i]:bounds[i + 1]``), [T, envs] int64: where each
    of its steps lies in its padded trajectories [T, trajectories] flattened, so that gathering those places gives
    ``rsl_rl.utils.unpad_trajectories``' [T, envs] (:func:`omnigrasp.rl.ppo.rnn.unpad_by_index`). A boolean mask
    gives the same steps, but applying one needs its count of true entries on the host: a sync in every forward
    and backward pass."""
    step, trajectory, _ = layout
    step, trajectory = step.view(-1, steps).T, trajectory.view(-1, steps).T  # [T, E]
    return [step[:, i * envs:(i + 1) * envs] * (b - a) + (trajectory[:, i * envs:(i + 1) * envs] - a)
            for i, (a, b) in enumerate(itertools.pairwise(bounds))]
