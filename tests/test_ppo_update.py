"""HostLightPPO's update against rsl-rl's: same minibatches, same parameters, same logged losses."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import pytest
import torch
from rsl_rl.algorithms import PPO
from tensordict import TensorDict

from omnigrasp.rl.ppo import (
    UPDATE_DIAGNOSTICS,
    HostLightPPO,
    PPOCfg,
    bounds_loss,
    ratio_statistics,
    recurrent_minibatches,
)

ENVS, STEPS, ACTIONS = 8, 6, 3


def _filled_algorithm(ppo: PPOCfg, seed: int = 0, models: PPOCfg | None = None, host_light: bool = False) -> PPO:
    """rsl-rl's PPO on small networks with a rollout of random observations, rewards and episode ends (several per
    world, so the recurrent minibatches hold more trajectories than worlds), returns computed. A first rollout is
    dropped, so the worlds' first trajectories start mid-episode, from a recurrent state that is not zero.
    ``host_light``: built as HostLightPPO, with its own arguments (rsl-rl's PPO otherwise)."""
    torch.manual_seed(seed)
    obs = lambda: TensorDict({"policy": torch.randn(ENVS, 5), "critic": torch.randn(ENVS, 7)}, batch_size=[ENVS])  # noqa: E731
    cfg = ppo.runner_dict(ENVS)
    if models is not None:  # the networks' classes from another config (same sizes, same seed: the same weights)
        for key in ("actor", "critic"):
            other = models.runner_dict(ENVS)[key]
            cfg[key]["class_name"] = other["class_name"]
            cfg[key].pop("input_align", None)
            if "input_align" in other:
                cfg[key]["input_align"] = other["input_align"]
    cfg["multi_gpu"] = None
    if not host_light:
        cfg["algorithm"]["class_name"] = "PPO"
        cfg["algorithm"].pop("max_learning_rate", None)  # HostLightPPO's argument (rsl-rl's bound is 1e-2)
    alg = PPO.construct_algorithm(obs(), SimpleNamespace(num_envs=ENVS, num_actions=ACTIONS), cfg, "cpu")
    with torch.inference_mode():  # as OnPolicyRunner.learn collects
        for rollout in range(2):
            alg.storage.clear()
            for _ in range(STEPS):
                o = obs()
                alg.act(o)
                dones = (torch.rand(ENVS) < (0.3 if rollout else 0.0)).float()
                alg.process_env_step(o, torch.randn(ENVS), dones, {"time_outs": torch.zeros(ENVS)})
        alg.compute_returns(obs())
    return alg


@pytest.mark.parametrize("rnn_type", ["gru", "lstm", None])
def test_host_light_update_gives_rsl_rl_s_parameters_and_losses(rnn_type):
    ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS // 4, num_learning_epochs=2,
                 mlp_hidden_dims=(16, 16), rnn_type=rnn_type, rnn_hidden_dim=8)
    reference, host_light = _filled_algorithm(ppo), _filled_algorithm(ppo)  # the same seed: the same start
    host_light.__class__ = HostLightPPO
    if rnn_type is None:  # the plain minibatches are shuffled: both draw the same permutations
        torch.manual_seed(1)
    losses = reference.update()
    if rnn_type is None:
        torch.manual_seed(1)
    light_losses = host_light.update()
    for a, b in zip(reference.actor.parameters(), host_light.actor.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-6)
    for a, b in zip(reference.critic.parameters(), host_light.critic.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-6)
    assert light_losses.keys() == {*losses, *UPDATE_DIAGNOSTICS}
    for k in losses:
        assert light_losses[k] == pytest.approx(losses[k], rel=1e-5, abs=1e-7)
    assert host_light.storage.step == 0  # the storage is cleared for the next rollout


