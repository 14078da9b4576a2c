"""rsl-rl's recurrent model with its update-time pass unpadded by index, or over packed trajectories.

In PPO's update rsl-rl runs the RNN over the rollout cut into trajectories and zero-padded to the horizon: at
4096 worlds and 32 steps about 7,800 trajectories of 32 steps each, against the 131,072 steps that hold data (on
an H200, 2026-12-21). The RNN's input projection and recurrence run over every padded step, then the padding is
dropped. The RNN is causal and the padding follows each trajectory's last step, so the outputs of the valid
steps do not depend on it. :class:`PackedRNNModel` hands the RNN the trajectories packed (``pack_padded_sequence``,
cuDNN's variable-length path), which skips the padded steps. Its outputs are rsl-rl's to float rounding
(``tests/test_ppo_update.py``). The rollout pass (one step of every world) is rsl-rl's own.

:class:`IndexedRNNModel` (the default with HostLightPPO) runs the RNN over rsl-rl's padded trajectories and drops
the padding by gathering the valid steps at indices that HostLightPPO computes once per update
(:func:`omnigrasp.rl._ppo.unpad_indices`). rsl-rl drops it with a boolean mask, and applying a boolean mask needs
its count of true entries on the host: a host sync in each forward and each backward pass, four per minibatch for
the actor and the critic. The gathered steps are the same.
"""

from __future__ import annotations

import torch
from rsl_rl.models import MLPModel, RNNModel
from rsl_rl.modules import HiddenState
from rsl_rl.utils import unpad_trajectories
from tensordict import TensorDict
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence


def unpad_by_index(padded: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """[T, envs, ...]: the valid steps of ``padded`` [T, trajectories, ...] at ``index``
    (:func:`omnigrasp.rl._ppo.unpad_indices`), as ``rsl_rl.utils.unpad_trajectories`` returns them, without a
    host sync."""
    flat = padded.reshape(-1, *padded.shape[2:])
    return flat.index_select(0, index.reshape(-1)).view(*index.shape, *padded.shape[2:])


class IndexedRNNModel(RNNModel):
    """:class:`rsl_rl.models.RNNModel` whose batch (update) pass also takes the valid steps of the padded
    trajectories as indices (int64 ``masks``, :func:`omnigrasp.rl._ppo.unpad_indices`), which it applies without a
    host sync; boolean ``masks`` take rsl-rl's own pass."""

    unpads_by_index: bool = True
    """HostLightPPO passes this model index masks."""

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None
    ) -> torch.Tensor:
        if masks is None or masks.dtype == torch.bool:
            return super().get_latent(obs, masks, hidden_state)
        if hidden_state is None:
            raise ValueError("Hidden states not passed to RNN module during policy update")
        out, _ = self.rnn.rnn(MLPModel.get_latent(self, obs), hidden_state)
        return unpad_by_index(out, masks).squeeze(0)


class PackedRNNModel(RNNModel):
    """:class:`rsl_rl.models.RNNModel` whose batch (update) pass runs the RNN on packed trajectories."""

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None
    ) -> torch.Tensor:
        if masks is None:  # the rollout's one step per world
            return super().get_latent(obs, masks, hidden_state)
        if hidden_state is None:
            raise ValueError("Hidden states not passed to RNN module during policy update")
        latent = MLPModel.get_latent(self, obs)  # the observation groups concatenated and normalised, [T, B, D]
        lengths = masks.sum(dim=0).cpu()  # the pass's one host sync (rsl-rl's unpadding syncs as well)
        packed = pack_padded_sequence(latent, lengths, enforce_sorted=False)
        out, _ = self.rnn.rnn(packed, hidden_state)
        out, _ = pad_packed_sequence(out, total_length=latent.shape[0])
        return unpad_trajectories(out, masks).squeeze(0)
