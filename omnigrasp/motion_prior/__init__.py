"""The motion prior (SPEC §6): PHC-X imitation, PULSE-X distillation, and its frozen decoder + prior as the
grasp policy's 48-d latent action space.

* :func:`train_imitation` trains the imitator PHC-X with PPO on :class:`~omnigrasp.rl.imitation_env.ImitationEnv`;
  :func:`evaluate_imitation` reports success, E_g-mpjpe, E_mpjpe, E_acc and E_vel over clips.
* :func:`train_distillation` distils a PHC-X checkpoint into :class:`PulseX` (encoder, prior, decoder) by
  DAgger and writes a self-contained prior file.
* :func:`latent_action_decoder` reads a prior file into a frozen :class:`LatentActionDecoder`, the
  ``action_decoder`` of :class:`~omnigrasp.rl.grasp_env.GraspEnv`; ``None`` gives the shipped prior.
* Both stages train in resumable pieces whose whole state is one compact file of at most :data:`STATE_FILE_LIMIT`
  (``bounded_imitation_ppo_cfg``, ``bounded_pulsex_cfg``: networks that fit; docs/motion_prior.md).

The decoder side (``LatentActionDecoder``, ``latent_action_decoder``, ``read_prior_file``, ``PulseX``) needs
torch only; the training side loads the simulator and rsl-rl on first use.
"""

from __future__ import annotations

import importlib

from ._decoder import (
    PRIOR_FORMAT,
    PRIOR_VERSION,
    LatentActionDecoder,
    default_prior_path,
    latent_action_decoder,
    read_prior_file,
)
from ._pulse import ACTION_LOSSES, PulseX, PulseXCfg, RunningNorm, action_fit, gaussian_kl
from ._state import STATE_FILE_LIMIT, compact_state_bytes, mlp_parameter_count

_LAZY = {
    "BOUNDED_ACTOR_DIMS": "._imitation",
    "BOUNDED_CRITIC_DIMS": "._imitation",
    "IMITATION_CURVE_KEYS": "._imitation",
    "PHC_X_HIDDEN_DIMS": "._imitation",
    "bounded_imitation_ppo_cfg": "._imitation",
    "imitation_state_bytes": "._imitation",
    "ImitationPPOCfg": "._imitation",
    "ImitationTrainCfg": "._imitation",
    "behaviour_cloning_warmstart": "._imitation",
    "load_imitation_policy": "._imitation",
    "read_imitation_checkpoint": "._imitation",
    "train_imitation": "._imitation",
    "BOUNDED_PULSE_X": "._distill",
    "DistillCfg": "._distill",
    "bounded_pulsex_cfg": "._distill",
    "distillation_state_bytes": "._distill",
    "DistillResult": "._distill",
    "dagger_memory_iterations": "._distill",
    "load_pulsex": "._distill",
    "pulsex_policy": "._distill",
    "train_distillation": "._distill",
    "ImitationEvalCfg": "._evaluate",
    "evaluate_imitation": "._evaluate",
    "heldout_motion_seed": "._evaluate",
    "imitation_results_markdown": "._evaluate",
    "summarize_imitation": "._evaluate",
    "write_imitation_results": "._evaluate",
}


def __getattr__(name: str):
    """Training-side names, imported on first use (they pull in the simulator and rsl-rl)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


__all__ = [
    "ACTION_LOSSES",
    "BOUNDED_ACTOR_DIMS",
    "BOUNDED_CRITIC_DIMS",
    "BOUNDED_PULSE_X",
    "IMITATION_CURVE_KEYS",
    "PHC_X_HIDDEN_DIMS",
    "PRIOR_FORMAT",
    "PRIOR_VERSION",
    "STATE_FILE_LIMIT",
    "DistillCfg",
    "DistillResult",
    "ImitationEvalCfg",
    "ImitationPPOCfg",
    "ImitationTrainCfg",
    "LatentActionDecoder",
    "PulseX",
    "PulseXCfg",
    "RunningNorm",
    "action_fit",
    "behaviour_cloning_warmstart",
    "bounded_imitation_ppo_cfg",
    "bounded_pulsex_cfg",
    "compact_state_bytes",
    "dagger_memory_iterations",
    "default_prior_path",
    "distillation_state_bytes",
    "evaluate_imitation",
    "gaussian_kl",
    "heldout_motion_seed",
    "imitation_results_markdown",
    "imitation_state_bytes",
    "latent_action_decoder",
    "load_imitation_policy",
    "load_pulsex",
    "mlp_parameter_count",
    "pulsex_policy",
    "read_imitation_checkpoint",
    "read_prior_file",
    "summarize_imitation",
    "train_distillation",
    "train_imitation",
    "write_imitation_results",
]