def test_ratio_statistics_by_hand():
    log_ratio = torch.log(torch.tensor([1.0, 1.1, 0.7, 2.0]))
    kl, clipped, error = ratio_statistics(log_ratio, clip=0.2)
    # (r − 1) − log r per sample: 0, 0.1 − ln 1.1, −0.3 − ln 0.7, 1 − ln 2
    expected_kl = (0.0 + (0.1 - math.log(1.1)) + (-0.3 - math.log(0.7)) + (1.0 - math.log(2.0))) / 4
    assert float(kl) == pytest.approx(expected_kl, rel=1e-5)
    assert float(clipped) == pytest.approx(0.5)  # 0.7 and 2.0 lie outside [0.8, 1.2]
    assert float(error) == pytest.approx((0.0 + 0.1 + 0.3 + 1.0) / 4, rel=1e-5)


@pytest.mark.parametrize("rnn_type", ["gru", None])
def test_initial_ratio_error_is_zero_when_the_update_sees_the_rollout_s_policy(rnn_type):
    """The first minibatch's ratio is 1 when the update replays the rollout's policy; recurrent states out of step
    by one rollout step show in it."""
    ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS // 4, num_learning_epochs=1,
                 mlp_hidden_dims=(16, 16), rnn_type=rnn_type, rnn_hidden_dim=8)
    alg = _filled_algorithm(ppo)
    alg.__class__ = HostLightPPO
    losses = alg.update()
    assert losses["initial_ratio_error"] < 1e-5
    assert 0.0 <= losses["clip_fraction"] <= 1.0 and losses["approx_kl"] >= 0.0
    if rnn_type is not None:
        shifted = _filled_algorithm(ppo)
        shifted.__class__ = HostLightPPO
        saved = shifted.storage.saved_hidden_state_a
        with torch.inference_mode():  # the storage holds inference tensors, as OnPolicyRunner fills it
            saved[0].copy_(torch.roll(saved[0], 1, dims=0))  # each step given the previous step's recurrent state
        assert shifted.update()["initial_ratio_error"] > 1e-3


@pytest.mark.parametrize("desired_kl, factor", [(1e-20, 1 / 1.5), (1e3, 1.5)])
def test_adaptive_schedule_steers_the_learning_rate_by_the_kl(desired_kl, factor):
    """PPOCfg.schedule="adaptive": every minibatch whose KL from the rollout's policy lies above 2·desired_kl divides
    the rate by 1.5, below desired_kl/2 multiplies it (bounds 1e-5, 1e-2). The first minibatch sees the rollout's
    own policy (KL 0, or float noise of ~1e-14), so 7 or 8 of the 8 minibatches change it."""
    ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS // 4, num_learning_epochs=2,
                 mlp_hidden_dims=(16, 16), rnn_type="gru", rnn_hidden_dim=8, schedule="adaptive", desired_kl=desired_kl)
    alg = _filled_algorithm(ppo)
    alg.__class__ = HostLightPPO
    assert alg.schedule == "adaptive" and alg.desired_kl == desired_kl
    alg.update()
    candidates = [min(1e-2, max(1e-5, 5e-4 * factor**n)) for n in (7, 8)]
    assert any(alg.learning_rate == pytest.approx(c, rel=1e-6) for c in candidates), (alg.learning_rate, candidates)
    assert all(g["lr"] == alg.learning_rate for g in alg.optimizer.param_groups)


def test_adaptive_rate_stays_under_its_bound():
    """With a KL far below the target every minibatch multiplies the rate by 1.5; PPOCfg.max_learning_rate (None: the
    start rate) caps it, where rsl-rl's bound of 1e-2 let a fresh policy's rate climb 7.6× in its first update."""
    ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS // 4, num_learning_epochs=2,
                 mlp_hidden_dims=(16, 16), schedule="adaptive", desired_kl=1e3)
    assert ppo.runner_dict(ENVS)["algorithm"]["max_learning_rate"] == 5e-4
    alg = _filled_algorithm(ppo, host_light=True)
    alg.update()
    assert alg.learning_rate == pytest.approx(5e-4)
    capped = _filled_algorithm(dataclasses.replace(ppo, learning_rate=1e-4, max_learning_rate=3e-4), host_light=True)
    capped.update()
    assert capped.learning_rate == pytest.approx(3e-4)  # 1e-4 · 1.5³ = 3.4e-4 would pass it
    assert "max_learning_rate" not in PPOCfg(host_light_update=False).runner_dict(ENVS)["algorithm"]


