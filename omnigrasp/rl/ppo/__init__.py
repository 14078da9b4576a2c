"""Task-agnostic PPO on rsl-rl: the settings, the runner and its checkpoints, the host-light update, the RNN
models, observation and value normalisation, and the per-iteration training curves."""

from .checkpoints import (
    checkpoint_cfg,
    checkpoint_progress,
    compact_checkpoint,
    distributed_rank,
    is_training_state,
    latest_checkpoint,
    policy_checkpoint,
    prepare_run_dir,
    prune_checkpoints,
    to_yaml_dict,
)
from .config import (
    RECURRENT_MODELS,
    SMALL_NETWORK,
    PPOCfg,
)
from .curves import (
    TRAINING_CURVE_KEYS,
    Curve,
    extras_mean,
    on_ppo_iteration,
    ppo_state,
    record_training_curve,
)
from .log_writer import (
    JsonlLogWriter,
)
from .normalization import (
    ClippedNormalization,
    ValueNormalization,
    clip_normalized_observations,
    normalize_values,
)
from .rnn import (
    IndexedRNNModel,
    ZeroPad,
    unpad_by_index,
    widen_rnn_input,
)
from .runner import (
    Runner,
    export_policy,
    load_policy,
    load_runner,
)
from .update import (
    UPDATE_DIAGNOSTICS,
    HostLightPPO,
    bounds_loss,
    pad_trajectories,
    ratio_statistics,
    recurrent_minibatches,
    trajectory_layout,
    trajectory_starts,
    unpad_indices,
)

__all__ = [
    "RECURRENT_MODELS",
    "SMALL_NETWORK",
    "TRAINING_CURVE_KEYS",
    "UPDATE_DIAGNOSTICS",
    "ClippedNormalization",
    "Curve",
    "HostLightPPO",
    "IndexedRNNModel",
    "JsonlLogWriter",
    "PPOCfg",
    "Runner",
    "ValueNormalization",
    "ZeroPad",
    "bounds_loss",
    "checkpoint_cfg",
    "checkpoint_progress",
    "clip_normalized_observations",
    "compact_checkpoint",
    "distributed_rank",
    "export_policy",
    "extras_mean",
    "is_training_state",
    "latest_checkpoint",
    "load_policy",
    "load_runner",
    "normalize_values",
    "on_ppo_iteration",
    "pad_trajectories",
    "policy_checkpoint",
    "ppo_state",
    "prepare_run_dir",
    "prune_checkpoints",
    "ratio_statistics",
    "record_training_curve",
    "recurrent_minibatches",
    "to_yaml_dict",
    "trajectory_layout",
    "trajectory_starts",
    "unpad_by_index",
    "unpad_indices",
    "widen_rnn_input",
]
