"""The part of rsl-rl's ``VecEnv`` contract that every omnigrasp env shares."""

from __future__ import annotations

import torch
from tensordict import TensorDict


class VecEnvBase:
    """Writable ``episode_length_buf`` (rsl-rl may assign random lengths; the buffer is updated in place) and
    ``get_observations``. Subclasses set ``_episode_length`` [N] and ``_obs``."""

    _episode_length: torch.Tensor
    _obs: TensorDict

    @property
    def episode_length_buf(self) -> torch.Tensor:
        """Current episode length of every world [N] (writable: rsl-rl may assign random lengths)."""
        return self._episode_length

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        self._episode_length.copy_(value.to(self._episode_length))

    def get_observations(self) -> TensorDict:
        """The observations of the latest step (a fresh TensorDict every step)."""
        return self._obs
