"""Hard-negative mining: failures pull worlds toward their objects; every object stays in play."""

import numpy as np
import pytest
import yaml

from omnigrasp.objects import box_asset
from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, HardNegativeMiner, MiningCfg, TrainCfg, train_grasp
from omnigrasp.rl.ppo import PPOCfg


def test_probabilities_follow_failures():
    m = HardNegativeMiner(4, MiningCfg(seed=0))
    assert np.allclose(m.probabilities(), 0.25)  # no failure yet: uniform
    m.add(np.array([0, 1, 3, 0]), np.array([5, 5, 5, 5]))
    # P(j) = s_j / sum s: 0, 1/4, 3/4, 0
    assert np.allclose(m.probabilities(), [0.0, 0.25, 0.75, 0.0])
    ids = m.assign(1000)
    counts = np.bincount(ids, minlength=4)
    assert ids == sorted(ids)  # grouped by object, as the scene replicates them
    assert counts.min() >= 1  # every object kept at least once
    assert counts[0] == 1 and counts[3] == 1  # objects without failures keep exactly their one world
    # the remaining 996 worlds split about 1:3 between objects 1 and 2
    assert counts[2] / (counts[1] + counts[2]) == pytest.approx(0.75, abs=0.05)


def test_fewer_worlds_than_objects():
    m = HardNegativeMiner(10)
    m.add(np.arange(10.0), np.ones(10))
    ids = m.assign(4)
    assert len(set(ids)) == 4  # distinct objects, no repeats


def test_training_with_mining_rebuilds_the_env(tmp_path):
    objects = [box_asset(), box_asset((0.02, 0.05, 0.04), name="flat")]
    env_cfg = GraspEnvCfg(num_envs=3, log_interval=2)
    ppo = PPOCfg(num_steps_per_env=2, mlp_hidden_dims=(32, 32, 32), rnn_hidden_dim=16, save_interval=100)
    cfg = TrainCfg(env=env_cfg, ppo=ppo, max_iterations=2, run_dir=str(tmp_path), mining=MiningCfg(interval=1),
                   action="joint")
    first = GraspEnv(env_cfg, objects=objects)
    runner, run_dir = train_grasp(cfg, env=first)
    assert runner.env is not first
    # per-object state is carried over, not solved again: the same pre-grasps and start bank
    assert runner.env.start_bank is first.start_bank and runner.env.pregrasps == first.pregrasps
    records = [yaml.safe_load(line) for line in (run_dir / "mining.jsonl").read_text().splitlines()]
    assert len(records) == 1 and records[0]["rebuild_s"] > 0
    assert sum(records[0]["worlds_per_object"]) == 3 and min(records[0]["worlds_per_object"]) >= 1
    assert runner.current_learning_iteration == 1  # the last finished iteration, as rsl-rl's learn() leaves it
