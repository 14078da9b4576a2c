"""Normalised observations clamped to ±PPOCfg.obs_clip, as the paper's rl_games normaliser does."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import torch
from rsl_rl.algorithms import PPO
from rsl_rl.modules import EmpiricalNormalization
from tensordict import TensorDict

from omnigrasp.rl.ppo import ClippedNormalization, PPOCfg, clip_normalized_observations


def test_a_dimension_silent_for_long_enters_clipped():
    """10,000 samples with dimension 1 at zero (a finger that never touched), then a contact force of 5 (log-scaled):
    rsl-rl's normaliser passes it on as 5 / (0 + 0.01) = 500; the clipped one as 5, the same statistics kept."""
    data = torch.stack([torch.randn(10_000), torch.zeros(10_000)], dim=1)
    plain, clipped = EmpiricalNormalization(2), ClippedNormalization(2, clip=5.0)
    for norm in (plain, clipped):
        norm.train()
        norm.update(data)
    x = torch.tensor([[0.5, 5.0], [-20.0, 0.0]])
    assert plain(x)[0, 1].item() == pytest.approx(500.0, rel=1e-4)
    assert clipped(x)[0, 1].item() == 5.0 and clipped(x)[1, 0].item() == -5.0
    torch.testing.assert_close(clipped(x)[0, 0], plain(x)[0, 0])  # inside the clip: rsl-rl's value
    assert clipped.state_dict().keys() == plain.state_dict().keys()  # checkpoints keep rsl-rl's keys
    torch.testing.assert_close(clipped.std, plain.std)


def test_the_clip_must_be_positive():
    with pytest.raises(ValueError, match="must be positive, got 0"):
        ClippedNormalization(3, clip=0.0)


def _algorithm(ppo: PPOCfg) -> PPO:
    obs = TensorDict({"policy": torch.randn(4, 5), "critic": torch.randn(4, 7)}, batch_size=[4])
    cfg = ppo.runner_dict(4)
    cfg["multi_gpu"] = None
    alg = PPO.construct_algorithm(obs, SimpleNamespace(num_envs=4, num_actions=3), cfg, "cpu")
    for model in (alg.actor, alg.critic):
        model.obs_normalizer.update(torch.randn(64, model.obs_dim) * 3 + 1)
    return alg


def test_swapping_in_the_clip_keeps_statistics_and_in_range_outputs():
    ppo = PPOCfg(num_steps_per_env=2, mlp_hidden_dims=(8,), rnn_type=None)
    alg = _algorithm(ppo)
    obs = TensorDict({"policy": torch.randn(4, 5), "critic": torch.randn(4, 7)}, batch_size=[4])
    before_actor, before_critic = alg.actor(obs), alg.critic(obs)
    means = [m.obs_normalizer.mean for m in (alg.actor, alg.critic)]
    clip_normalized_observations(alg, 5.0)
    for model, mean in zip((alg.actor, alg.critic), means, strict=True):
        assert isinstance(model.obs_normalizer, ClippedNormalization)
        torch.testing.assert_close(model.obs_normalizer.mean, mean)
    torch.testing.assert_close(alg.actor(obs), before_actor)  # these inputs normalise inside ±5
    torch.testing.assert_close(alg.critic(obs), before_critic)
    far = TensorDict({"policy": torch.full((4, 5), 1e4), "critic": torch.full((4, 7), 1e4)}, batch_size=[4])
    assert alg.actor.get_latent(far).abs().max().item() == 5.0


def test_configs_clip_and_checkpoints_keep_their_clip():
    assert PPOCfg().obs_clip == 5.0 and PPOCfg().runner_dict(4)["obs_clip"] == 5.0
    assert PPOCfg(obs_normalization=False).runner_dict(4)["obs_clip"] is None  # nothing to clip
    saved = {"learning_rate": 5e-4, "mlp_hidden_dims": [64, 64], "obs_clip": None, "schedule": "fixed"}
    assert PPOCfg.from_checkpoint(saved).obs_clip is None and PPOCfg.from_checkpoint(saved).schedule == "fixed"
    assert PPOCfg.from_checkpoint(saved).mlp_hidden_dims == (64, 64)
    assert PPOCfg.from_checkpoint({**saved, "obs_clip": 5.0}).obs_clip == 5.0
