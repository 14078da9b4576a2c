"""Hard-negative mining: failures pull worlds toward their objects; every object stays in play."""

import numpy as np
import pytest
import torch
import yaml

from omnigrasp.objects import box_asset
from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, HardNegativeMiner, MiningCfg, TrainCfg, resume_miner, train_grasp
from omnigrasp.rl.ppo import PPOCfg, checkpoint_progress, latest_checkpoint


def test_probabilities_follow_failure_rates():
    m = HardNegativeMiner(3, MiningCfg(memory=0.5))
    assert np.allclose(m.probabilities(), 1 / 3)  # nothing seen yet: uniform
    # object 0 failed 10 of 40 episodes (it held more worlds), object 1 5 of 10, object 2 none yet
    m.add(np.array([10, 5, 0]), np.array([40, 10, 0]))
    # rates 0.25, 0.5 and, unseen, their mean 0.375: P = rate / 1.125
    assert np.allclose(m.probabilities(), [0.25 / 1.125, 0.5 / 1.125, 0.375 / 1.125])
    # the next interval: object 1 solved; old counts weigh half: (0.5*5 + 0) / (0.5*10 + 10) = 1/6
    m.add(np.array([10, 0, 4]), np.array([40, 10, 8]))
    rates = np.array([(5 + 10) / (20 + 40), 2.5 / 15, 4 / 8])
    assert np.allclose(m.probabilities(), rates / rates.sum())
    assert np.allclose(m.failures, [15, 2.5, 4]) and np.allclose(m.episodes, [60, 15, 8])


def test_count_weighting_is_the_papers_form():
    m = HardNegativeMiner(4, MiningCfg(seed=0, weighting="count", memory=1.0))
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


def test_bad_mining_settings_and_state_are_refused():
    with pytest.raises(ValueError, match="weighting"):
        MiningCfg(weighting="softmax")
    with pytest.raises(ValueError, match="memory"):
        MiningCfg(memory=0.0)
    with pytest.raises(ValueError, match="3 items"):
        HardNegativeMiner(4).load_state_dict({"failures": [1, 2, 3], "episodes": [3, 3, 3]})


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
    # the miner's counts go into the checkpoint, and a resume draws its first worlds from them
    mined = checkpoint_progress(latest_checkpoint(run_dir))["mining"]
    assert mined == {"failures": records[0]["failures_total"], "episodes": records[0]["episodes_total"]}
    # two steps end no episode: give the checkpoint counts by hand, then resume it
    checkpoint = latest_checkpoint(run_dir)
    data = torch.load(checkpoint, weights_only=False)
    data["infos"]["progress"]["mining"] = {"failures": [3.0, 1.0], "episodes": [4.0, 8.0]}
    torch.save(data, checkpoint)
    resumed_cfg = TrainCfg(env=env_cfg, ppo=ppo, max_iterations=2, run_dir=str(tmp_path / "resumed"),
                           mining=MiningCfg(interval=1), action="joint", resume=str(checkpoint))
    _, resumed_dir = train_grasp(resumed_cfg, env=GraspEnv(env_cfg, objects=objects))
    record = yaml.safe_load((resumed_dir / "mining.jsonl").read_text().splitlines()[0])
    # the resumed run's first reassignment adds its counts (none here) to the checkpoint's, kept at memory 0.5
    assert record["failures_total"] == [1.5, 0.5] and record["episodes_total"] == [2.0, 4.0]
    assert resume_miner(3, resumed_cfg.mining, mined) is None  # other objects: start again, said in one line