@pytest.mark.parametrize("rnn_type", ["gru", None])
def test_host_light_adaptive_schedule_gives_rsl_rl_s_rates_and_parameters(rnn_type):
    ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS // 4, num_learning_epochs=3,
                 mlp_hidden_dims=(16, 16), rnn_type=rnn_type, rnn_hidden_dim=8, schedule="adaptive", desired_kl=2e-3)
    reference, host_light = _filled_algorithm(ppo), _filled_algorithm(ppo)
    host_light.__class__ = HostLightPPO
    rates = {}
    for name, alg in (("reference", reference), ("host_light", host_light)):
        seen = []
        step = alg.optimizer.step
        alg.optimizer.step = lambda *a, _step=step, _seen=seen, _alg=alg: (_seen.append(_alg.learning_rate), _step(*a))[1]
        torch.manual_seed(1)  # the plain minibatches are shuffled: both draw the same permutations
        alg.update()
        rates[name] = seen
    assert rates["host_light"] == pytest.approx(rates["reference"], rel=1e-9)
    assert len(set(rates["reference"])) > 2  # the rate moved, down and up, minibatch by minibatch
    for a, b in zip(reference.actor.parameters(), host_light.actor.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-6)


def test_bounds_loss_by_hand():
    mean = torch.tensor([[0.5, -1.0, 1.1], [1.6, -2.1, 0.0]])
    # only what lies beyond ±1.1 counts, squared: row 0 nothing; row 1 0.5² + 1.0²
    torch.testing.assert_close(bounds_loss(mean), torch.tensor([0.0, 0.25 + 1.0]))


def test_bounds_loss_coef_changes_the_update_only_for_means_beyond_the_bound():
    def updated(coef: float, shift: float):
        ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS // 4, num_learning_epochs=2,
                     mlp_hidden_dims=(16, 16), rnn_type="gru", rnn_hidden_dim=8)
        alg = _filled_algorithm(ppo)
        alg.__class__ = HostLightPPO
        alg.bounds_loss_coef = coef
        with torch.no_grad():  # the last layer's bias moves every action mean by `shift`
            list(alg.actor.mlp.parameters())[-1].add_(shift)
        alg.update()
        return torch.cat([p.detach().flatten() for p in alg.actor.parameters()])

    inside = updated(0.0, 0.0)
    torch.testing.assert_close(updated(10.0, 0.0), inside, rtol=0, atol=0)  # means within ±1.1: no penalty
    beyond_plain, beyond_bounded = updated(0.0, 3.0), updated(10.0, 3.0)
    assert (beyond_bounded - beyond_plain).abs().max() > 1e-4
    assert HostLightPPO.bounds_loss_coef == 0.0
    assert PPOCfg(bounds_loss_coef=10.0).runner_dict(8)["algorithm"]["bounds_loss_coef"] == 10.0
    assert "bounds_loss_coef" not in PPOCfg().runner_dict(8)["algorithm"]  # rsl-rl's PPO takes no such argument
    with pytest.raises(ValueError, match="needs host_light_update"):
        PPOCfg(bounds_loss_coef=10.0, host_light_update=False)


def test_fixed_schedule_keeps_the_learning_rate_and_bad_schedules_are_refused():
    ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS // 4, num_learning_epochs=2,
                 mlp_hidden_dims=(16, 16), rnn_type="gru", rnn_hidden_dim=8, schedule="fixed")
    alg = _filled_algorithm(ppo)
    alg.__class__ = HostLightPPO
    alg.update()
    assert alg.learning_rate == 5e-4
    with pytest.raises(ValueError, match="schedule must be"):
        PPOCfg(schedule="linear")
    with pytest.raises(ValueError, match="desired_kl must be > 0"):
        PPOCfg(desired_kl=0.0)
    with pytest.raises(ValueError, match="learning_rate must be > 0"):
        PPOCfg(learning_rate=-5e-4)


