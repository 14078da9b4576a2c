"""Reward and termination tables: a new term is one function and one config entry, logged without more code."""

from types import SimpleNamespace

import pytest
import torch

from omnigrasp.objects import box_asset
from omnigrasp.rl import RewardManager, RewardTerm, TerminationManager, TerminationTerm
from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, RewardCfg, grasp_reward_terms


def hands_above_table(state, *, table_top: float) -> torch.Tensor:
    """A term of one's own: how far the wrists are above the table top, on average [m]."""
    return state.hand_pos[:, 30:32, 2].mean(dim=-1) - table_top


def test_a_new_reward_term_is_one_function_and_one_entry():
    terms = {**grasp_reward_terms(), "hands_above_table": RewardTerm(func=hands_above_table, weight=0.01,
                                                                     params={"table_top": 0.76})}
    env = GraspEnv(GraspEnvCfg(num_envs=2, reward=RewardCfg(terms=terms)), objects=[box_asset()])
    _, reward, _, extras = env.step(torch.zeros(2, env.num_actions))
    log = extras["log"]
    assert "/reward/hands_above_table" in log
    wrists = env.scene.body_pos[:, env._slot_bodies][:, 30:32, 2].mean(dim=-1)
    added = 0.01 * (wrists - 0.76)
    torch.testing.assert_close(env.rewards.values["hands_above_table"], added)
    # the total is the sum of every weighted term, the new one included
    torch.testing.assert_close(reward, sum(env.rewards.values.values()))
    assert float(log["/reward/hands_above_table"]) == pytest.approx(float(added.mean()))


def test_reward_manager_checks_its_terms():
    state = SimpleNamespace(x=torch.ones(3))
    m = RewardManager({"a": RewardTerm(func=lambda s: s.x, weight=2.0), "b": RewardTerm(func=lambda s, k: k * s.x,
                                                                                       params={"k": -0.5})}, 3)
    assert m.compute(state).tolist() == [1.5, 1.5, 1.5]  # 2·1 − 0.5·1
    assert set(m.log()) == {"/reward/a", "/reward/b"}
    wrong = RewardManager({"c": RewardTerm(func=lambda s: s.x[:2])}, 3)
    with pytest.raises(ValueError, match=r"reward term 'c' returned shape \(2,\), expected \(3,\)"):
        wrong.compute(state)
    with pytest.raises(TypeError, match="must be a RewardTerm"):
        RewardManager({"d": lambda s: s.x}, 3)


def test_a_failure_on_the_last_step_is_not_a_time_out():
    state = SimpleNamespace(fail=torch.tensor([True, False, True]), end=torch.tensor([True, True, False]),
                            device=torch.device("cpu"))
    m = TerminationManager({"fail": TerminationTerm(func=lambda s: s.fail),
                            "end": TerminationTerm(func=lambda s: s.end, time_out=True)}, 3)
    terminated, time_out = m.compute(state)
    assert terminated.tolist() == [True, False, True] and time_out.tolist() == [False, True, False]
    assert float(m.log()["/termination/end"]) == pytest.approx(2 / 3)
    with pytest.raises(ValueError, match="needs a time-out term"):
        TerminationManager({"fail": TerminationTerm(func=lambda s: s.fail)}, 3)
