"""omnigrasp: dexterous SMPL-X humanoids that grasp thousands of objects and carry them along trajectories.

Simulation runs on Newton's MuJoCo-Warp solver (thousands of parallel worlds), task math in Warp
kernels, learning through rsl-rl. See README.md for the quick start.
"""

from ._paths import shipped_policy_path, shipped_prior_path

__version__ = "0.1.0"

__all__ = ["__version__", "shipped_policy_path", "shipped_prior_path"]