def test_recurrent_minibatches_match_rsl_rl_s_generator():
    """Trajectories, masks, hidden states and per-world tensors of every minibatch, in rsl-rl's order."""
    alg = _filled_algorithm(PPOCfg(num_steps_per_env=STEPS, mlp_hidden_dims=(16,), rnn_type="lstm", rnn_hidden_dim=4))
    ours = list(recurrent_minibatches(alg.storage, 4, 2))
    theirs = list(alg.storage.recurrent_mini_batch_generator(4, 2))
    assert len(ours) == len(theirs) == 8
    assert sum(b.masks.shape[1] for b in ours[:4]) > ENVS  # episodes ended: more trajectories than worlds
    assert ours[0].hidden_states[0][0].abs().sum() > 0  # trajectories that continue an episode: a state to carry
    for a, b in zip(ours, theirs, strict=True):
        for key in ("policy", "critic"):
            assert torch.equal(a.observations[key], b.observations[key])
        assert torch.equal(a.masks, b.masks)
        for name in ("actions", "values", "advantages", "returns", "old_actions_log_prob"):
            assert torch.equal(getattr(a, name), getattr(b, name))
        for ha, hb in zip(a.hidden_states, b.hidden_states, strict=True):
            for x, y in zip(ha, hb, strict=True):
                assert torch.equal(x, y)


def test_host_light_update_selects_the_algorithm():
    assert PPOCfg(host_light_update=True).runner_dict(4)["algorithm"]["class_name"] == "omnigrasp.rl.ppo.update:HostLightPPO"
    assert PPOCfg(host_light_update=False).runner_dict(4)["algorithm"]["class_name"] == "PPO"


def test_pad_trajectories_matches_rsl_rl_s_split_and_pad():
    """Episode ends anywhere, none in some worlds, one at the last step: the same padded trajectories and masks as
    rsl-rl's, for a tensor and for a TensorDict of observation groups."""
    from rsl_rl.utils import split_and_pad_trajectories

    from omnigrasp.rl.ppo import pad_trajectories

    torch.manual_seed(3)
    dones = (torch.rand(STEPS, ENVS, 1) < 0.35).float()
    dones[:, 0] = 0  # a world whose one trajectory spans the rollout
    dones[-1, 1] = 1
    x = torch.randn(STEPS, ENVS, 4)
    obs = TensorDict({"policy": x, "critic": torch.randn(STEPS, ENVS, 2)}, batch_size=[STEPS, ENVS])
    for data in (x, obs):
        ours, our_masks, count = pad_trajectories(data, dones)
        theirs, their_masks = split_and_pad_trajectories(data, dones)
        assert torch.equal(our_masks, their_masks) and count == their_masks.shape[1] > ENVS
        for key in ("policy", "critic") if isinstance(data, TensorDict) else (None,):
            a, b = (ours, theirs) if key is None else (ours[key], theirs[key])
            assert torch.equal(a, b)


def test_recurrent_update_selects_the_model():
    assert PPOCfg().runner_dict(4)["critic"]["class_name"] == "MLPModel"  # the default has no recurrent layer
    assert PPOCfg(rnn_type="gru").runner_dict(4)["critic"]["class_name"] == "omnigrasp.rl.ppo.rnn:IndexedRNNModel"
    assert PPOCfg(rnn_type="gru", recurrent_update="masked").runner_dict(4)["actor"]["class_name"] == "RNNModel"
    assert PPOCfg(rnn_type=None, recurrent_update="masked").runner_dict(4)["actor"]["class_name"] == "MLPModel"
    with pytest.raises(ValueError, match="recurrent_update must be one of"):
        PPOCfg(recurrent_update="packed")  # retired: slower on the GPU and no longer measured
    # a checkpoint's settings: retired fields are dropped, missing ones take their defaults
    saved = PPOCfg.from_checkpoint({"mixed_precision": False, "torch_compile_mode": None, "rnn_type": "gru",
                                    "mlp_hidden_dims": [64, 32]})
    assert saved.rnn_type == "gru" and saved.mlp_hidden_dims == (64, 32) and saved.max_learning_rate is None


