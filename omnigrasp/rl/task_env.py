"""The step every omnigrasp task shares, as an rsl-rl vectorized env on the batched Newton scene.

One ``step(actions)``: the task maps actions to PD targets → ``Scene.step`` (physics, a CUDA graph on GPU) → the
scene's health report when it made one → the task's update after physics (sensors, counters, references) → its
termination table → its reward table → its episode bookkeeping (metrics, logs) → resets of the finished worlds →
fresh observations. A task implements the hooks below; the rewards and terminations are tables of named terms
(:mod:`omnigrasp.rl.managers`), logged per term without code of their own. No host synchronisation.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch
from tensordict import TensorDict

from ..sim import Scene
from ._vec_env import VecEnvBase
from .managers import RewardManager, TerminationManager

__all__ = ["TaskEnv"]


class TaskEnv(VecEnvBase, ABC):
    """The shared skeleton (duck-typed rsl-rl ``VecEnv``). A task sets ``scene``, ``rewards``, ``terminations``,
    ``num_envs``, ``num_actions``, ``max_episode_length``, ``device``, ``_episode_length`` and ``_obs``, and
    implements :meth:`pd_targets`, :meth:`after_physics`, :meth:`end_step`, :meth:`reset_worlds` and
    :meth:`compute_observations`."""

    scene: Scene
    rewards: RewardManager
    terminations: TerminationManager

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        health = self.scene.step(self.pd_targets(actions))
        state = self.after_physics()
        terminated, time_out = self.terminations.compute(state)
        done = terminated | time_out
        reward = self.rewards.compute(state)
        log = self.rewards.log()
        log["/reward/total"] = reward.mean()
        log.update(self.terminations.log())
        if health is not None:
            log["/health/overflow_worlds"] = float(health["overflow_worlds"])
            log["/health/nonfinite_resets"] = float(health["nonfinite_resets"])
        log.update(self.end_step(state, reward, done, terminated, time_out))
        self.reset_worlds(done)
        self._obs = self.compute_observations()
        return self._obs, reward, done, {"time_outs": time_out, "log": log}

    # ---- the task's hooks --------------------------------------------------------------------------------------
    @abstractmethod
    def pd_targets(self, actions: torch.Tensor) -> torch.Tensor:
        """The PD targets [N, 153] [rad] of the policy's actions."""

    @abstractmethod
    def after_physics(self):
        """Update the task after the physics step and return the explicit state its terms read."""

    @abstractmethod
    def end_step(self, state, reward: torch.Tensor, done: torch.Tensor, terminated: torch.Tensor,
                 time_out: torch.Tensor) -> dict:
        """Episode bookkeeping of the step (metrics of the finished episodes) and the task's own log entries."""

    @abstractmethod
    def reset_worlds(self, mask: torch.Tensor) -> None:
        """Start new episodes in the masked worlds."""

    @abstractmethod
    def compute_observations(self) -> TensorDict:
        """The observation groups of the current state (a fresh TensorDict)."""
