"""RL side of the grasp-and-carry task: reference trajectories, rewards and evaluation metrics.

(The envs, configs, motion prior and training / evaluation entry points join here.)
"""

from .metrics import (
    METRIC_NAMES,
    EpisodeMetrics,
    MetricsAggregator,
    MetricsCfg,
    MetricsSummary,
    MetricStats,
    aggregate_by_object,
)
from .rewards import (
    REWARD_TERMS,
    GraspReward,
    RewardCfg,
    approach_reward,
    grasp_reward,
    object_following_reward,
    power_penalty,
    pregrasp_distance,
    pregrasp_reward,
    pregrasp_used_mask,
    ref_impl_reward_cfg,
)
from .trajectories import (
    GivenTrajectory,
    ReferenceFrames,
    TrajectoryCfg,
    TrajectoryFileError,
    TrajectoryGenerator,
    appendix_trajectory_cfg,
    load_trajectory_npz,
    ref_impl_trajectory_cfg,
    resample_trajectory,
    sample_reference_frames,
    save_trajectory_npz,
    world_mask,
)

__all__ = [
    "METRIC_NAMES",
    "REWARD_TERMS",
    "EpisodeMetrics",
    "GivenTrajectory",
    "GraspReward",
    "MetricStats",
    "MetricsAggregator",
    "MetricsCfg",
    "MetricsSummary",
    "ReferenceFrames",
    "RewardCfg",
    "TrajectoryCfg",
    "TrajectoryFileError",
    "TrajectoryGenerator",
    "aggregate_by_object",
    "appendix_trajectory_cfg",
    "approach_reward",
    "grasp_reward",
    "load_trajectory_npz",
    "object_following_reward",
    "power_penalty",
    "pregrasp_distance",
    "pregrasp_reward",
    "pregrasp_used_mask",
    "ref_impl_reward_cfg",
    "ref_impl_trajectory_cfg",
    "resample_trajectory",
    "sample_reference_frames",
    "save_trajectory_npz",
    "world_mask",
]
