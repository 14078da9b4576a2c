"""eval's progress bar reaches its total when every episode ends before the step limit."""

import re

import torch

from omnigrasp.rl.grasp import METRIC_NAMES
from omnigrasp.rl.grasp.evaluate import _run_one_episode_each


class _EpisodesEndAt:
    """The slice of GraspEnv that the evaluation loop uses: every world's episode ends at step ``end``."""

    def __init__(self, end: int, num_envs: int = 2, max_episode_length: int = 900):
        self.end, self.num_envs, self.max_episode_length = end, num_envs, max_episode_length
        self.device = torch.device("cpu")
        self.steps = 0
        self.last_episode_metrics = {k: torch.ones(num_envs) for k in METRIC_NAMES}

    def get_observations(self):
        return torch.zeros(self.num_envs, 1)

    def step(self, actions):
        self.steps += 1
        done = torch.full((self.num_envs,), self.steps == self.end)
        return self.get_observations(), None, done, {}


def test_eval_bar_ends_full_when_episodes_end_early(capsys):
    env = _EpisodesEndAt(end=59)
    metrics = _run_one_episode_each(env, lambda obs: obs, progress=True)
    assert env.steps == 60  # the loop checks every 30 steps: it stops after step 60, not at 901
    assert all(float(v[0]) == 1.0 for v in metrics.values())
    drawn = re.findall(r"(\d+)/(\d+) \[", capsys.readouterr().err)  # every state the bar drew, "n/total ["
    assert drawn[0] == ("0", "901") and drawn[-1] == ("60", "60")  # it ends full, at the steps it took
