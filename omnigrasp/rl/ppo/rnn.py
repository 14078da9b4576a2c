"""rsl-rl's recurrent model with its update-time pass unpadded by index.

In PPO's update rsl-rl runs the RNN over the rollout cut into trajectories and zero-padded to the horizon: at 4096
worlds and 32 steps about 7,800 trajectories of 32 steps each, against the 131,072 steps that hold data. The RNN's
input projection and recurrence run over every padded step, then the padding is dropped. The RNN is causal and the
padding follows each trajectory's last step, so the outputs of the valid steps do not depend on it. The rollout
pass (one step of every world) is rsl-rl's own.

:class:`IndexedRNNModel` (the default with HostLightPPO) runs the RNN over rsl-rl's padded trajectories and drops
the padding by gathering the valid steps at indices that HostLightPPO computes once per update
(:func:`omnigrasp.rl.ppo.update.unpad_indices`). rsl-rl drops it with a boolean mask, and applying a boolean mask needs
its count of true entries on the host: a host sync in each forward and each backward pass, four per minibatch for
the actor and the critic. The gathered steps are the same.

It also widens the RNN's input to a multiple of ``input_align`` (8) with zeros: the policy's 1,719 and the critic's
1,758 observation dimensions make rows whose length is not a multiple of four floats, and for such rows cuBLAS and
cuDNN fall back to GEMM kernels that load one element at a time (``..._align1``), for the RNN's input projection and
its two gradients (what that cost and saved on the GPU: docs/training.md). The extra inputs are zero and so are
their weights, whose gradients are zero too: the outputs and every update are the narrow RNN's
(``tests/test_ppo_update.py``); the exports pad their input the same way.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from rsl_rl.models import MLPModel, RNNModel
from rsl_rl.modules import HiddenState
from tensordict import TensorDict
from torch import nn


def unpad_by_index(padded: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """[T, envs, ...]: the valid steps of ``padded`` [T, trajectories, ...] at ``index``
    (:func:`omnigrasp.rl.ppo.update.unpad_indices`), as ``rsl_rl.utils.unpad_trajectories`` returns them, without a
    host sync."""
    flat = padded.reshape(-1, *padded.shape[2:])
    return flat.index_select(0, index.reshape(-1)).view(*index.shape, *padded.shape[2:])


def widen_rnn_input(rnn: nn.RNNBase, width: int) -> None:
    """Give ``rnn``'s first layer ``width`` inputs: its input weights gain zero columns for the new ones."""
    weight = rnn.weight_ih_l0
    if width < weight.shape[1]:
        raise ValueError(f"cannot narrow the RNN's input from {weight.shape[1]} to {width}")
    with torch.no_grad():
        wide = torch.cat([weight, weight.new_zeros(weight.shape[0], width - weight.shape[1])], dim=1)
    rnn.weight_ih_l0 = nn.Parameter(wide)  # RNNBase re-registers it among its flat weights
    rnn.input_size = width


class ZeroPad(nn.Module):
    """Append ``width`` zeros to the last dimension (TorchScript and ONNX export it)."""

    def __init__(self, width: int) -> None:
        super().__init__()
        self.width = width

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.pad(x, (0, self.width))


class IndexedRNNModel(RNNModel):
    """:class:`rsl_rl.models.RNNModel` whose batch (update) pass also takes the valid steps of the padded
    trajectories as indices (int64 ``masks``, :func:`omnigrasp.rl.ppo.update.unpad_indices`), which it applies without a
    host sync; boolean ``masks`` take rsl-rl's own pass. The RNN's input is widened with zeros to a multiple of
    ``input_align`` (1: not widened), for the GPU's aligned GEMM kernels; the model computes what rsl-rl's does."""

    unpads_by_index: bool = True
    """HostLightPPO passes this model index masks."""

    def __init__(self, *args, input_align: int = 8, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if not (isinstance(input_align, int) and input_align >= 1):
            raise ValueError(f"input_align must be a positive integer, got {input_align!r}")
        self.input_pad = -self.obs_dim % input_align
        """Zeros appended to the normalised observations before the RNN."""
        if self.input_pad:
            widen_rnn_input(self.rnn.rnn, self.obs_dim + self.input_pad)

    def get_latent(
        self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state: HiddenState = None
    ) -> torch.Tensor:
        latent = MLPModel.get_latent(self, obs)  # the observation groups concatenated and normalised
        if self.input_pad:
            latent = F.pad(latent, (0, self.input_pad))
        if masks is None or masks.dtype == torch.bool:
            return self.rnn(latent, masks, hidden_state).squeeze(0)
        if hidden_state is None:
            raise ValueError("Hidden states not passed to RNN module during policy update")
        out, _ = self.rnn.rnn(latent, hidden_state)
        return unpad_by_index(out, masks).squeeze(0)

    def as_jit(self) -> nn.Module:
        return self._padded_export(super().as_jit())

    def as_onnx(self, verbose: bool = False) -> nn.Module:
        return self._padded_export(super().as_onnx(verbose))

    def _padded_export(self, export: nn.Module) -> nn.Module:
        """rsl-rl's export module with this model's zero padding after its normaliser."""
        if self.input_pad:
            export.obs_normalizer = nn.Sequential(export.obs_normalizer, ZeroPad(self.input_pad))
        return export