def test_benchmark_ppo_overrides_read_numbers_as_their_fields_type():
    """`--train-ppo` / `--ppo` values: YAML 1.1 reads ``2e-5`` as text; a float field takes it as a number."""
    from benchmarks.env import ppo_overrides

    assert ppo_overrides("learning_rate=2e-5,schedule=fixed,tf32_matmul=false") == {
        "learning_rate": 2e-5, "schedule": "fixed", "tf32_matmul": False}
    assert ppo_overrides("bounds_loss_coef=10")["bounds_loss_coef"] == 10.0
    assert ppo_overrides("obs_clip=null")["obs_clip"] is None
    with pytest.raises(SystemExit, match="learning_rate takes a number"):
        ppo_overrides("learning_rate=fast")
    with pytest.raises(SystemExit, match="'lr=1' is not FIELD=VALUE"):
        ppo_overrides("lr=1", "--ppo")


def test_value_normalization_makes_the_critic_answer_in_return_units():
    """The critic's output is inverse(head) = μ + (σ + eps)·head under the running statistics of the returns."""
    ppo = PPOCfg(num_steps_per_env=STEPS, mlp_hidden_dims=(16,), rnn_type=None, value_normalization=True)
    alg = _filled_algorithm(ppo, host_light=True)
    norm = alg.value_normalizer
    obs = TensorDict({"policy": torch.randn(ENVS, 5), "critic": torch.randn(ENVS, 7)}, batch_size=[ENVS])
    with torch.no_grad():
        norm._mean.fill_(0.0)
        norm._std.fill_(1.0 - norm.eps)
        head = alg.critic(obs)
        norm._mean.fill_(2.0)
        norm._std.fill_(3.0 - norm.eps)
        torch.testing.assert_close(alg.critic(obs), 2.0 + 3.0 * head)
    assert _filled_algorithm(PPOCfg(num_steps_per_env=STEPS, rnn_type=None), host_light=True).value_normalizer is None


def test_value_normalization_loss_by_hand_and_checkpoint():
    """One minibatch, one epoch: the statistics become the rollout's returns' mean and std, and the logged value loss
    is rsl-rl's clipped loss between the critic head and the normalised returns, clamped to ±5."""
    ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS, num_learning_epochs=1, mlp_hidden_dims=(16,),
                 rnn_type=None, value_normalization=True)
    alg = _filled_algorithm(ppo, host_light=True)
    st = alg.storage
    returns, old_values = st.returns.flatten(0, 1).clone(), st.values.flatten(0, 1).clone()
    with torch.no_grad():  # the head before the step; the rollout's values are its output at the start statistics
        values_now = alg.critic(st.observations.flatten(0, 1))
    torch.testing.assert_close(old_values, values_now)
    head = values_now / (1.0 + 1e-5)  # statistics at the start: mean 0, std 1
    mean, std = returns.mean(), returns.std(unbiased=False)
    assert alg.update()["value"] == pytest.approx(float(_clipped_value_loss(head, old_values, returns, mean, std)),
                                                  rel=1e-4)
    norm = alg.value_normalizer
    assert float(norm._mean) == pytest.approx(float(mean), rel=1e-5)
    assert float(norm._std) == pytest.approx(float(std), rel=1e-5)
    other = _filled_algorithm(ppo, seed=1, host_light=True)  # a checkpoint carries the statistics
    other.load(alg.save(), None, strict=True)
    assert float(other.value_normalizer._mean) == float(norm._mean)


def _clipped_value_loss(head, old_values, returns, mean, std, clip=0.2, bound=5.0):
    scale = std + 1e-5
    target = ((returns - mean) / scale).clamp(-bound, bound)
    old = ((old_values - mean) / scale).clamp(-bound, bound)
    clipped = old + (head - old).clamp(-clip, clip)
    return torch.max((head - target) ** 2, (clipped - target) ** 2).mean()


