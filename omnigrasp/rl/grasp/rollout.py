"""Roll a policy out in the grasp env and record one world's episode (for demo, play and export)."""

from __future__ import annotations

import numpy as np
import torch

from .env import GraspEnv


class FirstEpisodes:
    """Steps ``policy`` in ``env`` and keeps the metrics of each world's first finished episode.

    The policy maps observations to actions and may have ``reset(dones)`` (recurrent policies). Worlds that
    finish again later are not recorded twice; :meth:`metrics` is NaN for worlds that have not finished yet.
    """

    def __init__(self, env: GraspEnv, policy):
        from .metrics import METRIC_NAMES

        self.env, self.policy, self._names = env, policy, METRIC_NAMES
        self.finished = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
        self._values = {k: torch.full((env.num_envs,), float("nan"), device=env.device) for k in METRIC_NAMES}
        self._obs = env.get_observations()

    def step(self) -> torch.Tensor:
        """One policy step in every world; returns the env's ``done`` flags [N]."""
        with torch.inference_mode():
            actions = self.policy(self._obs)
            self._obs, _, done, _ = self.env.step(actions)
            if hasattr(self.policy, "reset"):
                self.policy.reset(done)
        new = done & ~self.finished
        for k in self._names:
            self._values[k] = torch.where(new, self.env.last_episode_metrics[k], self._values[k])
        self.finished |= new
        return done

    def metrics(self) -> dict[str, np.ndarray]:
        """{metric: [N] numpy} of each world's first episode, NaN where none has ended."""
        return {k: v.cpu().numpy() for k, v in self._values.items()}


def record_episode(env: GraspEnv, policy, *, world: int = 0, max_steps: int | None = None):
    """Run ``policy`` until ``world``'s first episode ends; return its :class:`~omnigrasp.export.Recording`
    and the metrics of every world's first episode ({name: [N] numpy}, NaN where it did not end)."""
    from ...export import EpisodeRecorder

    rec = EpisodeRecorder(env.scene, world=world)
    ref = env.trajectories
    episodes = FirstEpisodes(env, policy)
    rec.record(reference_pose=_ref_pose(ref, env, world))
    recording = None
    for _ in range(max_steps or env.max_episode_length + 1):
        done = episodes.step()
        if recording is None:
            if bool(done[world]):
                recording = rec.recording(meta={"object": env.objects[int(env.world_object[world])].name})
            else:
                rec.record(reference_pose=_ref_pose(ref, env, world))
        if recording is not None and bool(episodes.finished.all()):
            break
    if recording is None:
        recording = rec.recording(meta={"object": env.objects[int(env.world_object[world])].name})
    return recording, episodes.metrics()


def _ref_pose(ref, env: GraspEnv, world: int) -> torch.Tensor:
    f = env._frame[world : world + 1]
    return torch.cat([ref.positions[world, f[0]], ref.quaternions[world, f[0]]])
