"""The motion-imitation task (PHC-X): the env that tracks motion clips, its reward terms and tracking errors."""

from .env import (
    IMITATION_ERROR_NAMES,
    ImitationEnv,
    ImitationEnvCfg,
    ImitationReward,
    ImitationRewardCfg,
    ImitationState,
    eval_imitation_env_cfg,
    imitation_reward,
    imitation_reward_terms,
    load_motion_lib,
    tracking_errors,
    tracking_exp,
)

__all__ = [
    "IMITATION_ERROR_NAMES",
    "ImitationEnv",
    "ImitationEnvCfg",
    "ImitationReward",
    "ImitationRewardCfg",
    "ImitationState",
    "eval_imitation_env_cfg",
    "imitation_reward",
    "imitation_reward_terms",
    "load_motion_lib",
    "tracking_errors",
    "tracking_exp",
]
