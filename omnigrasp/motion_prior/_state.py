"""The bounded training state of the prior's stages: what one resumable piece of PHC-X or PULSE-X training keeps.

A piece runs for at most 10 minutes on whichever machine is free and leaves its whole training state in one compact
file (:func:`omnigrasp.rl.ppo.checkpoints.compact_checkpoint`: fp32 networks and normalisers, Adam's moments in bf16), which
the next piece resumes from and the repository keeps in place (``checkpoints/prior_<stage>/state.pt``). That file
must stay within :data:`STATE_FILE_LIMIT`; :func:`check_compact_state` refuses a network that cannot, before any
training (docs/motion_prior.md has the measured sizes).
"""

from __future__ import annotations

from collections.abc import Iterable
from itertools import pairwise

import torch

STATE_FILE_LIMIT = 16 * 2**20
"""Largest compact training state of one stage [bytes]: one file of at most 16 MiB, the size of a file a device call
brings back, kept in the repository and replaced in place by each piece."""

_OVERHEAD = 64 * 2**10
"""Bytes of a compact state beyond its tensors (the pickled config, progress and optimizer layout) [bytes]."""


def mlp_parameter_count(in_dim: int, hidden_dims: Iterable[int], out_dim: int) -> int:
    """Weights and biases of an MLP of Linear layers ``in_dim`` → ``hidden_dims`` → ``out_dim``."""
    dims = [int(in_dim), *(int(h) for h in hidden_dims), int(out_dim)]
    return sum((a + 1) * b for a, b in pairwise(dims))


def compact_state_bytes(parameters: int, buffer_values: int = 0) -> int:
    """The size [bytes] of the compact training state of networks with ``parameters`` parameters trained by one Adam
    optimizer and ``buffer_values`` float32 buffer entries (normalisers): 8 bytes per parameter (the fp32 value and
    Adam's two moments in bf16), 4 per buffer entry, plus :data:`_OVERHEAD`. Written files come out within 1 %
    below it."""
    return 8 * int(parameters) + 4 * int(buffer_values) + _OVERHEAD


def module_state_bytes(modules: Iterable[torch.nn.Module]) -> int:
    """:func:`compact_state_bytes` of the parameters and buffers of ``modules``."""
    params = buffers = 0
    for m in modules:
        params += sum(p.numel() for p in m.parameters())
        buffers += sum(b.numel() for b in m.buffers())
    return compact_state_bytes(params, buffers)


def check_compact_state(nbytes: int, *, what: str, target: str, fix: str) -> None:
    """Raise if a compact state of ``nbytes`` would not fit :data:`STATE_FILE_LIMIT`: ``what`` names the networks,
    ``target`` the state file asked for and ``fix`` the settings that fit."""
    if nbytes > STATE_FILE_LIMIT:
        raise ValueError(
            f"{what}: its compact training state ({target}) would be {nbytes / 2**20:.1f} MiB, over the "
            f"{STATE_FILE_LIMIT / 2**20:.0f} MiB of one state file: {fix} (docs/motion_prior.md, 'Bounded state')"
        )
