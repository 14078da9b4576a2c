"""Hard-negative mining (docs/training.md): objects that fail more often are held by more worlds.

P(object j) = s_j / Σᵢ sᵢ with s_j the failed lifts of object j so far; every object stays in at least one
world (when there are at least as many worlds as objects). Worlds are grouped by object in the returned
assignment, which is what ``Scene`` replicates fastest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(kw_only=True)
class MiningCfg:
    """When and how objects are reassigned to worlds."""

    interval: int = 0
    """PPO iterations between reassignments (0: no mining)."""
    failure_metric: str = "succ_grasp"
    """The metric whose failures count (a failed lift: Succ_grasp = 0)."""
    seed: int = 0


class HardNegativeMiner:
    """Keeps per-object failure counts and draws world → object assignments from them."""

    def __init__(self, num_objects: int, cfg: MiningCfg | None = None):
        if num_objects < 1:
            raise ValueError("hard-negative mining needs at least one object")
        self.cfg = cfg or MiningCfg()
        self.failures = np.zeros(num_objects, dtype=np.float64)
        """Failed episodes per object so far, s_j."""
        self.episodes = np.zeros(num_objects, dtype=np.float64)
        self._rng = np.random.default_rng(self.cfg.seed)

    def add(self, failures: np.ndarray, episodes: np.ndarray) -> None:
        """Add the failures and episode counts [num_objects] observed since the last call."""
        failures = np.asarray(failures, dtype=np.float64)
        if failures.shape != self.failures.shape:
            raise ValueError(f"failures has shape {failures.shape}, expected {self.failures.shape}")
        self.failures += np.nan_to_num(failures)
        self.episodes += np.nan_to_num(np.asarray(episodes, dtype=np.float64))

    def probabilities(self) -> np.ndarray:
        """P(j) = s_j / Σ s_i (uniform while no failure was seen)."""
        total = self.failures.sum()
        if total <= 0:
            return np.full(len(self.failures), 1.0 / len(self.failures))
        return self.failures / total

    def assign(self, num_worlds: int) -> list[int]:
        """Object id per world, sorted: each object once (if worlds allow), the rest drawn from P."""
        o = len(self.failures)
        if num_worlds >= o:
            base = list(range(o))
            extra = self._rng.choice(o, size=num_worlds - o, p=self.probabilities()).tolist()
        else:
            base = []
            extra = self._rng.choice(o, size=num_worlds, replace=False, p=_no_zero(self.probabilities())).tolist()
        return sorted(base + extra)

    def state_dict(self) -> dict:
        return {"failures": self.failures.tolist(), "episodes": self.episodes.tolist()}

    def load_state_dict(self, state: dict) -> None:
        self.failures = np.asarray(state["failures"], dtype=np.float64)
        self.episodes = np.asarray(state["episodes"], dtype=np.float64)


def _no_zero(p: np.ndarray) -> np.ndarray:
    """Sampling without replacement needs enough nonzero probabilities: blend in a little uniform mass."""
    q = 0.95 * p + 0.05 / len(p)
    return q / q.sum()


def failures_from_summary(per_object: dict, metric: str = "succ_grasp") -> tuple[np.ndarray, np.ndarray]:
    """Failures and episode counts per object from ``MetricsAggregator.summary().per_object``."""
    stats = per_object[metric]
    mean = stats.mean.detach().cpu().numpy().astype(np.float64)
    count = stats.count.detach().cpu().numpy().astype(np.float64)
    return np.where(count > 0, count * (1.0 - np.nan_to_num(mean)), 0.0), count
