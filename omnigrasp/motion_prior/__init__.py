"""The motion prior: PHC-X imitation, PULSE-X distillation, and its frozen decoder + prior as the grasp policy's
48-d latent action space.

This package is the prior itself and needs torch only: its file format (:func:`read_prior_file`), the frozen
:class:`LatentActionDecoder` (:func:`latent_action_decoder`; ``None`` gives the shipped prior), the
:class:`PulseX` networks and the compact-state budget (:data:`STATE_FILE_LIMIT`). A latent-action grasp env takes
the decoder as its ``action_decoder``: :func:`action_decoder_for` picks it for a run, :func:`checkpoint_action_decoder`
for a grasp checkpoint.

Training it needs the simulator and rsl-rl and lives in :mod:`omnigrasp.motion_prior.training`:
``train_imitation`` (PHC-X on :class:`~omnigrasp.rl.imitation.ImitationEnv`), ``evaluate_imitation``,
``train_distillation`` (PULSE-X by DAgger, writing a prior file). Both stages train in resumable pieces whose whole
state is one compact file (docs/motion_prior.md).
"""

from ._decoder import (
    MLP,
    PRIOR_FORMAT,
    PRIOR_VERSION,
    LatentActionDecoder,
    default_prior_path,
    latent_action_decoder,
    read_prior_file,
)
from ._grasp_actions import action_decoder_for, checkpoint_action_decoder
from ._pulse import ACTION_LOSSES, PulseX, PulseXCfg, RunningNorm, action_fit, gaussian_kl
from ._state import STATE_FILE_LIMIT, check_compact_state, compact_state_bytes, mlp_parameter_count, module_state_bytes

__all__ = [
    "ACTION_LOSSES",
    "MLP",
    "PRIOR_FORMAT",
    "PRIOR_VERSION",
    "STATE_FILE_LIMIT",
    "LatentActionDecoder",
    "PulseX",
    "PulseXCfg",
    "RunningNorm",
    "action_decoder_for",
    "action_fit",
    "check_compact_state",
    "checkpoint_action_decoder",
    "compact_state_bytes",
    "default_prior_path",
    "gaussian_kl",
    "latent_action_decoder",
    "mlp_parameter_count",
    "module_state_bytes",
    "read_prior_file",
]