def test_value_normalization_needs_the_host_light_update():
    assert PPOCfg(value_normalization=True).runner_dict(8)["algorithm"]["value_normalization"] is True
    assert "value_normalization" not in PPOCfg().runner_dict(8)["algorithm"]  # rsl-rl's PPO takes no such argument
    with pytest.raises(ValueError, match="value_normalization needs host_light_update"):
        PPOCfg(value_normalization=True, host_light_update=False)


def test_cli_defaults_are_ppo_cfg_s():
    """`omnigrasp train grasp` spells PPOCfg's defaults out as literals: they must stay the same."""
    from omnigrasp.cli import build_parser

    a = build_parser().parse_args(["train", "grasp"])
    cfg = PPOCfg()
    assert (a.learning_rate, a.schedule, a.desired_kl, a.bounds_loss_coef, a.value_normalization) == (
        cfg.learning_rate, cfg.schedule, cfg.desired_kl, cfg.bounds_loss_coef, cfg.value_normalization)
    assert build_parser().parse_args(["train", "grasp", "--schedule", "fixed"]).schedule == "fixed"


def test_unpad_indices_give_rsl_rl_s_unpadded_steps():
    """Every minibatch's valid steps gathered at its indices (``recurrent_minibatches(..., unpad_index=True)``)
    equal rsl-rl's boolean unpadding of the same padded trajectories, and both are the rollout's own steps."""
    from rsl_rl.utils import unpad_trajectories

    from omnigrasp.rl.ppo import unpad_by_index

    alg = _filled_algorithm(PPOCfg(num_steps_per_env=STEPS, mlp_hidden_dims=(16,), rnn_hidden_dim=4))
    masked = list(recurrent_minibatches(alg.storage, 4, 1))
    indexed = list(recurrent_minibatches(alg.storage, 4, 1, unpad_index=True))
    assert sum(b.masks.shape[1] for b in masked) > ENVS  # episodes ended: more trajectories than worlds
    envs = ENVS // 4
    for i, (m, x) in enumerate(zip(masked, indexed, strict=True)):
        assert x.masks.dtype == torch.int64 and x.masks.shape == (STEPS, envs)
        padded = m.observations["policy"]
        assert torch.equal(x.observations["policy"], padded)
        expected = unpad_trajectories(padded, m.masks)
        assert torch.equal(unpad_by_index(padded, x.masks), expected)
        assert torch.equal(expected, alg.storage.observations["policy"][:, i * envs:(i + 1) * envs])


@pytest.mark.parametrize("recurrent_update", ["indexed", "masked"])
def test_host_light_update_applies_no_boolean_mask_per_minibatch(recurrent_update):
    """With IndexedRNNModel the update's only boolean gathers (a host sync each on the GPU) are the two of the
    first hidden states, once per update; rsl-rl's RNNModel unpads with a boolean mask in every forward and backward
    pass of the actor and the critic."""
    from torch.profiler import ProfilerActivity, profile

    epochs, minibatches = 2, 4
    ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS // minibatches, num_learning_epochs=epochs,
                 mlp_hidden_dims=(16,), rnn_type="gru", rnn_hidden_dim=8, recurrent_update=recurrent_update)
    alg = _filled_algorithm(ppo, host_light=True)
    indexed = recurrent_update == "indexed"
    assert getattr(alg.actor, "unpads_by_index", False) == indexed
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        alg.update()
    nonzero = sum(e.count for e in prof.key_averages() if e.key == "aten::nonzero")
    assert nonzero == (2 if indexed else 2 + 4 * epochs * minibatches)


def _assert_same_parameters(narrow: torch.nn.Module, wide: torch.nn.Module, atol: float) -> None:
    """The parameters of two models equal, where ``wide``'s RNN input weights may carry zero columns more."""
    for (name, a), b in zip(narrow.named_parameters(), wide.parameters(), strict=True):
        if a.shape != b.shape:
            assert name.endswith("weight_ih_l0") and a.shape[0] == b.shape[0] and a.shape[1] < b.shape[1], name
            assert torch.all(b[:, a.shape[1]:] == 0.0), f"{name}: the widened input's weights moved off zero"
            b = b[:, : a.shape[1]]
        torch.testing.assert_close(a, b, rtol=0, atol=atol)


@pytest.mark.parametrize("rnn_type", ["gru", "lstm"])
def test_widened_rnn_input_computes_and_learns_as_rsl_rl_s_model(rnn_type):
    """IndexedRNNModel widens the RNN input (5 policy, 7 critic observations) with zeros to a multiple of 8: the
    rollout takes rsl-rl's RNNModel's actions, an update lands on its parameters, and the added weights stay 0."""
    ppo = PPOCfg(num_steps_per_env=STEPS, minibatch_size=ENVS * STEPS // 4, num_learning_epochs=2,
                 mlp_hidden_dims=(16, 16), rnn_type=rnn_type, rnn_hidden_dim=8)
    masked = PPOCfg(rnn_type=rnn_type, recurrent_update="masked")
    reference, wide = _filled_algorithm(ppo, models=masked, host_light=True), _filled_algorithm(ppo, host_light=True)
    assert reference.actor.rnn.rnn.input_size == 5 and reference.critic.rnn.rnn.input_size == 7
    assert wide.actor.rnn.rnn.input_size == 8 and wide.critic.rnn.rnn.input_size == 8
    # the same rollout from the same weights (to float rounding: the GEMM sums 8 products where rsl-rl's sums 5)
    torch.testing.assert_close(reference.storage.actions, wide.storage.actions, rtol=0, atol=1e-6)
    reference.update()
    wide.update()
    _assert_same_parameters(reference.actor, wide.actor, atol=1e-6)
    _assert_same_parameters(reference.critic, wide.critic, atol=1e-6)


def test_widened_rnn_input_follows_input_align_and_old_checkpoints_keep_their_width():
    obs = TensorDict({"policy": torch.randn(2, 19)}, batch_size=[2])
    from omnigrasp.rl.ppo import IndexedRNNModel

    for align, width in ((8, 24), (4, 20), (1, 19)):
        model = IndexedRNNModel(obs, {"actor": ["policy"]}, "actor", 3, hidden_dims=(4,), rnn_type="gru",
                                rnn_hidden_dim=4, input_align=align)
        assert model.rnn.rnn.input_size == width and model.rnn.rnn.weight_ih_l0.shape == (12, width)
    with pytest.raises(ValueError, match="input_align"):
        IndexedRNNModel(obs, {"actor": ["policy"]}, "actor", 3, rnn_type="gru", input_align=0)
    with pytest.raises(ValueError, match="rnn_input_align"):
        PPOCfg(rnn_input_align=0)
    assert PPOCfg(rnn_type="gru").runner_dict(4)["actor"]["input_align"] == 8
    assert "input_align" not in PPOCfg(rnn_type="gru", recurrent_update="masked").runner_dict(4)["actor"]
    assert PPOCfg.from_checkpoint({"rnn_input_align": 1}).rnn_input_align == 1


def test_widened_rnn_exports_give_the_model_s_actions(tmp_path):
    """The TorchScript export of a widened model pads its input too and acts as the model does, step by step."""
    alg = _filled_algorithm(PPOCfg(num_steps_per_env=STEPS, mlp_hidden_dims=(16,), rnn_type="gru", rnn_hidden_dim=8))
    actor = alg.actor.eval()
    assert actor.input_pad == 3
    path = tmp_path / "policy.pt"
    torch.jit.save(torch.jit.script(actor.as_jit()), str(path))
    exported = torch.jit.load(str(path))
    actor.reset()
    obs = torch.randn(3, 1, 5)
    with torch.inference_mode():
        for o in obs:
            expected = actor(TensorDict({"policy": o}, batch_size=[1]))
            torch.testing.assert_close(exported(o), expected, rtol=0, atol=1e-6)
    onnx = actor.as_onnx()
    assert onnx(*onnx.get_dummy_inputs())[0].shape == (1, ACTIONS)  # the traced module takes the 5 observations
